"""The robot's physical description: one source of truth for every model.

A :class:`RobotDesign` is a frozen tree of dataclasses (segments, disks, wires,
materials) in SI units.  Every model derives what it needs from it: the VP model
its lumped bodies (:mod:`vp_model.lumping`), the beam model its sections and rigid
disks, the mesher its solids.  Nobody re-types Table 1.

Conventions (paper, Secs. 2.2, 3, 5, 6.6)
-----------------------------------------
* Base frame x0 y0 z0: z0 is the robot axis at the clamp, gravity acts along -x0
  for the prototype (the axis is horizontal).
* Disks are numbered 1..n from the base; disk i's centre sits at arc length
  ``s_i = sum of the spacings up to i`` along the core (the VP frame at the end of
  subsegment i).  The core runs from the clamp (s = 0) to the last disk's centre.
* Rods are named ``"s-j"``: rod j of segment s, terminating at the last disk of
  segment s (or at ``rod_termination_disk``) and passing through every disk before
  it.  Hole angles follow Eq. (52) unless given explicitly.

The prototype (:func:`prototype`) is Table 1 of the paper with the Sec. 6.6 geometry; the
print's illegible values are assumed (gravity, :mod:`vp_model.loadcase`) or derived from the
geometry (axial inertia, :mod:`vp_model.lumping`).

This module holds the schema: the dataclasses, the validation of their fields, the prototype.
Beside it, and importable from here: :mod:`vp_model.design_io` (the TOML round trip,
:func:`save_design` / :func:`load_design`, generic over the dataclasses' fields, so a field
is still added in one place) and :mod:`vp_model.design_derived` (what a design implies: its
rods, :class:`RodInfo`, the check of their holes, :func:`disk_rigid_bodies`).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .design_checks import _check_angles, _check_nonneg_int, _check_positive, _check_type, _is_number
from .design_derived import (
    RodInfo,
    TendonRoute,
    check_rod_holes,
    check_tendons,
    disk_rigid_bodies,
    rod_infos,
    tendon_routes,
)
from .design_dict import design_to_dict
from .design_tendon import Tendon
from .results import InputError

__all__ = [
    "Material",
    "Wire",
    "Disk",
    "Segment",
    "RobotDesign",
    "RodInfo",
    "Tendon",
    "TendonRoute",
    "STEEL_A228",
    "ABS",
    "prototype",
    "bare_wire",
    "design_to_dict",
    "disk_rigid_bodies",
]


@dataclass(frozen=True)
class Material:
    """An isotropic linear-elastic material."""

    #: Display name.
    name: str
    #: Young's modulus E (Pa).
    youngs_modulus_pa: float
    #: Mass density rho (kg/m^3).
    density_kg_m3: float
    #: Poisson ratio nu (-), in [0, 0.5).
    poisson_ratio: float
    #: Where the numbers come from ("Table 1", "assumed: typical ...").
    provenance: str = ""
    #: Shear modulus G (Pa) when given; ``None`` (default): from E and nu (:attr:`shear_modulus_pa`).
    given_shear_modulus_pa: float | None = None

    def __post_init__(self) -> None:
        _check_type("Material", "name", self.name, str)
        if self.given_shear_modulus_pa is not None:
            _check_positive("Material", "given_shear_modulus_pa", self.given_shear_modulus_pa)
        _check_type("Material", "provenance", self.provenance, str)
        _check_positive("Material", "youngs_modulus_pa", self.youngs_modulus_pa)
        _check_positive("Material", "density_kg_m3", self.density_kg_m3)
        if not (_is_number(self.poisson_ratio) and 0.0 <= self.poisson_ratio < 0.5):
            raise InputError(
                f"Material.poisson_ratio must lie in [0, 0.5), got {self.poisson_ratio!r}", field="poisson_ratio"
            )

    @property
    def shear_modulus_pa(self) -> float:
        """G (Pa): the given value, else E / (2 (1 + nu))."""
        if self.given_shear_modulus_pa is not None:
            return float(self.given_shear_modulus_pa)
        return self.youngs_modulus_pa / (2.0 * (1.0 + self.poisson_ratio))


@dataclass(frozen=True)
class Wire:
    """A straight wire of circular cross-section (the core or an actuation rod)."""

    #: Diameter d (m).
    diameter_m: float
    material: Material

    def __post_init__(self) -> None:
        _check_positive("Wire", "diameter_m", self.diameter_m)
        _check_type("Wire", "material", self.material, Material)

    @property
    def area_m2(self) -> float:
        """Cross-section area pi d^2 / 4 (m^2)."""
        return math.pi * self.diameter_m**2 / 4.0

    @property
    def second_moment_m4(self) -> float:
        """Second moment of area J_xx = pi d^4 / 64 (m^4), Table 1's J_xx,c and J_xx,r."""
        return math.pi * self.diameter_m**4 / 64.0

    @property
    def polar_moment_m4(self) -> float:
        """Polar second moment J_p = pi d^4 / 32 (m^4)."""
        return 2.0 * self.second_moment_m4

    @property
    def bending_stiffness_n_m2(self) -> float:
        """E J (N m^2), the factor of Eqs. (23) and (27)."""
        return self.material.youngs_modulus_pa * self.second_moment_m4

    @property
    def torsional_stiffness_n_m2(self) -> float:
        """G J_p (N m^2), G = E / (2 (1 + nu)): the twist stiffness of the torsion model."""
        return self.material.shear_modulus_pa * self.polar_moment_m4

    @property
    def line_density_kg_m(self) -> float:
        """Mass per unit length rho A (kg/m)."""
        return self.material.density_kg_m3 * self.area_m2


@dataclass(frozen=True)
class Disk:
    """A rigid spacer disk mounted on the core (a solid cylinder with routing holes)."""

    #: Outer diameter (m).
    diameter_m: float
    #: Thickness along the core (m).
    thickness_m: float
    material: Material
    #: Diameter of each routing hole (m); 0 means the holes are ignored.
    hole_diameter_m: float = 0.0

    def __post_init__(self) -> None:
        _check_positive("Disk", "diameter_m", self.diameter_m)
        _check_positive("Disk", "thickness_m", self.thickness_m)
        _check_type("Disk", "material", self.material, Material)
        if not (_is_number(self.hole_diameter_m) and math.isfinite(self.hole_diameter_m) and self.hole_diameter_m >= 0):
            raise InputError(
                f"Disk.hole_diameter_m must be a finite number >= 0 (m), got {self.hole_diameter_m!r}",
                field="hole_diameter_m",
            )

    @property
    def radius_m(self) -> float:
        return self.diameter_m / 2.0


@dataclass(frozen=True)
class Segment:
    """One actuated segment: ``n_disks`` disks, equally spaced, and its rods.

    The segment's rods terminate at its last disk (Sec. 5) unless
    ``rod_termination_disk`` names another (global, 1-based) disk.
    """

    #: Number of disks in the segment (>= 1).
    n_disks: int
    #: Spacing L_0 between consecutive disks, and from the previous segment's last
    #: disk (or the base) to this segment's first disk (m).
    disk_spacing_m: float
    #: The elastic core within this segment.
    core: Wire
    #: The actuation rods that terminate in this segment.
    rod: Wire
    #: The disks of this segment; ``None`` for a bare wire (stations without bodies).
    disk: Disk | None
    #: Number of rods terminating in this segment (3 in the paper; 0 allowed).
    n_rods: int = 3
    #: Routing-hole radius r_h: distance of every hole from the disk centre (m).
    hole_radius_m: float = 0.0125
    #: Explicit hole angles alpha (rad) of this segment's rods; ``None`` = Eq. (52).
    hole_angles_rad: tuple[float, ...] | None = None
    #: Global 1-based disk where this segment's rods end; ``None`` = its last disk.
    rod_termination_disk: int | None = None
    #: Table 1's lumped disk mass m_i (kg) (disk + core + rods), if published.
    published_disk_mass_kg: float | None = None
    #: Table 1's printed radial inertia I_xx,lcl (kg m^2), if published (doubtful).
    published_radial_inertia_kg_m2: float | None = None

    def __post_init__(self) -> None:
        _check_nonneg_int("Segment", "n_disks", self.n_disks, minimum=1)
        _check_positive("Segment", "disk_spacing_m", self.disk_spacing_m)
        _check_nonneg_int("Segment", "n_rods", self.n_rods, minimum=0)
        _check_type("Segment", "core", self.core, Wire)
        _check_type("Segment", "rod", self.rod, Wire)
        _check_type("Segment", "disk", self.disk, Disk, optional=True)
        if self.n_rods > 0:
            _check_positive("Segment", "hole_radius_m", self.hole_radius_m)
        if self.hole_angles_rad is not None:
            object.__setattr__(self, "hole_angles_rad", _check_angles(self.hole_angles_rad, self.n_rods))
        if self.rod_termination_disk is not None:  # True is not disk 1
            _check_nonneg_int("Segment", "rod_termination_disk", self.rod_termination_disk, minimum=1)
        for name in ("published_disk_mass_kg", "published_radial_inertia_kg_m2"):
            value = getattr(self, name)
            if value is not None:
                _check_positive("Segment", name, value)
        if self.disk is not None:
            bore = self.core.diameter_m
            if self.disk.diameter_m <= bore:
                raise InputError(
                    f"Disk.diameter_m = {self.disk.diameter_m} m must exceed the core diameter {bore} m "
                    "(a disk no wider than its bore has no material)",
                    field="diameter_m",
                )
            if self.disk.thickness_m >= self.disk_spacing_m:
                raise InputError(
                    f"Disk.thickness_m = {self.disk.thickness_m} m must be less than the disk spacing "
                    f"{self.disk_spacing_m} m (disks would touch or overlap)",
                    field="thickness_m",
                )
        if self.disk is not None and self.n_rods > 0:
            r_out = self.hole_radius_m + self.disk.hole_diameter_m / 2.0
            if r_out >= self.disk.radius_m:
                raise InputError(
                    f"Segment.hole_radius_m = {self.hole_radius_m} m puts the holes outside the "
                    f"disk: hole_radius_m + hole_diameter_m/2 must be < disk radius "
                    f"{self.disk.radius_m} m",
                    field="hole_radius_m",
                )
            r_in = self.hole_radius_m - max(self.disk.hole_diameter_m, self.rod.diameter_m) / 2.0
            if r_in <= self.core.diameter_m / 2.0:
                raise InputError(
                    f"Segment.hole_radius_m = {self.hole_radius_m} m puts the holes into the core: "
                    f"it must exceed core radius + hole radius = "
                    f"{self.core.diameter_m / 2 + max(self.disk.hole_diameter_m, self.rod.diameter_m) / 2} m",
                    field="hole_radius_m",
                )
        if self.disk is None and self.n_rods > 0:
            raise InputError(
                f"Segment.n_rods = {self.n_rods}: rods need disks to pass and end at (disk is None); "
                "set n_rods = 0 or give the segment disks",
                field="n_rods",
            )
        if self.disk is not None and self.rod.diameter_m > self.disk.hole_diameter_m > 0:
            raise InputError(
                f"Disk.hole_diameter_m = {self.disk.hole_diameter_m} m is smaller than the rod "
                f"diameter {self.rod.diameter_m} m (0 ignores the holes)",
                field="hole_diameter_m",
            )

    @property
    def length_m(self) -> float:
        """Core length inside the segment (m)."""
        return self.n_disks * self.disk_spacing_m


@dataclass(frozen=True)
class RobotDesign:
    """A multisegment rod-driven continuum robot (Fig. 1), in SI units."""

    segments: tuple[Segment, ...]
    name: str = "custom"
    #: Free-text provenance of the design's numbers.
    provenance: str = ""
    #: Tendons (tendon-driven robots), beside or instead of the segments' rods.
    tendons: tuple[Tendon, ...] = ()

    def __post_init__(self) -> None:
        segs = self.segments
        if isinstance(segs, (str, bytes, dict, Segment)) or not hasattr(segs, "__iter__"):
            raise InputError(
                f"RobotDesign.segments must be a sequence of Segment, got {type(segs).__name__}", field="segments"
            )
        object.__setattr__(self, "segments", tuple(segs))
        _check_type("RobotDesign", "name", self.name, str)
        _check_type("RobotDesign", "provenance", self.provenance, str)
        if len(self.segments) == 0:
            raise InputError("RobotDesign.segments must hold at least one segment, got 0", field="segments")
        for s, seg in enumerate(self.segments):
            _check_type("RobotDesign", f"segments[{s}]", seg, Segment)
        for s, seg in enumerate(self.segments):
            if seg.rod_termination_disk is not None and not (1 <= seg.rod_termination_disk <= self.n_disks):
                raise InputError(
                    f"segments[{s}].rod_termination_disk = {seg.rod_termination_disk!r}: rods must end at a disk in "
                    f"1..{self.n_disks} (the last disk)",
                    field="rod_termination_disk",
                )
        check_rod_holes(self)
        if isinstance(self.tendons, (str, bytes, dict, Tendon)) or not hasattr(self.tendons, "__iter__"):
            raise InputError(
                f"RobotDesign.tendons must be a sequence of Tendon, got {type(self.tendons).__name__}", field="tendons"
            )
        object.__setattr__(self, "tendons", tuple(self.tendons))
        for k, t in enumerate(self.tendons):
            _check_type("RobotDesign", f"tendons[{k}]", t, Tendon)
        check_tendons(self)

    # --- derived geometry -------------------------------------------------------------
    @property
    def n_segments(self) -> int:
        return len(self.segments)

    @property
    def n_disks(self) -> int:
        return sum(seg.n_disks for seg in self.segments)

    @property
    def has_disks(self) -> bool:
        return any(seg.disk is not None for seg in self.segments)

    @property
    def disk_spacings_m(self) -> np.ndarray:
        """Spacing before each disk, L_0 of Table 1 (m), shape (n_disks,)."""
        return np.concatenate([np.full(seg.n_disks, seg.disk_spacing_m) for seg in self.segments])

    @property
    def disk_arc_lengths_m(self) -> np.ndarray:
        """Arc length s_i of each disk centre along the core from the clamp (m)."""
        return np.cumsum(self.disk_spacings_m)

    @property
    def length_m(self) -> float:
        """Core length from the clamp to the last disk's centre (m)."""
        return float(self.disk_arc_lengths_m[-1])

    @property
    def disk_segment(self) -> np.ndarray:
        """Segment index (0-based) of each disk, shape (n_disks,)."""
        return np.concatenate([np.full(seg.n_disks, s) for s, seg in enumerate(self.segments)])

    def segment_last_disk(self, s: int) -> int:
        """Global 1-based index of the last disk of segment ``s`` (1-based)."""
        return sum(seg.n_disks for seg in self.segments[:s])

    @functools.cached_property
    def rods(self) -> tuple[RodInfo, ...]:
        """All rods ordered as the tension vector T of Eq. (51) (:func:`~vp_model.design_derived.rod_infos`)."""
        return rod_infos(self)

    @functools.cached_property
    def rod_names(self) -> tuple[str, ...]:
        return tuple(r.name for r in self.rods)

    @property
    def tendon_names(self) -> tuple[str, ...]:
        return tuple(t.name for t in self.tendons)

    @functools.cached_property
    def tendon_routes(self) -> tuple[TendonRoute, ...]:
        """Every tendon's eyelets and termination (:func:`~vp_model.design_derived.tendon_routes`)."""
        return tendon_routes(self)

    def tendon(self, name: str) -> Tendon:
        for t in self.tendons:
            if t.name == name:
                return t
        raise ValueError(f"unknown tendon {name!r}; this design has tendons {', '.join(self.tendon_names) or 'none'}")

    def rod(self, name: str) -> RodInfo:
        for r in self.rods:
            if r.name == name:
                return r
        raise ValueError(f"unknown rod {name!r}; this design has rods {', '.join(self.rod_names) or 'none'}")

    def replace(self, **changes: Any) -> RobotDesign:
        return dataclasses.replace(self, **changes)

    def with_segments(self, **changes: Any) -> RobotDesign:
        """A copy with ``changes`` applied to every segment (e.g. ``disk=None``)."""
        return dataclasses.replace(self, segments=tuple(dataclasses.replace(seg, **changes) for seg in self.segments))

    def fingerprint(self) -> str:
        """A stable hash of the design (for caches)."""
        import hashlib
        import json

        blob = json.dumps(design_to_dict(self), sort_keys=True).encode()
        return hashlib.sha256(blob).hexdigest()[:16]


# --- the paper's prototype --------------------------------------------------------------

#: Spring steel ASTM A228 (Sec. 6.6).  E from Table 1; density and Poisson ratio are
#: typical handbook values (not in the paper).
STEEL_A228 = Material(
    name="spring steel ASTM A228",
    youngs_modulus_pa=2.100e11,
    density_kg_m3=7850.0,
    poisson_ratio=0.30,
    provenance="E: Table 1; density, Poisson ratio: assumed (typical ASTM A228 values)",
)

#: ABS plastic (Sec. 6.6).  The paper gives no ABS properties: typical values, assumed.
#: The density reproduces the disk mass implied by Table 1 (about 1.48 g).
ABS = Material(
    name="ABS",
    youngs_modulus_pa=2.2e9,
    density_kg_m3=1050.0,
    poisson_ratio=0.35,
    provenance="assumed: typical ABS (E 2.0-2.4 GPa, rho 1040-1060 kg/m^3, nu 0.35)",
)


def prototype() -> RobotDesign:
    """The paper's two-segment, eight-disk, six-rod prototype (Table 1, Sec. 6.6)."""
    wire = Wire(diameter_m=1.04e-3, material=STEEL_A228)
    disk = Disk(diameter_m=30e-3, thickness_m=2e-3, material=ABS, hole_diameter_m=1.75e-3)
    common = dict(disk_spacing_m=30e-3, core=wire, rod=wire, disk=disk, n_rods=3, hole_radius_m=12.5e-3)
    return RobotDesign(
        segments=(
            Segment(n_disks=4, published_disk_mass_kg=2.869e-3, published_radial_inertia_kg_m2=7.690e-6, **common),
            Segment(n_disks=4, published_disk_mass_kg=2.269e-3, published_radial_inertia_kg_m2=3.894e-6, **common),
        ),
        name="Rone & Ben-Tzvi 2014 prototype",
        provenance="Table 1 (reconstructed, docs/READING-NOTES.md) and Sec. 6.6",
    )


def bare_wire(
    length_m: float = 0.24, diameter_m: float = 1.04e-3, stations: int = 8, material: Material = STEEL_A228
) -> RobotDesign:
    """A clamped wire without disks or rods (for closed-form checks)."""
    _check_positive("bare_wire", "length_m", length_m)
    _check_nonneg_int("bare_wire", "stations", stations, minimum=1)
    w = Wire(diameter_m=diameter_m, material=material)
    return RobotDesign(
        segments=(Segment(n_disks=stations, disk_spacing_m=length_m / stations, core=w, rod=w, disk=None, n_rods=0),),
        name="bare wire",
    )
