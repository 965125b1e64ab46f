"""Common result objects shared by every model (VP, beam, solid).

The harness treats all models alike through these: disk centre positions in the
base frame (m), natural frequencies (Hz) and mode shapes sampled at the disks,
degrees of freedom, wall time, iterations, residual and a convergence flag.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["StaticResult", "ModalResult", "ConvergenceError", "to_jsonable"]


class ConvergenceError(RuntimeError):
    """A solver did not converge; the message gives iterations and residual."""

    def __init__(self, message: str, iterations: int | None = None, residual: float | None = None):
        super().__init__(message)
        self.iterations = iterations
        self.residual = residual


def to_jsonable(obj: Any) -> Any:
    """Convert numpy arrays/scalars (recursively) to plain JSON types."""
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating,)):
        return float(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.bool_,)):
        return bool(obj)
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    return obj


@dataclass(frozen=True)
class StaticResult:
    """A static equilibrium from any model."""

    #: Model name: "vp", "beam" or "solid".
    model: str
    #: Did the solver meet its tolerance?
    converged: bool
    #: Disk centre positions in the base frame (m), shape (n_disks, 3), disks 1..n.
    disk_positions_m: np.ndarray
    #: Degrees of freedom (unknowns) of the solved system.
    dofs: int
    #: Wall time of the solve (s).
    wall_time_s: float
    #: Nonlinear iterations (1 for a linear solve).
    iterations: int = 1
    #: Final residual norm (model-specific unit, stated in ``details['residual_unit']``).
    residual: float = 0.0
    message: str = ""
    #: Per-span core curvature components (beta, gamma) (1/m), shape (n_spans, 2): the
    #: VP's arc curvatures (Eqs. (6)-(8)), or a continuum model's mean curvature per span
    #: (bending angle over arc length, components in the span's start frame).  ``None``
    #: for models without a curvature description.
    curvatures_per_m: np.ndarray | None = None
    #: Contact forces on each rod at the disks it passes (N), rod name -> array (n, 3) in
    #: the base frame, row k = global disk k+1 up to the rod's end disk (last row: the
    #: end-disk reaction).  ``None`` for models without rods in contact.
    contact_forces_n: dict | None = None
    #: Model-specific extras (discretisation, lumping, convergence attempts ...).
    details: dict = field(default_factory=dict)

    @property
    def tip_position_m(self) -> np.ndarray:
        """Centre of the last disk (m)."""
        return np.asarray(self.disk_positions_m)[-1]

    def to_dict(self) -> dict:
        out = {
            "model": self.model,
            "converged": bool(self.converged),
            "iterations": int(self.iterations),
            "residual": float(self.residual),
            "message": self.message,
            "disk_positions_m": np.asarray(self.disk_positions_m).tolist(),
            "tip_position_m": self.tip_position_m.tolist(),
            "wall_time_s": float(self.wall_time_s),
            "dofs": int(self.dofs),
        }
        if self.curvatures_per_m is not None:
            out["curvatures_per_m"] = np.asarray(self.curvatures_per_m).tolist()
        if self.contact_forces_n is not None:
            out["contact_forces_n"] = {k: np.asarray(v).tolist() for k, v in self.contact_forces_n.items()}
        out.update(to_jsonable(self.details))
        return out


@dataclass(frozen=True)
class ModalResult:
    """Natural frequencies and mode shapes from any model."""

    model: str
    #: Natural frequencies (Hz), ascending, shape (n_modes,).
    frequencies_hz: np.ndarray
    #: Mode shapes sampled at the disk centres, shape (n_modes, n_disks, 3),
    #: each normalised to unit maximum displacement (dimensionless).
    mode_shapes: np.ndarray
    dofs: int
    wall_time_s: float
    #: Classification per mode: "bending-x", "bending-y", "torsion", "axial" or "mixed".
    labels: tuple[str, ...] = ()
    details: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        out = {
            "model": self.model,
            "frequencies_hz": np.asarray(self.frequencies_hz).tolist(),
            "mode_labels": list(self.labels),
            "mode_shapes": np.asarray(self.mode_shapes).tolist(),
            "dofs": int(self.dofs),
            "wall_time_s": float(self.wall_time_s),
        }
        out.update(to_jsonable(self.details))
        return out
