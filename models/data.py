"""Demonstration data: loading, k-sample finite differences, splits and preprocessing
(:mod:`models.preprocessing`).

Two sources, read where they lie: a ``.npy`` array (demonstrations, samples, dim), such as
one task of RoboTasks9, or a folder of them; and the project's own demonstration file
(``.npz``, from ``teleop-study demos generate``). Interaction tuples are (x_i, xdot_i) with
xdot_i = x_{i+k} - x_i, in data units per k samples; ``sample_period_s * k`` converts
them to per second. The file's fields: docs/design.md, "models/data.py".
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from models.errors import DataError
from models.preprocessing import Normalisation, Preprocessing

__all__ = ["Demonstrations", "Normalisation", "Preprocessing", "TupleSplits", "load_demonstrations",
           "list_tasks", "prepare_tuples", "finite_differences", "fingerprint_arrays"]

SPLIT_FRACTIONS = (0.90, 0.05, 0.05)  # train, validation, test of each demonstration


@dataclass(frozen=True)
class Demonstrations:
    """Trajectories of one task. ``trajectories``: list of (samples, state_dim) float64."""

    name: str
    trajectories: list[np.ndarray]
    source: str
    sample_period_s: float | None = None
    fingerprint: str = ""
    state_keys: tuple[str, ...] | None = None  # the .npz arrays that make the state; None for .npy

    @property
    def state_dim(self) -> int:
        return int(self.trajectories[0].shape[1])

    @property
    def position_columns(self) -> tuple[int, ...]:
        """Columns holding a position in space: px, py, pz of pose data (a ``.npy`` array
        with 7 columns, position then quaternion, as RoboTasks9); none for joint states."""
        return (0, 1, 2) if self.state_keys is None and self.state_dim == 7 else ()


@dataclass(frozen=True)
class TupleSplits:
    """Tuples of one task after differencing and the per-demonstration split.
    Each split is a pair (x (N, nx), xdot (N, d)) in data units."""

    demos: Demonstrations
    k: int
    train: tuple[np.ndarray, np.ndarray]
    validation: tuple[np.ndarray, np.ndarray]
    test: tuple[np.ndarray, np.ndarray]
    normalisation: Normalisation = field(repr=False)
    split_seed: int = 0
    preprocessing: Preprocessing = Preprocessing()

    @property
    def fingerprint(self) -> str:
        """Identifies the data and its preparation (file contents, k, split seed and a
        preprocessing other than the default, which adds nothing: older maps still match)."""
        tag = self.preprocessing.tag
        return f"{self.demos.fingerprint}-k{self.k}-s{self.split_seed}" + (f"-{tag}" if tag else "")


def load_demonstrations(path: str | Path, task: str | None = None,
                        state_keys: tuple[str, ...] = ("joint_positions",)) -> Demonstrations:
    """Load one task from a ``.npy`` file, a folder of them (``task`` picks the file)
    or a project ``.npz`` file (``state_keys`` choose the state, e.g. add ``gripper``)."""
    path = Path(path)
    if not path.exists():
        raise DataError(f"demonstration data not found: {path}")
    if path.is_dir():
        files = sorted(path.glob("*.npy"))
        if not files:
            raise DataError(f"no .npy files in the folder {path}")
        names = [f.stem for f in files]
        if task is None:
            if len(files) > 1:
                raise DataError(f"{path} holds several tasks ({', '.join(names)}); choose one with --task")
            task = names[0]
        if task not in names:
            raise DataError(f"task {task!r} not in {path}; tasks there: {', '.join(names)}")
        path = path / f"{task}.npy"
    if path.suffix == ".npy":
        return _load_npy(path)
    if path.suffix == ".npz":
        return _load_npz(path, state_keys)
    raise DataError(f"{path}: expected a .npy array, a folder of them, or a .npz demonstration file")


def list_tasks(folder: str | Path) -> list[str]:
    """Task names (file stems) of a folder of ``.npy`` demonstration arrays."""
    folder = Path(folder)
    if not folder.is_dir():
        raise DataError(f"not a folder of .npy tasks: {folder}")
    tasks = sorted(f.stem for f in folder.glob("*.npy"))
    if not tasks:
        raise DataError(f"no .npy files in the folder {folder}")
    return tasks


def fingerprint_arrays(*arrays: np.ndarray) -> str:
    """Short SHA-256 of the arrays' bytes: identifies a data set in map metadata."""
    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()[:16]


def _check_finite(arr: np.ndarray, where: Path) -> None:
    bad = ~np.isfinite(arr)
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        raise DataError(f"{where}: {int(bad.sum())} non-finite values (first at index {idx})")


def _load_npy(path: Path) -> Demonstrations:
    try:
        arr = np.load(path, allow_pickle=False)
    except (ValueError, OSError) as exc:
        raise DataError(f"{path}: not a readable numeric .npy array ({exc})") from exc
    if arr.ndim != 3 or arr.shape[0] < 1 or arr.shape[1] < 2 or arr.shape[2] < 1:
        raise DataError(f"{path}: expected shape (demonstrations, samples, dim), got {arr.shape}")
    if not np.issubdtype(arr.dtype, np.number):
        raise DataError(f"{path}: expected numbers, got dtype {arr.dtype}")
    arr = arr.astype(np.float64)
    _check_finite(arr, path)
    return Demonstrations(path.stem, list(arr), str(path), None, fingerprint_arrays(arr))


def _load_npz(path: Path, state_keys: tuple[str, ...]) -> Demonstrations:
    try:
        with np.load(path, allow_pickle=False) as z:
            contents = {k: z[k] for k in z.files}
    except (ValueError, OSError) as exc:
        raise DataError(f"{path}: not a readable .npz demonstration file ({exc})") from exc
    missing = [k for k in (*state_keys, "lengths") if k not in contents]
    if missing:
        raise DataError(f"{path}: missing arrays {missing}; it has {sorted(contents)}")
    columns = [contents[k].reshape(len(contents[k]), -1).astype(np.float64) for k in state_keys]
    if len({len(c) for c in columns}) != 1:
        raise DataError(f"{path}: arrays {state_keys} have different lengths")
    state = np.concatenate(columns, 1)
    lengths = contents["lengths"].astype(np.int64)
    if lengths.ndim != 1 or (lengths < 2).any() or lengths.sum() != len(state):
        raise DataError(f"{path}: 'lengths' must be per-trajectory sample counts (>= 2) "
                        f"summing to {len(state)}, got sum {int(lengths.sum())}")
    _check_finite(state, path)
    period = float(contents["sample_period_s"]) if "sample_period_s" in contents else None
    trajs = np.split(state, np.cumsum(lengths)[:-1])
    return Demonstrations(path.stem, trajs, str(path), period, fingerprint_arrays(state, lengths),
                          tuple(state_keys))


def finite_differences(traj: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """(x_i, x_{i+k} - x_i) for i = 0 .. T-k-1: traj (T, dim) -> two (T-k, dim)."""
    return traj[:-k], traj[k:] - traj[:-k]


def prepare_tuples(demos: Demonstrations, k: int = 3, split_seed: int = 0,
                   preprocessing: Preprocessing = Preprocessing()) -> TupleSplits:
    """Difference every demonstration, split each one's tuples 90/5/5 at random
    (seeded, the same for every model seed) and fit the ``preprocessing`` on train."""
    if k < 1:
        raise DataError(f"k must be at least 1, got {k}")
    rng = np.random.default_rng(split_seed)
    parts: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {"train": [], "validation": [], "test": []}
    for i, traj in enumerate(demos.trajectories):
        if len(traj) <= k + 2:
            raise DataError(f"{demos.source}: demonstration {i} has {len(traj)} samples, "
                            f"too few for k = {k} differencing and a 90/5/5 split")
        x, xdot = finite_differences(traj, k)
        order = rng.permutation(len(x))
        n_val = max(1, round(SPLIT_FRACTIONS[1] * len(x)))
        n_test = max(1, round(SPLIT_FRACTIONS[2] * len(x)))
        n_train = len(x) - n_val - n_test
        for name, idx in (("train", order[:n_train]), ("validation", order[n_train:n_train + n_val]),
                          ("test", order[n_train + n_val:])):
            parts[name].append((x[np.sort(idx)], xdot[np.sort(idx)]))
    stacked = {name: (np.concatenate([p[0] for p in ps]), np.concatenate([p[1] for p in ps]))
               for name, ps in parts.items()}
    norm = preprocessing.fit(*stacked["train"], demos.position_columns, where=demos.source)
    return TupleSplits(demos, k, stacked["train"], stacked["validation"], stacked["test"], norm, split_seed,
                       preprocessing)
