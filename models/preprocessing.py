"""Preprocessing of interaction tuples before training: the choice and the affine map it fits.

Two choices, recorded in every ``map.json``: ``normalise`` (``standard``, the default: x
standardised, xdot divided by its RMS; or ``none``: data units, as the paper) and
``position_scale`` S for the position columns of pose data (RoboTasks9 is in cm: ``0.01``
trains in metres). Either way the result is one :class:`Normalisation` in data units, so
the deployed map takes and returns data units; the decoder and the MSEs are in training
units. More: docs/design.md section 1.1 and "models/preprocessing.py".
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from models.errors import DataError

NORMALISE_CHOICES = ("standard", "none")


@dataclass(frozen=True)
class Normalisation:
    """x_n = (x - x_mean) / x_std; xdot_n = xdot / xdot_scale (no shift, so that
    zero velocity stays zero and oddness is preserved). All (dim,) float64, data units."""

    x_mean: np.ndarray
    x_std: np.ndarray
    xdot_scale: np.ndarray

    @classmethod
    def fit(cls, x: np.ndarray, xdot: np.ndarray) -> Normalisation:
        """Standardisation of x (N, nx) and unit RMS of xdot (N, d)."""
        std = x.std(0)
        rms = np.sqrt((xdot ** 2).mean(0))
        return cls(x.mean(0), np.where(std > 1e-12, std, 1.0), np.where(rms > 1e-12, rms, 1.0))

    def to_json(self) -> dict:
        return {k: getattr(self, k).tolist() for k in ("x_mean", "x_std", "xdot_scale")}

    @classmethod
    def from_json(cls, d: dict) -> Normalisation:
        return cls(*(np.asarray(d[k], dtype=np.float64) for k in ("x_mean", "x_std", "xdot_scale")))


@dataclass(frozen=True)
class Preprocessing:
    """The preprocessing choice (see the module text); the default is the project's own
    (``standard``, scale 1), which is also what map files from before it was recorded used."""

    normalise: str = "standard"
    position_scale: float = 1.0

    def __post_init__(self) -> None:
        if self.normalise not in NORMALISE_CHOICES:
            raise DataError(f"unknown normalisation {self.normalise!r}; choose "
                            f"{' or '.join(NORMALISE_CHOICES)}")
        if not (isinstance(self.position_scale, (int, float)) and math.isfinite(self.position_scale)
                and self.position_scale > 0):
            raise DataError(f"the position scale must be a positive number, got {self.position_scale!r}")

    @property
    def is_default(self) -> bool:
        return self == Preprocessing()

    @property
    def tag(self) -> str:
        """Short text for fingerprints and labels, e.g. ``none-p0.01``; empty for the default."""
        if self.is_default:
            return ""
        return self.normalise + ("" if self.position_scale == 1 else f"-p{self.position_scale:g}")

    def units(self) -> str:
        """What the training units (and so the MSEs) are."""
        if self.normalise == "standard":
            return "normalised velocity, mean over tuples and dimensions"
        scaled = "" if self.position_scale == 1 else f", positions times {self.position_scale:g}"
        return f"data units per k samples{scaled}, mean over tuples and dimensions"

    def fit(self, x: np.ndarray, xdot: np.ndarray, position_columns: tuple[int, ...],
            where: str = "the data") -> Normalisation:
        """The normalisation in data units for training tuples x (N, nx), xdot (N, d).

        ``position_columns``: the columns the position scale multiplies (in x and xdot);
        a scale other than 1 on data without position columns is refused, naming ``where``."""
        if self.position_scale != 1 and not position_columns:
            raise DataError(f"--position-scale multiplies the position columns (px, py, pz) of pose data "
                            f"(.npy arrays with 7 columns: position, then a quaternion); {where} has none")
        c = np.ones(x.shape[1])
        c[list(position_columns)] = self.position_scale
        if self.normalise == "standard":
            fitted = Normalisation.fit(x * c, xdot * c)
        else:
            fitted = Normalisation(np.zeros(x.shape[1]), np.ones(x.shape[1]), np.ones(xdot.shape[1]))
        # in data units: (x c - m) / s = (x - m / c) / (s / c), and xdot c / r = xdot / (r / c)
        return Normalisation(fitted.x_mean / c, fitted.x_std / c, fitted.xdot_scale / c)

    def to_json(self) -> dict:
        return {"normalise": self.normalise, "position_scale": float(self.position_scale)}

    @classmethod
    def from_json(cls, d: dict | None, where: str = "map.json") -> Preprocessing:
        """Read back ``to_json``; None (a map file from before the choice was recorded) is
        the default. Bad values raise DataError naming ``where``."""
        if d is None:
            return cls()
        try:
            return cls(str(d["normalise"]), float(d["position_scale"]))
        except DataError as exc:
            raise DataError(f"{where}: {exc}") from exc
        except (KeyError, TypeError, ValueError) as exc:
            raise DataError(f"{where}: 'preprocessing' must have 'normalise' and 'position_scale', "
                            f"got {d!r}") from exc
