"""The robot's solids, derived from the one design (never retyped).

Coordinates: the base frame of :mod:`vp_model.design` -- z along the robot axis, the
clamp face at z = 0.  The core wire runs from z = 0 to ``design.length_m``; disk k
(1-based) is a cylinder of the disk diameter centred at ``design.disk_arc_lengths_m[k-1]``
and ``thickness`` long, so the last disk overhangs the wire end by half its thickness
(its bore is empty there).  Rods (``bonded`` only) run from the clamp face to the far
face of their terminating disk, at their hole positions of Eq. (52).

Routing holes: in the ``smeared`` representation the disks keep their routing holes
(diameter ``Disk.hole_diameter_m``) as voids, so the disk masses equal
:func:`vp_model.design.disk_rigid_bodies`; in ``bonded`` the rod fills its hole and the
clearance (hole diameter minus rod diameter) is treated as disk material (the glue of a
bonded joint; 0.3 % of a disk's mass for the prototype).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vp_model.design import Material, RobotDesign

__all__ = ["Circle", "DiskSolid", "RodSolid", "RobotSolids", "robot_solids"]


@dataclass(frozen=True)
class Circle:
    """A circle in the cross-section plane (m)."""

    x: float
    y: float
    radius: float


@dataclass(frozen=True)
class DiskSolid:
    #: 1-based disk index.
    index: int
    z0: float
    z1: float
    radius: float
    material: Material
    #: Voids (routing holes) through this disk.
    holes: tuple[Circle, ...]

    @property
    def name(self) -> str:
        return f"disk_{self.index}"

    @property
    def z_centre(self) -> float:
        return 0.5 * (self.z0 + self.z1)


@dataclass(frozen=True)
class RodSolid:
    #: Paper name "s-j".
    rod: str
    circle: Circle
    z0: float
    z1: float
    material: Material

    @property
    def name(self) -> str:
        return "rod_" + self.rod.replace("-", "_")


@dataclass(frozen=True)
class RobotSolids:
    """Every solid of one rod representation (``smeared`` or ``bonded``)."""

    core: Circle
    core_length_m: float
    disks: tuple[DiskSolid, ...]
    rods: tuple[RodSolid, ...]
    #: Disk centres (m), shape (n_disks, 3): the points where results are sampled.
    disk_centres_m: np.ndarray
    #: Segment boundaries along z (m): segment s spans [bounds[s-1], bounds[s]].
    segment_bounds_m: np.ndarray

    @property
    def z_max(self) -> float:
        zs = [self.core_length_m] + [d.z1 for d in self.disks] + [r.z1 for r in self.rods]
        return max(zs)

    def names(self) -> list[str]:
        """Physical-group names of the volumes: core, disk_k, rod_s_j."""
        return ["core"] + [d.name for d in self.disks] + [r.name for r in self.rods]

    def circles(self) -> list[Circle]:
        """Every distinct circle of the cross-section (core, holes, rods)."""
        out: list[Circle] = [self.core]
        for c in [h for d in self.disks for h in d.holes] + [r.circle for r in self.rods]:
            if c not in out:
                out.append(c)
        return out


def robot_solids(design: RobotDesign, rods: str = "smeared") -> RobotSolids:
    """The solids of ``design`` for the rod representation ``rods``."""
    if rods not in ("smeared", "bonded"):
        raise ValueError(f"--rods {rods!r} is not supported by the solid model; choose smeared or bonded")
    s = design.disk_arc_lengths_m
    seg_of = design.disk_segment
    core_wires = {seg.core.diameter_m for seg in design.segments}
    if len(core_wires) != 1:
        raise ValueError("the solid mesher needs one core diameter for the whole robot, got "
                         f"{sorted(core_wires)} m")
    core = Circle(0.0, 0.0, design.segments[0].core.diameter_m / 2.0)
    disks = []
    for i in range(design.n_disks):
        seg = design.segments[seg_of[i]]
        d = seg.disk
        if d is None:
            continue
        holes: list[Circle] = []
        if rods == "smeared" and d.hole_diameter_m > 0:
            for r in design.rods:
                if r.termination_disk >= i + 1:
                    holes.append(Circle(round(r.hole_local_m[0], 12), round(r.hole_local_m[1], 12),
                                        d.hole_diameter_m / 2.0))
        disks.append(DiskSolid(i + 1, float(s[i] - d.thickness_m / 2), float(s[i] + d.thickness_m / 2),
                               d.radius_m, d.material, tuple(holes)))
    rod_solids = []
    if rods == "bonded":
        for r in design.rods:
            k = r.termination_disk - 1
            seg = design.segments[seg_of[k]]
            half = seg.disk.thickness_m / 2 if seg.disk is not None else 0.0
            rod_solids.append(RodSolid(
                r.name, Circle(round(r.hole_local_m[0], 12), round(r.hole_local_m[1], 12), r.wire.diameter_m / 2),
                0.0, float(s[k] + half), r.wire.material))
    centres = np.column_stack([np.zeros(len(s)), np.zeros(len(s)), s])
    bounds = np.concatenate([[0.0], [s[design.segment_last_disk(k + 1) - 1] for k in range(design.n_segments)]])
    return RobotSolids(core, design.length_m, tuple(disks), tuple(rod_solids), centres, bounds)
