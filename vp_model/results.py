"""Common result objects shared by every model (VP, beam, solid).

The harness treats all models alike through these: disk centre positions in the
base frame (m), natural frequencies (Hz) and mode shapes sampled at the disks,
degrees of freedom, wall time, iterations, residual and a convergence flag.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = [
    "StaticResult",
    "ModalResult",
    "ConvergenceError",
    "InputError",
    "to_jsonable",
    "to_strict_json",
    "MODE_LABELS",
    "LABEL_THRESHOLD",
    "label_mode",
    "mode_labels",
    "normalise_shape",
    "degenerate_clusters",
    "align_degenerate_modes",
]


class ConvergenceError(RuntimeError):
    """A solver did not converge; the message gives iterations and residual."""

    def __init__(self, message: str, iterations: int | None = None, residual: float | None = None):
        super().__init__(message)
        self.iterations = iterations
        self.residual = residual


class InputError(ValueError):
    """An input a model cannot take, explained in the library's own terms.

    ``field`` names the offending parameter as the library spells it (a dataclass field
    such as ``"order"`` of :class:`meshes.params.MeshParams`, or a keyword argument such
    as ``"eigensolver"``), or is ``None``; a command line maps it to its own flag.  A
    subclass of ``ValueError``, so ``except ValueError`` still catches it.
    """

    def __init__(self, message: str, field: str | None = None):
        super().__init__(message)
        self.field = field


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


def to_strict_json(obj: Any, path: str = "", nulls: dict | None = None) -> Any:
    """:func:`to_jsonable`, then every non-finite float replaced by ``None`` (standard JSON has
    no NaN or Infinity); ``nulls`` collects path -> "NaN" / "Infinity" / "-Infinity" (why)."""
    obj = to_jsonable(obj)
    if isinstance(obj, float) and not math.isfinite(obj):
        if nulls is not None:
            nulls[path or "."] = "NaN" if obj != obj else ("Infinity" if obj > 0 else "-Infinity")
        return None
    if isinstance(obj, dict):
        return {k: to_strict_json(v, f"{path}/{k}", nulls) for k, v in obj.items()}
    if isinstance(obj, list):
        return [to_strict_json(v, f"{path}[{i}]", nulls) for i, v in enumerate(obj)]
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
    #: Where the solve ran (VP: :func:`vp_model.backend.record`; empty for models without a choice).
    backend: dict = field(default_factory=dict)
    #: Anything accepted but suspicious about this answer, one sentence each (empty: nothing).
    warnings: tuple = ()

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
        if self.warnings:
            out["warnings"] = list(self.warnings)
        if self.curvatures_per_m is not None:
            out["curvatures_per_m"] = np.asarray(self.curvatures_per_m).tolist()
        if self.contact_forces_n is not None:
            out["contact_forces_n"] = {k: np.asarray(v).tolist() for k, v in self.contact_forces_n.items()}
        out.update(to_jsonable(self.details))
        if self.backend:
            out["backend"] = to_jsonable(self.backend)
        return out


@dataclass(frozen=True)
class ModalResult:
    """Natural frequencies and mode shapes from any model."""

    model: str
    #: Natural frequencies (Hz), ascending, shape (n_modes,).
    frequencies_hz: np.ndarray
    #: Mode shapes sampled at the disk centres, shape (n_modes, n_disks, 3),
    #: each normalised to unit maximum displacement (dimensionless; :func:`normalise_shape`).
    mode_shapes: np.ndarray
    dofs: int
    wall_time_s: float
    #: Classification per mode: "bending-x", "bending-y", "torsion", "axial" or "mixed"
    #: (:func:`label_mode`, the one rule of every model).
    labels: tuple[str, ...] = ()
    details: dict = field(default_factory=dict)
    #: Where the solve ran (VP: :func:`vp_model.backend.record`; empty for models without a choice).
    backend: dict = field(default_factory=dict)
    #: False when the linearisation has a negative (divergence) or complex (flutter)
    #: eigenvalue; those modes are in :attr:`unstable_modes` and their frequencies are NaN.
    #: ``None``: the model does not check (a linear model about a stable straight pose).
    stable: bool | None = None
    #: One dict per unstable mode: "mode" (1-based), "kind", "eigenvalue_rad2_s2" [re, im],
    #: "growth_rate_per_s".
    unstable_modes: tuple = ()
    #: Anything accepted but suspicious about this answer, one sentence each.
    warnings: tuple = ()

    def to_dict(self) -> dict:
        out = {
            "model": self.model,
            "frequencies_hz": np.asarray(self.frequencies_hz).tolist(),
            "mode_labels": list(self.labels),
            "mode_shapes": np.asarray(self.mode_shapes).tolist(),
            "dofs": int(self.dofs),
            "wall_time_s": float(self.wall_time_s),
        }
        if self.stable is not None:
            out["stable"] = bool(self.stable)
            out["unstable_modes"] = to_jsonable(list(self.unstable_modes))
        if self.warnings:
            out["warnings"] = list(self.warnings)
        out.update(to_jsonable(self.details))
        if self.backend:
            out["backend"] = to_jsonable(self.backend)
        return out


# --- mode shapes: labels, normalisation, degenerate clusters -------------------------------
#
# One rule for every model (VP, beam, solid), so that "bending-x" means the same thing in
# every column of a comparison.

#: The labels :func:`label_mode` gives.
MODE_LABELS = ("bending-x", "bending-y", "axial", "torsion", "mixed")
#: Share of the squared amplitude a component must carry to name the mode.
LABEL_THRESHOLD = 0.6


def label_mode(
    disp: np.ndarray, rot: np.ndarray | None = None, radius_m: float = 0.0, threshold: float = LABEL_THRESHOLD
) -> str:
    """Label one mode from its disk-centre displacements ``disp`` (n, 3) and rotations ``rot`` (n, 3).

    The squared amplitude is split into four parts: x translation ("bending-x"), y
    translation ("bending-y"), z translation ("axial") and, when ``rot`` is given, the
    rotation about z weighted by ``radius_m`` (a length that turns it into a displacement,
    e.g. the disk radius: "torsion").  The label is the part carrying at least
    ``threshold`` of the total, else "mixed" (also for a zero shape).  Sign and scale of
    the shape do not matter.
    """
    disp = np.asarray(disp, dtype=float)
    parts = {
        "bending-x": float(np.sum(disp[:, 0] ** 2)),
        "bending-y": float(np.sum(disp[:, 1] ** 2)),
        "axial": float(np.sum(disp[:, 2] ** 2)),
        "torsion": 0.0,
    }
    if rot is not None:
        parts["torsion"] = float(np.sum((radius_m * np.asarray(rot, dtype=float)[:, 2]) ** 2))
    total = sum(parts.values())
    if total == 0:
        return "mixed"
    best = max(parts, key=parts.get)
    return best if parts[best] / total >= threshold else "mixed"


def mode_labels(
    shapes: np.ndarray, rotations: np.ndarray | None = None, radius_m: float = 0.0, threshold: float = LABEL_THRESHOLD
) -> tuple[str, ...]:
    """:func:`label_mode` of every mode: ``shapes`` (n_modes, n, 3), ``rotations`` likewise or ``None``."""
    rots = [None] * len(shapes) if rotations is None else rotations
    return tuple(label_mode(d, r, radius_m=radius_m, threshold=threshold) for d, r in zip(shapes, rots))


def normalise_shape(shape: np.ndarray, by: str = "displacement") -> np.ndarray:
    """Scale a mode shape (n_points, 3) to unit maximum, its largest entry positive.

    ``by="displacement"``: unit maximum displacement norm over the points, the sign making
    the largest component of that point positive (the convention of
    :attr:`ModalResult.mode_shapes`).  ``by="component"``: unit maximum absolute component,
    that component positive.  A zero shape is returned unchanged.
    """
    shape = np.asarray(shape, dtype=float)
    if by == "displacement":
        norms = np.linalg.norm(shape, axis=-1)
        k = int(np.argmax(norms))
        if norms[k] == 0:
            return shape
        big = np.argmax(np.abs(shape[k]))
        sign = 1.0 if shape[k, big] >= 0 else -1.0
        return sign * shape / norms[k]
    if by == "component":
        i = np.unravel_index(np.argmax(np.abs(shape)), shape.shape)
        big = shape[i]
        if big == 0:
            return shape
        return shape / big
    raise InputError(f"normalise_shape: by must be 'displacement' or 'component', got {by!r}", field="by")


def degenerate_clusters(
    frequencies_hz: np.ndarray, rtol: float = 1e-6, max_size: int | None = None
) -> list[tuple[int, int]]:
    """Index ranges ``[k, j)`` of (numerically) repeated frequencies, each of two or more modes.

    A cluster starts at mode k and takes the following modes within ``rtol * |f_k|`` of
    f_k, at most ``max_size`` of them (``None``: no limit; 2: pairs only).
    """
    f = np.asarray(frequencies_hz, dtype=float)
    limit = f.size if max_size is None else int(max_size)
    out = []
    k = 0
    while k < f.size:
        j = k + 1
        while j < f.size and j - k < limit and abs(f[j] - f[k]) <= rtol * max(abs(f[k]), 1e-300):
            j += 1
        if j - k > 1:
            out.append((k, j))
        k = j
    return out


def align_degenerate_modes(
    frequencies_hz: np.ndarray, vectors: np.ndarray, selector, rtol: float = 1e-6, max_size: int | None = None
) -> np.ndarray:
    """Rotate each cluster of repeated eigenvalues (:func:`degenerate_clusters`) to a canonical basis.

    Within a cluster any orthonormal basis is an eigenbasis, and an eigensolver returns an
    arbitrary one (a bending pair of a round wire comes out at some random angle).  The
    cluster's vectors V (columns of ``vectors``) are replaced by V Q with Q the orthogonal
    eigenvectors of V^T S^T S V, ``S = selector`` (sparse or dense, e.g. the x
    translations of the sampled nodes), sorted by decreasing content: the first vector
    carries the most of what S selects.  Q is orthogonal, so the vectors stay
    (M-)orthonormal and span the cluster; a cluster S does not see (S V = 0) is left as
    it is.  Returns the new ``vectors`` (a copy, same shape); frequencies are unchanged.
    """
    V = np.array(vectors, dtype=float, copy=True)
    for k, j in degenerate_clusters(frequencies_hz, rtol, max_size):
        SV = selector @ V[:, k:j]
        if not np.any(SV):
            continue
        _, Q = np.linalg.eigh(SV.T @ SV)
        V[:, k:j] = V[:, k:j] @ Q[:, ::-1]
    return V
