"""The rods problem derived from a :class:`~vp_model.design.RobotDesign` and a load case.

Backbone 0 is the core (clamped at the base along z0, disks fixed to it at the stations
``design.disk_arc_lengths_m``); backbones 1.. are the actuation rods.  In the planar path
mirror-image rods (same x of the hole, same end disk, same tension, mirror y) deform
identically, so they are merged into one backbone of multiplicity ``count`` (stiffness,
weight and tension times ``count``); the spatial path keeps every rod (``count = 1``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vp_model.design import RobotDesign, Wire, disk_rigid_bodies
from vp_model.loadcase import BoundLoad

__all__ = ["Layout", "build_layout", "is_planar_case"]


def _wire_checks(where: str, wire: Wire) -> tuple[float, float, float]:
    """EI (N m^2), GJ (N m^2), rho A (kg/m) of a wire, validated."""
    ei = wire.bending_stiffness_n_m2
    gj = wire.material.shear_modulus_pa * wire.polar_moment_m4
    rho_a = wire.line_density_kg_m
    for name, v in (("bending_stiffness_n_m2", ei), ("torsional stiffness G J_p (N m^2)", gj)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(
                f"{where}.{name} must be a finite number > 0 (a rod reference needs stiff wires), got {v!r}"
            )
    if not (math.isfinite(rho_a) and rho_a >= 0):
        raise ValueError(f"{where}.line_density_kg_m must be finite and >= 0, got {rho_a!r}")
    return ei, gj, rho_a


@dataclass(frozen=True)
class Layout:
    """Everything the solvers need, as arrays (SI units)."""

    n_disks: int
    #: Span lengths: core arc length between consecutive disks (base to disk 1 first) (m).
    spans_m: np.ndarray
    #: Bare disk masses (kg), shape (n_disks,).
    disk_mass_kg: np.ndarray
    #: Gravity (m/s^2), base frame, shape (3,).
    gravity: np.ndarray
    core_ei: float
    core_gj: float
    core_rho_a: float
    #: Per rod backbone (nr,): hole in the disk frame (m), shape (nr, 3).
    hole_local_m: np.ndarray
    #: 1-based end disk of each rod backbone (nr,).
    term: np.ndarray
    rod_ei: np.ndarray
    rod_gj: np.ndarray
    rod_rho_a: np.ndarray
    #: Tension of each backbone (N) (times ``count``).
    tension: np.ndarray
    #: Rods merged into each backbone (>= 1).
    count: np.ndarray
    #: Names of the design rods of each backbone.
    names: tuple[tuple[str, ...], ...]

    @property
    def n_rods(self) -> int:
        return len(self.term)

    @property
    def length_m(self) -> float:
        return float(np.sum(self.spans_m))

    def hole_mask(self) -> np.ndarray:
        """(nr, n_disks): rod passes a hole of disk k+1."""
        k = np.arange(1, self.n_disks + 1)
        return k[None, :] < self.term[:, None]

    def end_mask(self) -> np.ndarray:
        """(nr, n_disks): rod ends at disk k+1."""
        k = np.arange(1, self.n_disks + 1)
        return k[None, :] == self.term[:, None]

    def force_scale(self) -> float:
        """Equivalent tip displacement per N of an unbalanced tip force (m/N): L^3 / (3 EI)."""
        return self.length_m**3 / (3.0 * self.core_ei)

    def moment_scale(self) -> float:
        """Equivalent tip displacement per N m of an unbalanced tip moment (m/(N m))."""
        return self.length_m**2 / (2.0 * self.core_ei)


def is_planar_case(design: RobotDesign, tensions: np.ndarray, gravity: np.ndarray, tol: float = 1e-12) -> bool:
    """True when the x-z plane is an exact invariant: tensioned rods' holes and gravity in it, and
    the rod layout (hole x, end disk, wire, tension) mirror-symmetric about it."""
    rods = design.rods
    r_scale = max([abs(c) for r in rods for c in r.hole_local_m] + [1e-30])
    if abs(gravity[1]) > tol * max(float(np.linalg.norm(gravity)), 1e-30):
        return False
    for j, r in enumerate(rods):
        if tensions[j] != 0 and abs(r.hole_local_m[1]) > tol * r_scale:
            return False
        mirror = [
            i
            for i, o in enumerate(rods)
            if abs(o.hole_local_m[0] - r.hole_local_m[0]) <= tol * r_scale
            and abs(o.hole_local_m[1] + r.hole_local_m[1]) <= tol * r_scale
            and o.termination_disk == r.termination_disk
            and o.wire == r.wire
            and tensions[i] == tensions[j]
        ]
        if not mirror:
            return False
    return True


def build_layout(design: RobotDesign, load: BoundLoad, planar: bool) -> Layout:
    """The arrays of the problem; ``planar`` merges mirror-image rods.  ``load`` is bound to
    ``design`` (:meth:`vp_model.loadcase.LoadCase.bind`, at :func:`fea_reference.rods.solve_static`)."""
    if not design.has_disks:
        raise ValueError("design has no disks (bare wire): the rods reference needs disks with holes")
    seg0 = design.segments[0]
    cores = {seg.core for seg in design.segments}
    if len(cores) != 1:
        raise ValueError("design.segments[*].core: the rods reference needs one core wire along the robot")
    core_ei, core_gj, core_rho_a = _wire_checks("design.segments[0].core", seg0.core)
    rods = design.rods
    tensions = load.tensions
    groups: list[list[int]] = []
    for j, r in enumerate(rods):
        _wire_checks(f"design.segments[{r.segment - 1}].rod", r.wire)
        if planar:
            for g in groups:
                o = rods[g[0]]
                if (
                    abs(o.hole_local_m[0] - r.hole_local_m[0]) <= 1e-15
                    and o.termination_disk == r.termination_disk
                    and o.wire == r.wire
                    and tensions[g[0]] == tensions[j]
                ):
                    g.append(j)
                    break
            else:
                groups.append([j])
        else:
            groups.append([j])
    hole = np.array([rods[g[0]].hole_local_m for g in groups], dtype=float).reshape(-1, 3)
    if planar:
        hole[:, 1] = 0.0
    count = np.array([len(g) for g in groups], dtype=float)
    wires = [_wire_checks("rod", rods[g[0]].wire) for g in groups]
    mass, _ = disk_rigid_bodies(design)
    return Layout(
        n_disks=design.n_disks,
        spans_m=np.asarray(design.disk_spacings_m, dtype=float),
        disk_mass_kg=np.asarray(mass, dtype=float),
        gravity=np.asarray(load.gravity, dtype=float),
        core_ei=core_ei,
        core_gj=core_gj,
        core_rho_a=core_rho_a,
        hole_local_m=hole,
        term=np.array([rods[g[0]].termination_disk for g in groups], dtype=int),
        rod_ei=np.array([w[0] for w in wires]) * count,
        rod_gj=np.array([w[1] for w in wires]) * count,
        rod_rho_a=np.array([w[2] for w in wires]) * count,
        tension=np.array([tensions[g[0]] for g in groups], dtype=float) * count,
        count=count,
        names=tuple(tuple(rods[i].name for i in g) for g in groups),
    )
