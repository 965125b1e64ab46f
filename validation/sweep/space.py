"""The design space of the sweep: parameters, ranges, the designs they build, and refusal.

Design parameters and ranges (:data:`SPACE`, SI units)
-------------------------------------------------------
``n_segments`` 1-3, ``disks_per_segment`` 2-12, ``spacing_m`` 0.015-0.060,
``hole_radius_m`` 0.006-0.020, ``core_diameter_m`` and ``rod_diameter_m`` 0.6e-3-1.5e-3,
``tension_fraction`` tau = T / T_E, 0.05-1.0 (sampled log-uniformly).  Everything else follows
the prototype: ABS disks 2 mm thick, spring-steel wires, three rods per segment at Eq. (52)'s
angles, hole diameter = rod diameter + 0.71 mm (the prototype's 1.75 mm for 1.04 mm rods),
disk radius = hole radius + 2.5 mm (the prototype's 15 mm for 12.5 mm): the disk grows with
the hole radius, so the hole radius range is a range of robot widths.

Tensions: T_E = pi^2 E_c J_c / (4 L_0^2) (N, :func:`euler_load_n`), the Euler load of the core
over one disk spacing L_0 as a clamped-free column (E_c Pa, J_c = pi d_c^4 / 64 m^4, L_0 m): the
core between two disks carries the rods' tension as compression.  The prototype's T_E is 33.1 N,
so its 30 N cases are tau = 0.91; the sweep's tau runs up to 1.0.  (The Euler load of the whole
core, pi^2 E_c J_c / (4 L^2), was tried first: it is 0.52 N for the prototype and falls as
1/L^2, so long multi-segment designs at any fixed fraction of it were barely actuated.)  The load
cases built from tau are :func:`validation.sweep.protocol.load_cases`.

Impossible designs
------------------
:func:`design_from_params` *refuses* (raises :class:`~vp_model.results.InputError` naming the
parameter) a parameter outside :data:`SPACE`, of the wrong kind, or a design that
:class:`RobotDesign`'s own validation refuses (holes outside the disk, colliding holes ...), and
a design outside the sweep's guards: a linear gravity-sag estimate q L^3 / (8 E J_eff) above
:data:`MAX_SAG_RATIO` of the length (a robot that cannot hold itself up; the prototype's is
0.02), more than :data:`MAX_DISKS` disks, or a tension whose estimated bending (T r_h L_s / E J_s
summed over the segments a rod bends, :func:`bend_estimate_rad`) exceeds :data:`MAX_BEND_RAD`
(3 pi / 2: the disks of a real robot collide before, and no model here has disk-disk contact).
:func:`~validation.sweep.sampling.sample_designs` *drops* such sampled designs and counts them
with the reason (:attr:`~validation.sweep.sampling.SweepPlan.dropped`); explicit designs given to
:func:`~validation.sweep.sampling.plan_sweep` are refused (nothing is submitted).

:func:`groups` gives a design's dimensionless groups (the map's axes and the rules' features);
:func:`params_of_design` and :func:`out_of_range` place any design (``vpfea select``) in the space.
"""

from __future__ import annotations

import math

import numpy as np

from vp_model.results import InputError

__all__ = [
    "SPACE",
    "PARAMS",
    "GROUPS",
    "HOLE_CLEARANCE_M",
    "DISK_MARGIN_M",
    "DISK_THICKNESS_M",
    "MAX_SAG_RATIO",
    "MAX_DISKS",
    "MAX_BEND_RAD",
    "PROVENANCE_PREFIX",
    "euler_load_n",
    "bend_estimate_rad",
    "sag_ratio_estimate",
    "build_design",
    "design_from_params",
    "prototype_params",
    "params_of_design",
    "out_of_range",
    "groups",
]

#: parameter -> (low, high, kind); kind "int" (inclusive), "lin" or "log" (uniform in log)
SPACE: dict[str, tuple[float, float, str]] = {
    "n_segments": (1, 3, "int"),
    "disks_per_segment": (2, 12, "int"),
    "spacing_m": (0.015, 0.060, "lin"),
    "hole_radius_m": (0.006, 0.020, "lin"),
    "core_diameter_m": (0.6e-3, 1.5e-3, "lin"),
    "rod_diameter_m": (0.6e-3, 1.5e-3, "lin"),
    "tension_fraction": (0.05, 1.0, "log"),
}
PARAMS = tuple(SPACE)
#: hole clearance: hole diameter = rod diameter + this (m); disk radius = hole radius + margin (m)
HOLE_CLEARANCE_M = 0.71e-3
DISK_MARGIN_M = 2.5e-3
DISK_THICKNESS_M = 2e-3
#: linear gravity-sag estimate / length above which a design is outside the sweep
MAX_SAG_RATIO = 0.15
MAX_DISKS = 36
#: estimated bending (rad) of the most bent case above which the design's tension is refused
MAX_BEND_RAD = 1.5 * math.pi
#: the sweep designs' provenance prefix.  It is part of the design (``RobotDesign.fingerprint()``
#: hashes it, and that fingerprint keys the mesh cache of the solid subset), so it keeps the
#: module path the sweep had when those caches were written: a move of this code must not
#: change it.
PROVENANCE_PREFIX = "validation.studies.design_sweep: "


def _check_param(name: str, value) -> float:
    if name not in SPACE:
        raise InputError(f"unknown design parameter {name!r}; the sweep's parameters: {', '.join(PARAMS)}", field=name)
    lo, hi, kind = SPACE[name]
    if kind == "int":
        if not isinstance(value, (int, np.integer)) or isinstance(value, (bool, np.bool_)):
            raise InputError(f"design parameter {name} must be an integer in {lo}..{hi}, got {value!r}", field=name)
    elif (
        not isinstance(value, (int, float, np.integer, np.floating))
        or isinstance(value, bool)
        or not math.isfinite(value)
    ):
        raise InputError(f"design parameter {name} must be a finite number, got {value!r}", field=name)
    if not (lo <= value <= hi):
        raise InputError(
            f"design parameter {name} = {value!r} lies outside the sweep's range [{lo:g}, {hi:g}]", field=name
        )
    return int(value) if kind == "int" else float(value)


def euler_load_n(design) -> float:
    """T_E = pi^2 E_c J_c / (4 L_0^2) (N): the clamped-free Euler load of segment 1's core over
    one disk spacing L_0."""
    seg = design.segments[0]
    return math.pi**2 * seg.core.bending_stiffness_n_m2 / (4.0 * seg.disk_spacing_m**2)


def bend_estimate_rad(design, tension_n: float) -> float:
    """Estimated tip rotation (rad) of the most bending single-rod case: T r_h sum_s L_s / E J_s
    over the segments the rod passes (E J_s of the core and every rod through segment s), the
    larger of rod 1-1 and a rod of the last segment -- a guard, not a model."""
    best = 0.0
    for last in {1, design.n_segments}:
        th = 0.0
        for s, seg in enumerate(design.segments[:last], start=1):
            ej = seg.core.bending_stiffness_n_m2 + sum(
                r.wire.bending_stiffness_n_m2 for r in design.rods if r.segment >= s
            )
            th += tension_n * design.segments[last - 1].hole_radius_m * seg.length_m / ej
        best = max(best, th)
    return best


def sag_ratio_estimate(design, gravity: float = 9.81) -> float:
    """Linear cantilever sag / length, q L^3 / (8 E J_eff): q the robot's weight per length
    (disks from the geometry plus the wires, N/m), E J_eff the core and every rod that passes
    segment 1 (the stiffest section) -- a guard, not a model."""
    from vp_model.design import disk_rigid_bodies

    mass, _ = disk_rigid_bodies(design)
    L = design.length_m
    seg0 = design.segments[0]
    wire_mass = seg0.core.line_density_kg_m * L + sum(
        r.wire.line_density_kg_m * design.disk_arc_lengths_m[r.termination_disk - 1] for r in design.rods
    )
    q = (float(mass.sum()) + wire_mass) * gravity / L
    ej = seg0.core.bending_stiffness_n_m2 + sum(r.wire.bending_stiffness_n_m2 for r in design.rods)
    return q * L**3 / (8.0 * ej)


def build_design(p: dict):
    """The :class:`RobotDesign` of a parameter dict (values already checked)."""
    from vp_model.design import ABS, STEEL_A228, Disk, RobotDesign, Segment, Wire

    core = Wire(diameter_m=p["core_diameter_m"], material=STEEL_A228)
    rod = Wire(diameter_m=p["rod_diameter_m"], material=STEEL_A228)
    r_h = p["hole_radius_m"]
    disk = Disk(
        diameter_m=2.0 * (r_h + DISK_MARGIN_M),
        thickness_m=DISK_THICKNESS_M,
        material=ABS,
        hole_diameter_m=p["rod_diameter_m"] + HOLE_CLEARANCE_M,
    )
    seg = Segment(
        n_disks=p["disks_per_segment"],
        disk_spacing_m=p["spacing_m"],
        core=core,
        rod=rod,
        disk=disk,
        n_rods=3,
        hole_radius_m=r_h,
    )
    return RobotDesign(
        segments=(seg,) * p["n_segments"],
        name="sweep design",
        provenance=PROVENANCE_PREFIX + ", ".join(f"{k}={p[k]:.6g}" for k in PARAMS),
    )


def design_from_params(params: dict):
    """A validated design of the sweep, or :class:`InputError` naming the parameter at fault.

    Checks every parameter against :data:`SPACE`, builds the design (``RobotDesign``'s own
    validation: holes inside the disk, clear of the core and of each other), then the sweep's
    guards (disk count, gravity-sag estimate)."""
    missing = [k for k in PARAMS if k not in params]
    if missing:
        raise InputError(f"design parameters missing: {', '.join(missing)}", field=missing[0])
    extra = sorted(set(params) - set(PARAMS))
    if extra:
        raise InputError(
            f"unknown design parameter(s) {', '.join(extra)}; the sweep's parameters: {', '.join(PARAMS)}",
            field=extra[0],
        )
    p = {k: _check_param(k, params[k]) for k in PARAMS}
    try:
        design = build_design(p)
    except InputError as exc:
        raise InputError(f"impossible design ({exc})", field=exc.field or "hole_radius_m") from None
    except ValueError as exc:
        raise InputError(f"impossible design ({exc})", field="rod_diameter_m") from None
    if design.n_disks > MAX_DISKS:
        raise InputError(
            f"{design.n_disks} disks (n_segments x disks_per_segment) exceed the sweep's {MAX_DISKS}",
            field="disks_per_segment",
        )
    sag = sag_ratio_estimate(design)
    if sag > MAX_SAG_RATIO:
        raise InputError(
            f"the robot cannot hold itself up: linear gravity-sag estimate {sag:.2f} of its length "
            f"{design.length_m * 1e3:.0f} mm exceeds {MAX_SAG_RATIO:g} (shorter spacing, fewer disks "
            "or thicker wires)",
            field="spacing_m",
        )
    bend = bend_estimate_rad(design, p["tension_fraction"] * euler_load_n(design))
    if bend > MAX_BEND_RAD:
        raise InputError(
            f"tension_fraction {p['tension_fraction']:.3g} bends the robot by an estimated "
            f"{math.degrees(bend):.0f} deg (> {math.degrees(MAX_BEND_RAD):.0f} deg: disks would "
            "collide, which no model here includes)",
            field="tension_fraction",
        )
    return design


def prototype_params() -> dict:
    """The paper's prototype in the sweep's parameters (tau for its 30 N cases)."""
    from vp_model.design import prototype

    d = prototype()
    return {
        "n_segments": 2,
        "disks_per_segment": 4,
        "spacing_m": 0.030,
        "hole_radius_m": 0.0125,
        "core_diameter_m": 1.04e-3,
        "rod_diameter_m": 1.04e-3,
        "tension_fraction": round(30.0 / euler_load_n(d), 6),
    }  # 0.906: the paper's 30 N


def params_of_design(design, tension_n: float | None = None) -> tuple[dict, list[str]]:
    """The sweep's parameters of any design (for ``vpfea select``) and what does not fit the
    sweep's family (non-uniform segments, other materials, rod counts): the list says why the
    map would extrapolate even inside the ranges."""
    segs = design.segments
    s0 = segs[0]
    notes = []
    for name, get in (
        ("disks_per_segment", lambda s: s.n_disks),
        ("spacing_m", lambda s: s.disk_spacing_m),
        ("hole_radius_m", lambda s: s.hole_radius_m),
        ("core_diameter_m", lambda s: s.core.diameter_m),
        ("rod_diameter_m", lambda s: s.rod.diameter_m),
        ("n_rods", lambda s: s.n_rods),
    ):
        vals = {round(float(get(s)), 12) for s in segs}
        if len(vals) > 1:
            notes.append(
                f"segments differ in {name} ({', '.join(f'{v:g}' for v in sorted(vals))}); the sweep's "
                "segments are identical (segment 1's value used)"
            )
    if s0.n_rods != 3:
        notes.append(f"{s0.n_rods} rods per segment (the sweep has 3)")
    if s0.disk is None:
        notes.append("no disks (the sweep's designs have disks)")
    else:
        if abs(s0.disk.radius_m - (s0.hole_radius_m + DISK_MARGIN_M)) > 1e-3:
            notes.append(
                f"disk radius {s0.disk.radius_m * 1e3:.1f} mm (the sweep's disks are hole radius + "
                f"{DISK_MARGIN_M * 1e3:g} mm = {(s0.hole_radius_m + DISK_MARGIN_M) * 1e3:.1f} mm)"
            )
    from vp_model.design import STEEL_A228

    if abs(s0.core.material.youngs_modulus_pa - STEEL_A228.youngs_modulus_pa) > 1e-6 * STEEL_A228.youngs_modulus_pa:
        notes.append(f"core E = {s0.core.material.youngs_modulus_pa:.3g} Pa (the sweep's wires are steel, 2.1e11 Pa)")
    p = {
        "n_segments": len(segs),
        "disks_per_segment": s0.n_disks,
        "spacing_m": s0.disk_spacing_m,
        "hole_radius_m": s0.hole_radius_m,
        "core_diameter_m": s0.core.diameter_m,
        "rod_diameter_m": s0.rod.diameter_m,
        "tension_fraction": (tension_n / euler_load_n(design)) if tension_n else 0.0,
    }
    return p, notes


def out_of_range(params: dict) -> list[str]:
    """The parameters outside :data:`SPACE`, each with its value and the range."""
    out = []
    for k, (lo, hi, _kind) in SPACE.items():
        v = params.get(k)
        if v is None:
            continue
        if k == "tension_fraction" and v == 0:
            continue  # zero actuation: the gravity outputs do not depend on tau
        if not (lo <= v <= hi):
            out.append(f"{k} = {v:.4g} outside the sweep's [{lo:g}, {hi:g}]")
    return out


def groups(p: dict, design=None) -> dict:
    """Dimensionless groups of a design (the map's axes and the rules' features).

    ``L0/r_h`` spacing / hole radius; ``tau`` T / T_E; ``n_d`` disks per segment; ``N``
    segments; ``d_r/d_c``; ``theta_sp`` the bending angle per spacing of the proximal case,
    T r_h L0 / (E J_sum) (rad; E J_sum of the core and every rod of segment 1) -- the
    curvature per arc that the VP's constant-curvature arcs must represent; ``theta`` the
    same over segment 1 (theta_sp n_d); ``sag/L`` the linear gravity-sag estimate / length
    (:func:`sag_ratio_estimate`, of ``design`` if given, else of the sweep design of ``p``);
    ``sag/theta`` gravity against actuation: sag/L over theta (large where the tip moves
    mostly by gravity, so that the VP's gravity error dominates the actuated tip's)."""
    d_c, d_r = p["core_diameter_m"], p["rod_diameter_m"]
    N, nd, L0, r_h, tau = (
        p["n_segments"],
        p["disks_per_segment"],
        p["spacing_m"],
        p["hole_radius_m"],
        p["tension_fraction"],
    )
    E = 2.1e11
    jc, jr = math.pi * d_c**4 / 64, math.pi * d_r**4 / 64
    L = N * nd * L0
    te = math.pi**2 * E * jc / (4 * L0**2)
    th_sp = tau * te * r_h * L0 / (E * (jc + 3 * N * jr))
    try:
        sag = sag_ratio_estimate(design if design is not None else build_design(p))
    except ValueError:
        sag = float("nan")
    th = th_sp * nd
    return {
        "L0/r_h": L0 / r_h,
        "tau": tau,
        "n_d": nd,
        "N": N,
        "d_r/d_c": d_r / d_c,
        "L/r_h": L / r_h,
        "theta_sp": th_sp,
        "theta": th,
        "L_mm": L * 1e3,
        "sag/L": sag,
        "sag/theta": sag / th if th > 0 else float("inf"),
    }


GROUPS = ("L0/r_h", "tau", "n_d", "N", "d_r/d_c", "L/r_h", "theta_sp", "theta", "L_mm", "sag/L", "sag/theta")
