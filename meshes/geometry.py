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

The naming scheme of the mesh's volumes lives here and nowhere else: ``core``,
``disk_k`` (k = 1-based disk index) and ``rod_s_j`` (rod "s-j").  With the mesh come
:class:`MeshSolid` records (:meth:`RobotSolids.parts`), one per named volume, holding
its kind, z-bounds and material(s), so a consumer (the solid model) never parses a
name or goes back to the design for a material.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vp_model.design import Material, RobotDesign
from vp_model.results import InputError

__all__ = [
    "Circle",
    "DiskSolid",
    "RodSolid",
    "RobotSolids",
    "MeshSolid",
    "SOLID_KINDS",
    "robot_solids",
    "segment_bounds",
    "segment_index",
    "CORE_NAME",
]

#: Kinds of named volume.
SOLID_KINDS = ("core", "disk", "rod")
#: Name of the core wire's volume.
CORE_NAME = "core"


def segment_bounds(design: RobotDesign) -> np.ndarray:
    """Segment boundaries along z (m): segment s (0-based) spans ``[b[s], b[s + 1]]``.

    ``b[0] = 0`` (the clamp face); ``b[s + 1]`` is the centre of segment s's last disk.
    """
    s = design.disk_arc_lengths_m
    return np.concatenate([[0.0], [s[design.segment_last_disk(k + 1) - 1] for k in range(design.n_segments)]])


def segment_index(bounds_m: np.ndarray, z: np.ndarray) -> np.ndarray:
    """0-based index of the piece ``[bounds_m[i], bounds_m[i + 1])`` holding each ``z`` (clipped to the ends)."""
    b = np.asarray(bounds_m, dtype=float)
    return np.clip(np.searchsorted(b, np.asarray(z, dtype=float), side="right") - 1, 0, len(b) - 2)


@dataclass(frozen=True)
class MeshSolid:
    """What the geometry knows about one named volume of the mesh.

    A solid may span several segments with different materials (the core):
    ``materials[i]`` fills ``bounds_m[i] <= z < bounds_m[i + 1]`` (:meth:`piece_at`).
    """

    #: Physical-group (subdomain) name in the mesh: "core", "disk_k" or "rod_s_j".
    name: str
    #: One of :data:`SOLID_KINDS`.
    kind: str
    #: Axial extent (m).
    z0: float
    z1: float
    #: Material of each piece along z (one piece for a disk or a rod).
    materials: tuple[Material, ...]
    #: z bounds of the pieces, ``len(materials) + 1`` values (m).
    bounds_m: tuple[float, ...]
    #: 0-based segment of the solid (a disk's segment; a rod's terminating disk's; the core: 0, its first).
    segment: int = 0
    #: 1-based disk index (disks only).
    disk: int | None = None
    #: Paper rod name "s-j" (rods only).
    rod: str | None = None

    @property
    def material(self) -> Material:
        """The material of a single-piece solid (the first piece's otherwise)."""
        return self.materials[0]

    def piece_at(self, z: np.ndarray) -> np.ndarray:
        """Index into :attr:`materials` at axial positions ``z`` (m)."""
        return segment_index(self.bounds_m, z)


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
    #: 0-based segment the disk belongs to.
    segment: int = 0

    @property
    def name(self) -> str:
        return f"disk_{self.index}"

    def part(self) -> MeshSolid:
        return MeshSolid(
            self.name,
            "disk",
            self.z0,
            self.z1,
            (self.material,),
            (self.z0, self.z1),
            segment=self.segment,
            disk=self.index,
        )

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
    #: 0-based segment of the rod's terminating disk.
    segment: int = 0

    @property
    def name(self) -> str:
        return "rod_" + self.rod.replace("-", "_")

    def part(self) -> MeshSolid:
        return MeshSolid(
            self.name, "rod", self.z0, self.z1, (self.material,), (self.z0, self.z1), segment=self.segment, rod=self.rod
        )


@dataclass(frozen=True)
class RobotSolids:
    """Every solid of one rod representation (``smeared`` or ``bonded``)."""

    core: Circle
    core_length_m: float
    disks: tuple[DiskSolid, ...]
    rods: tuple[RodSolid, ...]
    #: Disk centres (m), shape (n_disks, 3): the points where results are sampled.
    disk_centres_m: np.ndarray
    #: Segment boundaries along z (m): segment s spans [bounds[s-1], bounds[s]] (:func:`segment_bounds`).
    segment_bounds_m: np.ndarray
    #: The core wire's material in each segment.
    core_materials: tuple[Material, ...] = ()

    @property
    def z_max(self) -> float:
        zs = [self.core_length_m] + [d.z1 for d in self.disks] + [r.z1 for r in self.rods]
        return max(zs)

    def names(self) -> list[str]:
        """Physical-group names of the volumes: core, disk_k, rod_s_j."""
        return [CORE_NAME] + [d.name for d in self.disks] + [r.name for r in self.rods]

    def parts(self) -> dict[str, MeshSolid]:
        """Name -> :class:`MeshSolid` of every volume, in the order of :meth:`names`."""
        b = tuple(float(x) for x in self.segment_bounds_m)
        core = MeshSolid(CORE_NAME, "core", 0.0, float(self.core_length_m), tuple(self.core_materials), b)
        out = {CORE_NAME: core}
        out.update({d.name: d.part() for d in self.disks})
        out.update({r.name: r.part() for r in self.rods})
        return out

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
        raise InputError(f"rods={rods!r} is not supported by the solid model; choose smeared or bonded", field="rods")
    s = design.disk_arc_lengths_m
    seg_of = design.disk_segment
    core_wires = {seg.core.diameter_m for seg in design.segments}
    if len(core_wires) != 1:
        raise InputError(f"the solid mesher needs one core diameter for the whole robot, got {sorted(core_wires)} m")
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
                    holes.append(
                        Circle(round(r.hole_local_m[0], 12), round(r.hole_local_m[1], 12), d.hole_diameter_m / 2.0)
                    )
        disks.append(
            DiskSolid(
                i + 1,
                float(s[i] - d.thickness_m / 2),
                float(s[i] + d.thickness_m / 2),
                d.radius_m,
                d.material,
                tuple(holes),
                segment=int(seg_of[i]),
            )
        )
    rod_solids = []
    if rods == "bonded":
        for r in design.rods:
            k = r.termination_disk - 1
            seg = design.segments[seg_of[k]]
            half = seg.disk.thickness_m / 2 if seg.disk is not None else 0.0
            rod_solids.append(
                RodSolid(
                    r.name,
                    Circle(round(r.hole_local_m[0], 12), round(r.hole_local_m[1], 12), r.wire.diameter_m / 2),
                    0.0,
                    float(s[k] + half),
                    r.wire.material,
                    segment=int(seg_of[k]),
                )
            )
    centres = np.column_stack([np.zeros(len(s)), np.zeros(len(s)), s])
    return RobotSolids(
        core,
        design.length_m,
        tuple(disks),
        tuple(rod_solids),
        centres,
        segment_bounds(design),
        tuple(seg.core.material for seg in design.segments),
    )
