"""Saved maps: a folder with ``weights.safetensors`` and ``map.json``, and the
NumPy deployment form that the live controller calls at 60 Hz.

``load_member`` reads a map folder back as a trained member (the experiments' cache).

``map.json`` holds the variant, its network sizes, dimensions, data fingerprint and
source, k and the demonstration's sample period, epochs, seed, validation and test MSE,
the preprocessing choice and the normalisation it fitted (in data units), the stick
calibration and the package version. A file without ``sizes`` or ``preprocessing``
(written before they were recorded) loads with the variant's legacy sizes and the
``standard`` preprocessing at position scale 1, which is what such maps were trained with.
"""

from __future__ import annotations

import json
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from safetensors import SafetensorError
from safetensors.numpy import load_file, save_file

from models.data import Normalisation, TupleSplits
from models.errors import DataError, InputError, MapFileError
from models.layers import NUMPY_OPS
from models.preprocessing import Preprocessing
from models.registry import make_variant, recorded_sizes
from models.sizes import Sizes, SizesError
from models.variants.base import Variant

if TYPE_CHECKING:  # training imports torch; the deployment form (a live session's worker) never does
    from models.training import TrainConfig, TrainedMember

FORMAT_VERSION = 1
WEIGHTS_FILE = "weights.safetensors"
META_FILE = "map.json"
STICK_PERCENTILE = 95.0  # full stick deflection = this percentile of |latent| on the training data


def _package_version() -> str:
    try:
        return metadata.version("teleop-study")
    except metadata.PackageNotFoundError:
        return "0+unknown"


class DeployedMap:
    """An action map ready to run: ``m(x, a) -> xdot`` and ``m.encode(x, xdot) -> a``.

    Arrays are (batch, dim) in data units: x in the state's units, xdot in state
    units per k samples (``seconds_per_step`` converts to per second), a in the
    map's latent units (``latent_from_stick`` maps a stick in [-1, 1] to it).
    ``dtype``: float32 (default) halves the memory traffic of a call in the live
    loop; float64 suits finite-difference analysis. The preprocessing the map was
    trained with (``preprocessing``) is folded into its first layers and its output
    scale, so it takes and gives data units either way; ``state_scale`` and
    ``velocity_scale`` are the training units in data units.
    """

    def __init__(self, variant: Variant, params: dict[str, np.ndarray], meta: dict[str, Any],
                 dtype: type = np.float32, compiled: bool = True) -> None:
        """compiled: one tuple goes through a numba kernel (:mod:`models.kernels`), which
        imports and loads numba (about 80 MB); False: through the NumPy path (a few tens
        of us slower per call, docs/performance.md)."""
        self._v = variant
        self.dtype = np.dtype(dtype)
        self.meta = meta
        self.preprocessing = Preprocessing.from_json(meta.get("preprocessing"))
        norm = Normalisation.from_json(meta["normalisation"])
        self._x_std, self._s = (np.asarray(v, dtype=self.dtype) for v in (norm.x_std, norm.xdot_scale))
        # rearranged in float64 (no member axis), then cast; Fortran order makes W.mT,
        # the operand of every product, C-contiguous (faster gemv)
        deployed = variant.deployment_params({k: np.asarray(v, dtype=np.float64) for k, v in params.items()},
                                             norm.x_mean, norm.x_std)
        self._p = {k: (np.asfortranarray if v.ndim == 2 and v.shape[0] > 1 else np.asarray)(v, dtype=self.dtype)
                   for k, v in deployed.items()}
        self.stick_scale = np.asarray(meta["stick_calibration"]["scale"], dtype=self.dtype)
        self._single = variant.single_kernel(self._p, self._s) if compiled else None  # for one tuple
        if self._single is not None:  # compile (or load from numba's cache) now, not in the live loop
            self._single(np.zeros(variant.state_dim, self.dtype), np.zeros(variant.action_dim, self.dtype))

    variant = property(lambda self: self._v.id, doc="variant id, e.g. 'noah'")
    velocity_scale = property(lambda self: self._s, doc="(velocity_dim,) the decoder's output unit in data "
                              "units: RMS of training xdot (standard), 1 / position scale or 1 (none)")
    state_scale = property(lambda self: self._x_std, doc="(state_dim,) the training unit of x in data "
                           "units: std of training x (standard), 1 / position scale or 1 (none)")
    sizes = property(lambda self: self._v.sizes, doc="the network sizes (models.sizes)")
    k = property(lambda self: int(self.meta["data"]["k"]), doc="samples spanned by one xdot")
    state_dim = property(lambda self: self._v.state_dim)
    action_dim = property(lambda self: self._v.action_dim)
    velocity_dim = property(lambda self: self._v.velocity_dim)

    @property
    def seconds_per_step(self) -> float | None:
        """Duration [s] that one xdot spans (k samples), or None if the data had no clock."""
        period = self.meta["data"].get("sample_period_s")
        return None if period is None else float(period) * int(self.meta["data"]["k"])

    def latent_from_stick(self, stick: np.ndarray) -> np.ndarray:
        """Stick deflection in [-1, 1], (batch, action_dim) -> calibrated latent (batch, action_dim)."""
        return self._check(stick, self.action_dim, "stick") * self.stick_scale

    def _check(self, arr: Any, dim: int, name: str) -> np.ndarray:
        arr = np.asarray(arr, dtype=self.dtype)
        if arr.ndim != 2 or arr.shape[1] != dim:
            raise InputError(f"{name} must have shape (batch, {dim}) for this {self.variant} map, "
                             f"got {arr.shape}")
        if not np.isfinite(arr).all():
            raise InputError(f"{name} contains NaN or infinite values")
        return arr

    def __call__(self, x: np.ndarray, a: np.ndarray) -> np.ndarray:
        """f(x, a): (batch, state_dim), (batch, action_dim) -> (batch, velocity_dim)."""
        x = self._check(x, self.state_dim, "x")
        a = self._check(a, self.action_dim, "a")
        if len(x) != len(a):
            raise InputError(f"x and a need the same batch size, got {len(x)} and {len(a)}")
        # the deployed parameters take raw states (normalisation folded in at load)
        if len(x) == 1 and self._single is not None:
            return self._single(x[0], a[0])[None, :]
        return self._v.decode_deployed(self._p, x, a[:, None, :], NUMPY_OPS, self._s)[:, 0]

    def encode(self, x: np.ndarray, xdot: np.ndarray) -> np.ndarray:
        """The latent that the deployed map turns back into about xdot: -> (batch, action_dim)."""
        x = self._check(x, self.state_dim, "x")
        xdot = self._check(xdot, self.velocity_dim, "xdot")
        if len(x) != len(xdot):
            raise InputError(f"x and xdot need the same batch size, got {len(x)} and {len(xdot)}")
        a = self._v.encode(self._p, x, xdot / self._s, NUMPY_OPS)
        return self._v.deployed_latent(self._p, x, a[:, None, :], NUMPY_OPS, self._s)[:, 0]


def stick_calibration(variant: Variant, params: dict[str, np.ndarray], x: np.ndarray,
                      xdot: np.ndarray, norm: Normalisation) -> dict[str, Any]:
    """Per latent axis, the 95th percentile of |deployed latent| over the training tuples."""
    p = {k: np.asarray(v, dtype=np.float64) for k, v in params.items()}
    xn = (x - norm.x_mean) / norm.x_std
    a = variant.encode(p, xn, xdot / norm.xdot_scale, NUMPY_OPS)
    a = variant.deployed_latent(p, xn, a[:, None, :], NUMPY_OPS, norm.xdot_scale)[:, 0]
    scale = np.percentile(np.abs(a), STICK_PERCENTILE, axis=0)
    return {"percentile": STICK_PERCENTILE, "scale": np.maximum(scale, 1e-9).tolist()}


def map_metadata(member: TrainedMember) -> dict[str, Any]:
    """The ``map.json`` contents of a trained member."""
    splits = member.splits
    v = member.variant
    meta = {
        "format_version": FORMAT_VERSION,
        "package_version": _package_version(),
        "variant": v.id,
        "state_dim": v.state_dim, "action_dim": v.action_dim, "velocity_dim": v.velocity_dim,
        "sizes": v.sizes.to_json(),
        "decoder_parameters": v.decoder_param_count(),
        "data": {
            "source": splits.demos.source, "task": splits.demos.name,
            "state_keys": list(splits.demos.state_keys) if splits.demos.state_keys else None,
            "fingerprint": splits.fingerprint, "k": splits.k, "split_seed": splits.split_seed,
            "sample_period_s": splits.demos.sample_period_s,
            "tuples": {"train": len(splits.train[0]), "validation": len(splits.validation[0]),
                       "test": len(splits.test[0])},
        },
        "training": {**member.config.to_json(), "seed": member.seed,
                     "train_seconds": round(member.train_seconds, 3)},
        "scores": {"validation_mse": member.validation_mse, "test_mse": member.test_mse,
                   "units": splits.preprocessing.units()},
        "preprocessing": splits.preprocessing.to_json(),
        "normalisation": splits.normalisation.to_json(),
        "stick_calibration": stick_calibration(v, member.params, *splits.train, splits.normalisation),
    }
    return meta


def deploy(member: TrainedMember, dtype: type = np.float64) -> DeployedMap:
    """The deployment form of a trained member, without a round trip through disk
    (float64 by default: this serves the offline analysis)."""
    return DeployedMap(member.variant, member.params, map_metadata(member), dtype)


def save_map(member: TrainedMember, out_dir: str | Path, extra: dict[str, Any] | None = None) -> Path:
    """Write a trained member as a map folder (``extra`` adds fields to map.json)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    meta = {**map_metadata(member), **(extra or {})}
    save_file({k: np.ascontiguousarray(a, dtype=np.float32) for k, a in member.params.items()},
              str(out / WEIGHTS_FILE))
    (out / META_FILE).write_text(json.dumps(meta, indent=2))
    return out


def _stored_settings(config: TrainConfig) -> dict:
    return json.loads(json.dumps(config.to_json()))  # as map.json stores it (tuples become lists)


def load_member(folder: str | Path, variant: str, splits: TupleSplits, seed: int,
                config: TrainConfig, sizes: Sizes | None = None) -> TrainedMember | None:
    """The trained member saved in map folder ``folder`` if it is a ``variant`` map of these
    ``sizes`` (None: the defaults) trained on these tuples (their preprocessing included)
    with these settings and seed; None if there is none, it differs or it cannot be read
    (a cache then trains it again)."""
    folder = Path(folder)
    try:
        meta = json.loads((folder / META_FILE).read_text())
        training = dict(meta["training"])
        same = (meta["variant"] == variant and meta["data"]["fingerprint"] == splits.fingerprint
                and training.pop("seed") == seed)
        seconds = float(training.pop("train_seconds", 0.0))
        if not same or training != _stored_settings(config):
            return None
        params = load_file(str(folder / WEIGHTS_FILE))
        scores = meta["scores"]
        stored = recorded_sizes(variant, meta.get("sizes"))
        if stored != (sizes or stored.__class__()) or Preprocessing.from_json(
                meta.get("preprocessing")) != splits.preprocessing:
            return None
        v = make_variant(variant, meta["state_dim"], meta["action_dim"], meta["velocity_dim"], stored)
        if set(params) != set(v.param_specs()):
            return None
        from models.training import TrainedMember  # a cache of training runs: torch is loaded

        return TrainedMember(v, seed, params, splits, config, float(scores["validation_mse"]),
                             float(scores["test_mse"]), seconds)
    except (OSError, ValueError, KeyError, TypeError, SafetensorError, DataError):  # missing, unreadable, foreign
        return None


def load_map(path: str | Path, dtype: type = np.float32, compiled: bool = True) -> DeployedMap:
    """Load a map folder written by ``teleop-study train``; errors say what is wrong.
    compiled: as for :class:`DeployedMap`."""
    folder = Path(path)
    if not folder.is_dir():
        raise MapFileError(f"no map folder at {folder}")
    meta_path, weights_path = folder / META_FILE, folder / WEIGHTS_FILE
    for f in (meta_path, weights_path):
        if not f.is_file():
            raise MapFileError(f"map folder {folder} is incomplete: {f.name} is missing")
    try:
        meta = json.loads(meta_path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise MapFileError(f"{meta_path} is not valid JSON ({exc})") from exc
    required = ("variant", "state_dim", "action_dim", "velocity_dim", "normalisation",
                "stick_calibration", "data")
    missing = [k for k in required if not isinstance(meta, dict) or k not in meta]
    if missing:
        raise MapFileError(f"{meta_path} lacks the fields {missing}")
    try:
        sizes = recorded_sizes(meta["variant"], meta.get("sizes"), where=str(meta_path))
        Preprocessing.from_json(meta.get("preprocessing"), where=str(meta_path))
    except (SizesError, DataError) as exc:
        raise MapFileError(str(exc)) from exc
    variant = make_variant(meta["variant"], meta["state_dim"], meta["action_dim"], meta["velocity_dim"], sizes)
    try:
        params = load_file(str(weights_path))
    except (SafetensorError, OSError, ValueError) as exc:
        raise MapFileError(f"{weights_path} is corrupt or not a safetensors file ({exc})") from exc
    specs = variant.param_specs()
    if set(params) != set(specs):
        raise MapFileError(f"{weights_path} does not match a {variant.id} map: missing "
                           f"{sorted(set(specs) - set(params))}, unexpected {sorted(set(params) - set(specs))}")
    for name, spec in specs.items():
        if params[name].shape != spec.shape:
            raise MapFileError(f"{weights_path}: {name} has shape {params[name].shape}, "
                               f"expected {spec.shape} for the dimensions and sizes in {META_FILE}")
        if not np.isfinite(params[name]).all():
            raise MapFileError(f"{weights_path}: {name} contains NaN or infinite values")
    return DeployedMap(variant, params, meta, dtype, compiled=compiled)
