"""Lumped bodies and the VP model's frames, derived from the design (Sec. 2.2, Fig. 2).

The VP model carries one rigid body per frame.  With one subsegment per disk spacing
(the paper) the frames are the disks; with ``subsegments = n > 1`` each spacing is split
into n circular arcs (2 n coordinates per spacing) and the intermediate frames carry
either the wire's tributary mass (``wire="tributary"``, the default) or no mass
(``wire="paper"``: the wire stays lumped at the disks).  Contacts with rods happen only at disks.

The default and the presets (:data:`LUMPINGS`, :meth:`Lumping.named`)
--------------------------------------------------------------------
``Lumping()`` = ``Lumping.named("tributary")``: masses and inertias from the geometry of the
core, the rods and the disks, each arc's wire split between the frames that bound it.  It is
the actual mass distribution lumped over the subsegments, so the VP converges with refinement
to the rods and beam references (which use the same geometry masses): the prototype's gravity
tip sag (coupled contact) is -0.25 % from the rods reference at n = 1, -0.04 % at n = 2,
-0.009 % at n = 4 (Table 1's disk masses with tributary wire stay +0.16 % off at n = 4).  It
runs in the compiled kernels unchanged.  A consistent treatment (the
wire spread along each arc) was measured and not taken: with the arcs' kinematics it is
further from the references than tributary lumping at n = 1 and 2 on the prototype and five
sweep designs (:mod:`validation.studies.lumping_choice`).

``Lumping.paper()`` = ``Lumping.named("paper")`` (``mass="table1", inertia="geometry",
wire="paper"``): what Table 1 implies, kept by name to reproduce the paper's numbers
(Figs. 5-14, Table 2; the paper's f1 = 7.81 Hz also takes Table 1's printed radial inertia,
``Lumping("table1", "table1", "paper")``).  It drops half of subsegment 1's wire and puts disk
8's rods beyond the tip, and Table 1's disk masses are not the geometry's, so it does not
converge to the references (coupled contact, prototype gravity sag: +6.9 % from the beam
reference at n = 1, +7.4 % at n = 4).  :attr:`Lumping.name` is the preset's name
(``"custom"`` for any other combination), :attr:`Lumping.label` the name or the three fields.

Mass and inertia choices (:class:`Lumping`)
-------------------------------------------
``mass``
    ``"geometry"`` (default): disk body from its geometry
    (:func:`vp_model.design.disk_rigid_bodies`) plus wire; ``"table1"``: Table 1's lumped disk
    masses (2.869 g proximal, 2.269 g distal) where the design publishes them, geometry otherwise.
``inertia``
    ``"geometry"`` (default): disk body plus wire pieces by the parallel-axis theorem;
    ``"table1"``: Table 1's printed radial inertia (7.690e-6 / 3.894e-6 kg m^2; doubtful,
    about 30x the geometric value) for I_xx = I_yy, I_zz from geometry.
``wire``
    ``"tributary"`` (default): every arc's wire is split half-and-half between the two frames
    that bound it, with the rods actually present (the half at the clamp is held by it);
    ``"paper"``: each disk carries one spacing L_0 of core and of the rods of the
    subsegment before it, centred on the disk (what Table 1's masses imply: the first
    half of subsegment 1 is dropped and disk 8 carries rods beyond the tip, Sec. 6.5).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .design import RobotDesign, disk_rigid_bodies
from .results import InputError

__all__ = ["Lumping", "LUMPINGS", "Frames", "build_frames"]

_MASS = ("table1", "geometry")
_INERTIA = ("geometry", "table1")
_WIRE = ("paper", "tributary")


@dataclass(frozen=True)
class Lumping:
    """How wire and disk mass are lumped onto the VP model's rigid bodies.

    The default is tributary lumping of the geometry's masses (see the module text);
    :meth:`paper` is the paper's (Table 1), :meth:`named` any preset of :data:`LUMPINGS`."""

    mass: str = "geometry"
    inertia: str = "geometry"
    wire: str = "tributary"

    def __post_init__(self) -> None:
        for name, allowed in (("mass", _MASS), ("inertia", _INERTIA), ("wire", _WIRE)):
            if getattr(self, name) not in allowed:
                raise InputError(f"Lumping.{name} must be one of {allowed}, got {getattr(self, name)!r}", field=name)

    @classmethod
    def paper(cls) -> Lumping:
        """The paper's lumping (Table 1's disk masses, one spacing of wire centred on each disk):
        for reproducing the paper's numbers, not for comparisons with the references."""
        return cls(mass="table1", inertia="geometry", wire="paper")

    @classmethod
    def named(cls, name: str) -> Lumping:
        """The preset ``name`` of :data:`LUMPINGS` (``"tributary"``: the default; ``"paper"``)."""
        if not isinstance(name, str) or name not in LUMPINGS:
            raise InputError(f"lumping preset must be one of {', '.join(LUMPINGS)}, got {name!r}", field="lumping")
        return LUMPINGS[name]

    @property
    def name(self) -> str:
        """The preset this is (a key of :data:`LUMPINGS`), or ``"custom"``."""
        return next((k for k, v in LUMPINGS.items() if v == self), "custom")

    @property
    def label(self) -> str:
        """The preset's name, or (not a preset) ``"mass/inertia/wire"`` (a table column's text)."""
        name = self.name
        return name if name != "custom" else f"{self.mass}/{self.inertia}/{self.wire}"

    def describe(self) -> dict:
        return {"name": self.name, "mass": self.mass, "inertia": self.inertia, "wire": self.wire}


#: The named lumpings: ``"tributary"`` (the default, ``Lumping()``) and ``"paper"``
#: (:meth:`Lumping.paper`, Table 1's).
LUMPINGS: dict[str, Lumping] = {"tributary": Lumping(), "paper": Lumping.paper()}


@dataclass(frozen=True, eq=False)
class Frames:
    """The VP model's frames and everything the loads need, as arrays (SI units).

    Frames are 0-based: frame m sits at the end of subsegment m; the base is frame -1.
    """

    design: RobotDesign
    subsegments: int
    lumping: Lumping
    #: Arc length of each subsegment (m), shape (S,).
    lengths_m: np.ndarray
    #: Frame index of each disk, shape (n_disks,).
    disk_frames: np.ndarray
    #: Core bending stiffness E_c J_c per subsegment (N m^2), shape (S,).
    core_ej: np.ndarray
    #: Core torsional stiffness G_c J_p,c per subsegment (N m^2), shape (S,): the torsion model
    #: (:mod:`vp_model.twist_kinematics`); the rods carry no torsion.
    core_gj: np.ndarray
    #: Rod bending stiffness E_r J_r per subsegment and rod, 0 where the rod is absent (N m^2), (S, R).
    rod_ej: np.ndarray
    #: Local hole positions of the rods (x, y) (m), shape (R, 2).
    holes_m: np.ndarray
    #: Frame index where each rod terminates, shape (R,).
    rod_end_frames: np.ndarray
    #: Lumped mass per frame (kg), shape (S,).
    mass_kg: np.ndarray
    #: Local principal inertia (I_xx, I_yy, I_zz) per frame about its origin (kg m^2), (S, 3).
    inertia_kg_m2: np.ndarray
    #: Per-segment record of where masses and inertias came from.
    sources: dict = field(default_factory=dict)

    @property
    def n_frames(self) -> int:
        return int(self.lengths_m.size)

    @property
    def n_rods(self) -> int:
        return int(self.holes_m.shape[0])

    def contact_frames(self, rod: int) -> np.ndarray:
        """Frames of the disks where rod ``rod`` touches before its termination disk."""
        end = self.rod_end_frames[rod]
        return self.disk_frames[self.disk_frames < end]

    def describe(self) -> dict:
        return {
            "subsegments": self.subsegments,
            "frames": self.n_frames,
            "lumping": self.lumping.describe(),
            "disk_masses_kg": self.mass_kg[self.disk_frames].tolist(),
            "disk_inertia_kg_m2": self.inertia_kg_m2[self.disk_frames].tolist(),
            "frame_masses_kg": self.mass_kg.tolist(),
            "mass_sources": self.sources,
        }


def build_frames(design: RobotDesign, subsegments: int = 1, lumping: Lumping | None = None) -> Frames:
    """Derive the frames, stiffnesses and lumped bodies of the VP model from the design."""
    lumping = lumping or Lumping()
    if not isinstance(subsegments, (int, np.integer)) or subsegments < 1:
        raise ValueError(f"subsegments must be an integer >= 1, got {subsegments!r}")
    n = int(subsegments)
    nd = design.n_disks
    S = nd * n
    seg_of_disk = design.disk_segment
    seg_of_frame = np.repeat(seg_of_disk, n)
    lengths = np.repeat(design.disk_spacings_m / n, n)
    disk_frames = np.arange(1, nd + 1) * n - 1
    rods = design.rods
    R = len(rods)
    holes = np.array([r.hole_local_m[:2] for r in rods]).reshape(R, 2)
    rod_end = np.array([disk_frames[r.termination_disk - 1] for r in rods], dtype=int)
    # rod j is present in subsegment m iff m <= its termination frame
    present = np.arange(S)[:, None] <= rod_end[None, :]  # (S, R)
    rod_ej_each = np.array([r.wire.bending_stiffness_n_m2 for r in rods]).reshape(R)
    rod_ej = present * rod_ej_each[None, :]
    core_ej = np.array([design.segments[s].core.bending_stiffness_n_m2 for s in seg_of_frame])
    core_gj = np.array([design.segments[s].core.torsional_stiffness_n_m2 for s in seg_of_frame])
    lam_core = np.array([design.segments[s].core.line_density_kg_m for s in seg_of_frame])
    lam_rod = np.array([r.wire.line_density_kg_m for r in rods]).reshape(R)

    body_m, body_I = disk_rigid_bodies(design)
    mass = np.zeros(S)
    inertia = np.zeros((S, 3))

    def wire_piece(m: int, a: float, b: float) -> tuple[float, np.ndarray]:
        """Mass and inertia about a frame of subsegment m's wire on axial interval [a, b]."""
        ell = b - a
        z2 = (b**3 - a**3) / 3.0  # int z^2 dz
        lam_r = lam_rod * present[m]
        mm = (lam_core[m] + lam_r.sum()) * ell
        x2 = float(np.sum(lam_r * holes[:, 0] ** 2)) * ell
        y2 = float(np.sum(lam_r * holes[:, 1] ** 2)) * ell
        lam_tot = lam_core[m] + lam_r.sum()
        I = np.array([y2 + lam_tot * z2, x2 + lam_tot * z2, x2 + y2])
        return mm, I

    # --- wire ---------------------------------------------------------------------------
    if lumping.wire == "paper":
        for d, f in enumerate(disk_frames):
            L0 = design.disk_spacings_m[d]
            mm, I = wire_piece(f, -L0 / 2, L0 / 2)
            mass[f] += mm
            inertia[f] += I
    else:
        for m in range(S):
            h = lengths[m] / 2
            mm, I = wire_piece(m, -h, 0.0)  # distal half to frame m
            mass[m] += mm
            inertia[m] += I
            if m >= 1:
                mm, I = wire_piece(m, 0.0, h)  # proximal half to frame m-1
                mass[m - 1] += mm
                inertia[m - 1] += I
    # --- disk bodies ----------------------------------------------------------------------
    sources: dict = {}
    paper_wire = np.zeros(nd)
    for d, f in enumerate(disk_frames):
        L0 = design.disk_spacings_m[d]
        paper_wire[d] = wire_piece(f, -L0 / 2, L0 / 2)[0]
    for s in range(len(design.segments)):
        sources[f"segment {s + 1}"] = {"mass": "geometry", "inertia": "geometry"}
    for d, f in enumerate(disk_frames):
        seg = design.segments[seg_of_disk[d]]
        key = f"segment {seg_of_disk[d] + 1}"
        m_body = body_m[d]
        if lumping.mass == "table1" and seg.published_disk_mass_kg is not None:
            # the disk body implied by Table 1: published lumped mass minus its L_0 of wire
            m_body = seg.published_disk_mass_kg - paper_wire[d]
            if m_body < 0:
                raise InputError(
                    f"segments[{seg_of_disk[d]}].published_disk_mass_kg = {seg.published_disk_mass_kg:g} kg is less "
                    f"than the wire's own mass over one disk spacing ({paper_wire[d]:.6g} kg): Table 1 lumping "
                    "cannot represent this design (check the wire density), use Lumping(mass='geometry')",
                    field="published_disk_mass_kg",
                )
            sources[key]["mass"] = "table1"
        elif lumping.mass == "table1":
            sources[key]["mass"] = "geometry (no published value)"
        mass[f] += m_body
        inertia[f] += body_I[d]
        if lumping.inertia == "table1":
            if seg.published_radial_inertia_kg_m2 is None:
                sources[key]["inertia"] = "geometry (no published value)"
            else:
                inertia[f, 0] = inertia[f, 1] = seg.published_radial_inertia_kg_m2
                sources[key]["inertia"] = "table1 (radial), geometry (axial)"
    return Frames(
        design=design,
        subsegments=n,
        lumping=lumping,
        lengths_m=lengths,
        disk_frames=disk_frames,
        core_ej=core_ej,
        core_gj=core_gj,
        rod_ej=rod_ej,
        holes_m=holes,
        rod_end_frames=rod_end,
        mass_kg=mass,
        inertia_kg_m2=inertia,
        sources=sources,
    )
