"""Study: the design sweep -- where the VP model can be trusted, over designs around the prototype.

Issue 14, part 2.  Parametrised designs around the paper's prototype are sampled by a
scrambled Sobol sequence (:class:`scipy.stats.qmc.Sobol`, fixed seed: deterministic), each
mapped to a :class:`~vp_model.design.RobotDesign` and validated *before* any grid point is
submitted.  Every design runs the paper's kind of load cases against the best available
reference of each output:

==============  =======================================  ==========================================
output          VP variants                              reference
==============  =======================================  ==========================================
tip sag         VP statics, gravity only, n = 1, 2, 4    rods under gravity (exact, nonlinear); the
                                                         beam FE (sliding rods) beside it
f1              VP modes, n = 1, 2                       beam FE modes
actuated tip    VP paper contact n = 1 (reg 1e-3, the    exact multi-backbone rods (``rods``, free
                suite's former default); VP coupled      holes, frictionless), g = 9.81
                contact, free holes, n = 1, 2, 4
==============  =======================================  ==========================================

a second VP grid with the wire's mass lumped by tributary length (:func:`tributary_point`:
``Lumping(wire="tributary")``, gravity statics, f1 and the coupled contact at n = 1), and the
solid model (``solid``) on a small subset (``--solid K`` designs; gravity sag and f1,
heavy, serial), which checks the beam reference itself.

Design parameters and ranges (:data:`SPACE`, SI units)
-------------------------------------------------------
``n_segments`` 1-3, ``disks_per_segment`` 2-12, ``spacing_m`` 0.015-0.060,
``hole_radius_m`` 0.006-0.020, ``core_diameter_m`` and ``rod_diameter_m`` 0.6e-3-1.5e-3,
``tension_fraction`` tau = T / T_E, 0.05-1.0 (sampled log-uniformly).  Everything else follows
the prototype: ABS disks 2 mm thick, spring-steel wires, three rods per segment at Eq. (52)'s
angles, hole diameter = rod diameter + 0.71 mm (the prototype's 1.75 mm for 1.04 mm rods),
disk radius = hole radius + 2.5 mm (the prototype's 15 mm for 12.5 mm): the disk grows with
the hole radius, so the hole radius range is a range of robot widths.

Tensions: T_E = pi^2 E_c J_c / (4 L_0^2) (N), the Euler load of the core over one disk spacing
L_0 as a clamped-free column (E_c Pa, J_c = pi d_c^4 / 64 m^4, L_0 m): the core between two
disks carries the rods' tension as compression.  The prototype's T_E is 33.1 N, so its 30 N
cases are tau = 0.91; the sweep's tau runs up to 1.0.  (The Euler load of the whole core,
pi^2 E_c J_c / (4 L^2), was tried first: it is 0.52 N for the prototype and falls as 1/L^2,
so long multi-segment designs at any fixed fraction of it were barely actuated.)  Per design,
with tau the design's sampled fraction:

* ``zero``: gravity only (the outputs tip sag and f1);
* ``proximal``: rod 1-1 (ends at segment 1's last disk) at tau T_E, gravity on;
* ``distal``: the rod of the last segment whose hole is most nearly opposite to 1-1 (2-2 on
  two segments, in the gravity plane as in the paper; 1-2 on one segment) at tau T_E;
* ``mixed``: rod 1-1 at tau T_E and the distal rod at tau T_E / 3 (the paper's 25 N + 5-15 N).

Impossible designs
------------------
:func:`design_from_params` *refuses* (raises :class:`~vp_model.results.InputError` naming the
parameter) a parameter outside :data:`SPACE`, of the wrong kind, or a design that
:class:`RobotDesign`'s own validation refuses (holes outside the disk, colliding holes ...), and
a design outside the sweep's guards: a linear gravity-sag estimate q L^3 / (8 E J_eff) above
:data:`MAX_SAG_RATIO` of the length (a robot that cannot hold itself up; the prototype's is
0.02), more than :data:`MAX_DISKS` disks, or a tension whose estimated bending (T r_h L_s / E J_s
summed over the segments a rod bends, :func:`bend_estimate_rad`) exceeds :data:`MAX_BEND_RAD`
(3 pi / 2: the disks of a real robot collide before, and no model here has disk-disk contact).  :func:`sample_designs` *drops* such sampled
designs and counts them with the reason (:attr:`SweepPlan.dropped`); explicit designs given to
:func:`plan_sweep` are refused (nothing is submitted).

Failures are data: a model that raises, or returns ``converged = False``, is recorded with its
message and its error columns stay empty; nothing is dropped.  Per-solve wall times are kept so
that the speed ratio (reference time / VP time) can be charted; with ``workers > 1`` two points
run at once on a shared machine, so the times carry that noise (the cost table says so).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from dataclasses import dataclass, field

import numpy as np

from vp_model.results import InputError

NAME = "design_sweep"
TITLE = "Design sweep: where the VP model holds 1 %"

#: bump when a point function computes something else (keys the cache with the params)
POINT_VERSION = 2
#: the Sobol sequence's scrambling seed (deterministic sampling)
SEED = 20140414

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
#: the subsegment ladders (tip sag, f1, actuated coupled) of the full and the quick run.  The
#: coupled ladder is climbed per case only while the coarser level misses TOL_PCT against the
#: reference (the map needs the smallest level that meets it; a level above it is not computed)
#: and the last step cut the error by at least REFINE_GAIN (an error refinement does not reduce
#: is the model's -- lumping, the contact model -- not its discretisation: a finer level would
#: not meet the tolerance either, and costs ~ n^3; the row says ``stalled``).
#: f1 stays at n = 1: the VP's f1 error is its lumping, which refinement barely moves (the
#: convergence study), and its modes cost ~ n^3 (2.3 s at n = 4 for the prototype).
LADDER = {"sag": (1, 2, 4), "f1": (1,), "coupled": (1, 2, 4)}
QUICK_LADDER = {"sag": (1, 2), "f1": (1,), "coupled": (1, 2)}
ACTUATED_CASES = ("proximal", "distal", "mixed")
TOL_PCT = 1.0
#: a refinement step must cut the error to this fraction of the previous level's to go on
REFINE_GAIN = 0.8
#: the paper's VP as the actuated study ran it (regularization 1e-3, direct contact solve)
PAPER_REGULARIZATION = 1e-3


# --- the design space ---------------------------------------------------------------------------

def _check_param(name: str, value) -> float:
    if name not in SPACE:
        raise InputError(f"unknown design parameter {name!r}; the sweep's parameters: {', '.join(PARAMS)}",
                         field=name)
    lo, hi, kind = SPACE[name]
    if kind == "int":
        if not isinstance(value, (int, np.integer)) or isinstance(value, (bool, np.bool_)):
            raise InputError(f"design parameter {name} must be an integer in {lo}..{hi}, got {value!r}", field=name)
    elif not isinstance(value, (int, float, np.integer, np.floating)) or isinstance(value, bool) \
            or not math.isfinite(value):
        raise InputError(f"design parameter {name} must be a finite number, got {value!r}", field=name)
    if not (lo <= value <= hi):
        raise InputError(f"design parameter {name} = {value!r} lies outside the sweep's range [{lo:g}, {hi:g}]",
                         field=name)
    return int(value) if kind == "int" else float(value)


def euler_load_n(design) -> float:
    """T_E = pi^2 E_c J_c / (4 L_0^2) (N): the clamped-free Euler load of segment 1's core over
    one disk spacing L_0."""
    seg = design.segments[0]
    return math.pi ** 2 * seg.core.bending_stiffness_n_m2 / (4.0 * seg.disk_spacing_m ** 2)


def bend_estimate_rad(design, tension_n: float) -> float:
    """Estimated tip rotation (rad) of the most bending single-rod case: T r_h sum_s L_s / E J_s
    over the segments the rod passes (E J_s of the core and every rod through segment s), the
    larger of rod 1-1 and a rod of the last segment -- a guard, not a model."""
    best = 0.0
    for last in {1, design.n_segments}:
        th = 0.0
        for s, seg in enumerate(design.segments[:last], start=1):
            ej = seg.core.bending_stiffness_n_m2 + sum(r.wire.bending_stiffness_n_m2 for r in design.rods
                                                       if r.segment >= s)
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
    wire_mass = seg0.core.line_density_kg_m * L + sum(r.wire.line_density_kg_m * design.disk_arc_lengths_m[
        r.termination_disk - 1] for r in design.rods)
    q = (float(mass.sum()) + wire_mass) * gravity / L
    ej = seg0.core.bending_stiffness_n_m2 + sum(r.wire.bending_stiffness_n_m2 for r in design.rods)
    return q * L ** 3 / (8.0 * ej)


def build_design(p: dict):
    """The :class:`RobotDesign` of a parameter dict (values already checked)."""
    from vp_model.design import ABS, STEEL_A228, Disk, RobotDesign, Segment, Wire

    core = Wire(diameter_m=p["core_diameter_m"], material=STEEL_A228)
    rod = Wire(diameter_m=p["rod_diameter_m"], material=STEEL_A228)
    r_h = p["hole_radius_m"]
    disk = Disk(diameter_m=2.0 * (r_h + DISK_MARGIN_M), thickness_m=DISK_THICKNESS_M, material=ABS,
                hole_diameter_m=p["rod_diameter_m"] + HOLE_CLEARANCE_M)
    seg = Segment(n_disks=p["disks_per_segment"], disk_spacing_m=p["spacing_m"], core=core, rod=rod, disk=disk,
                  n_rods=3, hole_radius_m=r_h)
    return RobotDesign(segments=(seg,) * p["n_segments"], name="sweep design",
                       provenance="validation.studies.design_sweep: " + ", ".join(f"{k}={p[k]:.6g}" for k in PARAMS))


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
        raise InputError(f"unknown design parameter(s) {', '.join(extra)}; the sweep's parameters: "
                         f"{', '.join(PARAMS)}", field=extra[0])
    p = {k: _check_param(k, params[k]) for k in PARAMS}
    try:
        design = build_design(p)
    except InputError as exc:
        raise InputError(f"impossible design ({exc})", field=exc.field or "hole_radius_m") from None
    except ValueError as exc:
        raise InputError(f"impossible design ({exc})", field="rod_diameter_m") from None
    if design.n_disks > MAX_DISKS:
        raise InputError(f"{design.n_disks} disks (n_segments x disks_per_segment) exceed the sweep's "
                         f"{MAX_DISKS}", field="disks_per_segment")
    sag = sag_ratio_estimate(design)
    if sag > MAX_SAG_RATIO:
        raise InputError(f"the robot cannot hold itself up: linear gravity-sag estimate {sag:.2f} of its length "
                         f"{design.length_m * 1e3:.0f} mm exceeds {MAX_SAG_RATIO:g} (shorter spacing, fewer disks "
                         "or thicker wires)", field="spacing_m")
    bend = bend_estimate_rad(design, p["tension_fraction"] * euler_load_n(design))
    if bend > MAX_BEND_RAD:
        raise InputError(f"tension_fraction {p['tension_fraction']:.3g} bends the robot by an estimated "
                         f"{math.degrees(bend):.0f} deg (> {math.degrees(MAX_BEND_RAD):.0f} deg: disks would "
                         "collide, which no model here includes)", field="tension_fraction")
    return design


def prototype_params() -> dict:
    """The paper's prototype in the sweep's parameters (tau for its 30 N cases)."""
    from vp_model.design import prototype

    d = prototype()
    return {"n_segments": 2, "disks_per_segment": 4, "spacing_m": 0.030, "hole_radius_m": 0.0125,
            "core_diameter_m": 1.04e-3, "rod_diameter_m": 1.04e-3,
            "tension_fraction": round(30.0 / euler_load_n(d), 6)}      # 0.906: the paper's 30 N


def params_of_design(design, tension_n: float | None = None) -> tuple[dict, list[str]]:
    """The sweep's parameters of any design (for ``vpfea select``) and what does not fit the
    sweep's family (non-uniform segments, other materials, rod counts): the list says why the
    map would extrapolate even inside the ranges."""
    segs = design.segments
    s0 = segs[0]
    notes = []
    for name, get in (("disks_per_segment", lambda s: s.n_disks), ("spacing_m", lambda s: s.disk_spacing_m),
                      ("hole_radius_m", lambda s: s.hole_radius_m), ("core_diameter_m", lambda s: s.core.diameter_m),
                      ("rod_diameter_m", lambda s: s.rod.diameter_m), ("n_rods", lambda s: s.n_rods)):
        vals = {round(float(get(s)), 12) for s in segs}
        if len(vals) > 1:
            notes.append(f"segments differ in {name} ({', '.join(f'{v:g}' for v in sorted(vals))}); the sweep's "
                         "segments are identical (segment 1's value used)")
    if s0.n_rods != 3:
        notes.append(f"{s0.n_rods} rods per segment (the sweep has 3)")
    if s0.disk is None:
        notes.append("no disks (the sweep's designs have disks)")
    else:
        if abs(s0.disk.radius_m - (s0.hole_radius_m + DISK_MARGIN_M)) > 1e-3:
            notes.append(f"disk radius {s0.disk.radius_m * 1e3:.1f} mm (the sweep's disks are hole radius + "
                         f"{DISK_MARGIN_M * 1e3:g} mm = {(s0.hole_radius_m + DISK_MARGIN_M) * 1e3:.1f} mm)")
    from vp_model.design import STEEL_A228

    if abs(s0.core.material.youngs_modulus_pa - STEEL_A228.youngs_modulus_pa) > 1e-6 * STEEL_A228.youngs_modulus_pa:
        notes.append(f"core E = {s0.core.material.youngs_modulus_pa:.3g} Pa (the sweep's wires are steel, 2.1e11 Pa)")
    p = {"n_segments": len(segs), "disks_per_segment": s0.n_disks, "spacing_m": s0.disk_spacing_m,
         "hole_radius_m": s0.hole_radius_m, "core_diameter_m": s0.core.diameter_m,
         "rod_diameter_m": s0.rod.diameter_m,
         "tension_fraction": (tension_n / euler_load_n(design)) if tension_n else 0.0}
    return p, notes


def out_of_range(params: dict) -> list[str]:
    """The parameters outside :data:`SPACE`, each with its value and the range."""
    out = []
    for k, (lo, hi, kind) in SPACE.items():
        v = params.get(k)
        if v is None:
            continue
        if k == "tension_fraction" and v == 0:
            continue          # zero actuation: the gravity outputs do not depend on tau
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
    N, nd, L0, r_h, tau = p["n_segments"], p["disks_per_segment"], p["spacing_m"], p["hole_radius_m"], \
        p["tension_fraction"]
    E = 2.1e11
    jc, jr = math.pi * d_c ** 4 / 64, math.pi * d_r ** 4 / 64
    L = N * nd * L0
    te = math.pi ** 2 * E * jc / (4 * L0 ** 2)
    th_sp = tau * te * r_h * L0 / (E * (jc + 3 * N * jr))
    try:
        sag = sag_ratio_estimate(design if design is not None else build_design(p))
    except ValueError:
        sag = float("nan")
    th = th_sp * nd
    return {"L0/r_h": L0 / r_h, "tau": tau, "n_d": nd, "N": N, "d_r/d_c": d_r / d_c, "L/r_h": L / r_h,
            "theta_sp": th_sp, "theta": th, "L_mm": L * 1e3, "sag/L": sag,
            "sag/theta": sag / th if th > 0 else float("inf")}


GROUPS = ("L0/r_h", "tau", "n_d", "N", "d_r/d_c", "L/r_h", "theta_sp", "theta", "L_mm", "sag/L", "sag/theta")


# --- sampling -------------------------------------------------------------------------------------

def unit_to_params(u: np.ndarray) -> dict:
    """One point of [0, 1)^d mapped to the parameter ranges (integers by equal-width bins)."""
    p = {}
    for x, (k, (lo, hi, kind)) in zip(u, SPACE.items()):
        if kind == "int":
            p[k] = int(min(hi, lo + math.floor(x * (hi - lo + 1))))
        elif kind == "log":
            p[k] = float(round(math.exp(math.log(lo) + x * (math.log(hi) - math.log(lo))), 9))
        else:
            p[k] = float(round(lo + x * (hi - lo), 9))
    return p


@dataclass
class SweepPlan:
    """The designs of a sweep (validated) and the sampled ones that were dropped, with why."""

    #: parameter dicts, each a valid design of the sweep, with an ``id`` ("d0007")
    designs: list = field(default_factory=list)
    #: (id, params, reason, parameter) of each dropped sample
    dropped: list = field(default_factory=list)
    #: samples drawn
    drawn: int = 0

    def drop_counts(self) -> dict:
        out: dict = {}
        for _, _, _, fieldname in self.dropped:
            out[fieldname] = out.get(fieldname, 0) + 1
        return out


def _sobol(size: int, seed: int) -> np.ndarray:
    """The first ``size`` points of a scrambled Sobol sequence (a prefix: nested in ``size``)."""
    from scipy.stats import qmc

    m = max(1, math.ceil(math.log2(max(size, 2))))
    return qmc.Sobol(d=len(SPACE), scramble=True, seed=seed).random_base2(m)[:size]


#: the quick run keeps designs of at most this many disks (the rods reference's cost grows
#: fast with the disks of a three-segment robot: minutes for 30 disks)
QUICK_MAX_DISKS = 12


def sample_designs(n: int, seed: int = SEED, max_draws: int | None = None, max_disks: int | None = None) -> SweepPlan:
    """``n`` valid designs from a scrambled Sobol sequence (:class:`scipy.stats.qmc.Sobol`,
    fixed seed: deterministic, and nested: the designs of a smaller ``n`` are the first of a
    larger one's, so a bigger run reuses the cached points of a smaller one).

    Impossible samples are *dropped* and counted with the reason (:attr:`SweepPlan.dropped`:
    id, parameters, message, parameter at fault); samples are drawn along the sequence until
    ``n`` are valid or ``max_draws`` (default 4 n) have been tried."""
    if not isinstance(n, (int, np.integer)) or isinstance(n, bool) or n < 1:
        raise InputError(f"--designs must be an integer >= 1, got {n!r}", field="designs")
    max_draws = max_draws or 4 * n
    u = _sobol(max_draws, seed)
    plan = SweepPlan(drawn=0)
    for i, row in enumerate(u):
        plan.drawn += 1
        p = unit_to_params(row)
        try:
            design_from_params(p)
            if max_disks is not None and p["n_segments"] * p["disks_per_segment"] > max_disks:
                raise InputError(f"{p['n_segments'] * p['disks_per_segment']} disks: the quick run keeps designs of "
                                 f"at most {max_disks}", field="disks_per_segment")
        except InputError as exc:
            plan.dropped.append((f"d{i:04d}", p, str(exc), exc.field))
            continue
        plan.designs.append({"id": f"d{i:04d}", **p})
        if len(plan.designs) == n:
            break
    return plan


def plan_sweep(n: int | None = None, explicit: list[dict] | None = None, seed: int = SEED,
               max_disks: int | None = None) -> SweepPlan:
    """Sampled designs, or the ``explicit`` list (each refused with an :class:`InputError` naming
    the design and the parameter if impossible: nothing is submitted)."""
    if explicit is None:
        return sample_designs(n or 1, seed, max_disks=max_disks)
    plan = SweepPlan(drawn=len(explicit))
    for i, p in enumerate(explicit):
        q = {k: v for k, v in p.items() if k != "id"}
        try:
            design_from_params(q)
        except InputError as exc:
            raise InputError(f"design {p.get('id', i)}: {exc}", field=exc.field) from None
        plan.designs.append({"id": p.get("id", f"x{i:04d}"), **q})
    return plan


# --- load cases -----------------------------------------------------------------------------------

def distal_rod(design) -> str:
    """The last segment's rod whose hole is most nearly opposite rod 1-1 (angle closest to pi)."""
    last = design.n_segments
    rods = [r for r in design.rods if r.segment == last and r.name != "1-1"]
    best = min(rods, key=lambda r: abs(abs(math.remainder(r.angle_rad, 2 * math.pi)) - math.pi))
    return best.name


def load_cases(design, tau: float) -> dict:
    """case name -> LoadCase (gravity 9.81 m/s^2 along -x0 in all of them)."""
    from vp_model.loadcase import LoadCase

    t = tau * euler_load_n(design)
    dist = distal_rod(design)
    return {"zero": LoadCase(tensions_n={}, name="zero"),
            "proximal": LoadCase(tensions_n={"1-1": t}, name="proximal"),
            "distal": LoadCase(tensions_n={dist: t}, name="distal"),
            "mixed": LoadCase(tensions_n={"1-1": t, dist: t / 3.0}, name="mixed")}


# --- the point functions --------------------------------------------------------------------------

def _timed(fn):
    """(result or None, wall time s, error message); numpy's RuntimeWarnings of a solve (overflow
    in a trial step of a continuation, ...) are silenced here -- the converged flag and the
    residual are what count, and a worker's stderr is no place for thousands of them."""
    import warnings

    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            r = fn()
    except KeyboardInterrupt:
        raise
    except Exception as exc:          # a failure is data
        return None, time.perf_counter() - t0, f"{type(exc).__name__}: {exc}"
    return r, time.perf_counter() - t0, ""


def _static_rec(r, t, err) -> dict:
    if r is None:
        return {"converged": False, "error": err, "wall_time_s": t}
    tip = np.asarray(r.disk_positions_m)[-1]
    rec = {"converged": bool(r.converged), "wall_time_s": t, "tip_m": tip.tolist(), "dofs": int(r.dofs),
           "iterations": int(getattr(r, "iterations", 0) or 0)}
    if not r.converged:
        rec["error"] = f"not converged: {r.message}"[:300]
    return rec


def _modes_rec(r, t, err) -> dict:
    if r is None:
        return {"converged": False, "error": err, "wall_time_s": t}
    f = np.asarray(r.frequencies_hz, dtype=float)
    ok = f.size > 0 and bool(np.all(np.isfinite(f))) and f[0] > 0
    rec = {"converged": bool(ok), "wall_time_s": t, "f1_hz": float(f[0]) if f.size else None, "dofs": int(r.dofs)}
    if not ok:
        rec["error"] = f"no positive f1 ({f[:2].tolist()})"
    return rec


def design_point(p: dict) -> dict:
    """Every model and variant of one design (a grid point): records of each solve."""
    from vp_model import Friction

    from validation.registry import get_model

    design = build_design({k: p[k] for k in PARAMS})
    ladder = p["ladder"]
    cases = load_cases(design, p["tension_fraction"])
    vp, beam, rods = get_model("vp"), get_model("beam"), get_model("rods")
    out: dict = {"tensions_n": {k: dict(c.tensions_n) for k, c in cases.items()}, "euler_load_n": euler_load_n(design)}
    g = cases["zero"]
    out["beam_static"] = _static_rec(*_timed(lambda: beam.solve_static(design, g)))
    out["zero|rods"] = _static_rec(*_timed(lambda: rods.solve_static(design, g, holes="free")))
    out["beam_modes"] = _modes_rec(*_timed(lambda: beam.solve_modes(design, g, 2)))
    for n in ladder["sag"]:
        out[f"vp_static_n{n}"] = _static_rec(*_timed(lambda: vp.solve_static(design, g, subsegments=n)))
    for n in ladder["f1"]:
        out[f"vp_modes_n{n}"] = _modes_rec(*_timed(lambda: vp.solve_modes(design, g, 2, subsegments=n)))
    for c in ACTUATED_CASES:
        ld = cases[c]
        out[f"{c}|rods"] = _static_rec(*_timed(lambda: rods.solve_static(design, ld, holes="free")))
        fr = Friction(mu=0.0, contact_regularization=PAPER_REGULARIZATION)
        out[f"{c}|paper_n1"] = _static_rec(*_timed(lambda: vp.solve_static(design, ld, subsegments=1, friction=fr)))
        prev = None
        for n in ladder["coupled"]:
            rec = _static_rec(*_timed(lambda: vp.solve_static(design, ld, subsegments=n, contact="coupled",
                                                               holes="free")))
            out[f"{c}|coupled_n{n}"] = rec
            e = tip_error_pct(design.length_m, rec, out[f"{c}|rods"])
            if e is not None and e <= p.get("tol_pct", TOL_PCT):
                break             # the smallest level meeting the tolerance: finer ones are not needed
            if e is not None and prev is not None and e > REFINE_GAIN * prev:
                out[f"{c}|coupled_stalled"] = n      # refinement no longer reduces the error
                break
            if e is None and not _ok(out[f"{c}|rods"]):
                break             # no reference: nothing to climb toward
            prev = e
    return out


#: the VP with the wire's mass lumped by tributary length (``Lumping(wire="tributary")``)
#: instead of the paper's one spacing per disk: a second grid over the same designs
TRIBUTARY_VERSION = 2


def tributary_point(p: dict) -> dict:
    """The VP with tributary wire lumping on one design: gravity statics n = 1, 4, modes
    n = 1 and the coupled contact on the three actuated cases, climbing the coupled ladder as
    :func:`design_point` does against the reference tips the point carries (``ref_tips``: case
    -> the rods tip from the main grid, or None); the row's errors are taken against the main
    grid's references."""
    from vp_model.lumping import Lumping

    from validation.registry import get_model

    design = build_design({k: p[k] for k in PARAMS})
    cases = load_cases(design, p["tension_fraction"])
    vp = get_model("vp")
    lp = Lumping(wire="tributary")
    out = {}
    g = cases["zero"]
    for n in (1, 4):
        out[f"vp_static_n{n}"] = _static_rec(*_timed(lambda: vp.solve_static(design, g, subsegments=n, lumping=lp)))
    out["vp_modes_n1"] = _modes_rec(*_timed(lambda: vp.solve_modes(design, g, 2, lumping=lp)))
    refs = p.get("ref_tips") or {}
    for c in ACTUATED_CASES:
        ld = cases[c]
        ref = {"converged": True, "tip_m": refs[c]} if refs.get(c) is not None else None
        prev = None
        for n in p.get("ladder", (1,)):
            rec = _static_rec(*_timed(lambda: vp.solve_static(design, ld, subsegments=n, contact="coupled",
                                                               holes="free", lumping=lp)))
            out[f"{c}|coupled_n{n}"] = rec
            e = tip_error_pct(design.length_m, rec, ref) if ref else None
            if e is None or e <= p.get("tol_pct", TOL_PCT) or (prev is not None and e > REFINE_GAIN * prev):
                break
            prev = e
    return out


def solid_point(p: dict) -> dict:
    """The solid model's gravity sag and f1 of one design (heavy: run serially)."""
    from validation.registry import get_model

    design = build_design({k: p[k] for k in PARAMS})
    solid = get_model("solid")
    g = load_cases(design, p["tension_fraction"])["zero"]
    return {"solid_static": _static_rec(*_timed(lambda: solid.solve_static(design, g))),
            "solid_modes": _modes_rec(*_timed(lambda: solid.solve_modes(design, g, 2)))}


# --- from records to errors -----------------------------------------------------------------------

def _ok(rec) -> bool:
    return bool(rec) and bool(rec.get("converged")) and "error" not in rec


def tip_error_pct(design_len_m: float, rec: dict, ref: dict) -> float | None:
    """|tip - tip_ref| / |tip_ref - straight tip| x 100 (the actuated study's measure)."""
    if not (_ok(rec) and _ok(ref)):
        return None
    tip, rtip = np.asarray(rec["tip_m"]), np.asarray(ref["tip_m"])
    scale = float(np.linalg.norm(rtip - np.array([0.0, 0.0, design_len_m])))
    if scale <= 0:
        return None
    return float(np.linalg.norm(tip - rtip)) / scale * 100.0


def design_row(p: dict, rec: dict, solid: dict | None = None, tol: float = TOL_PCT, trib: dict | None = None) -> dict:
    """One design's row of the map: groups, errors (%) of every variant, min subsegments, times."""
    L = p["n_segments"] * p["disks_per_segment"] * p["spacing_m"]
    row = {"id": p["id"], **{k: p[k] for k in PARAMS}, **groups(p)}
    if "error" in rec and "beam_static" not in rec:            # the point function itself failed
        row["point_error"] = rec["error"]
        return row
    ladder = p["ladder"]
    bs, bm = rec.get("beam_static"), rec.get("beam_modes")
    zr = rec.get("zero|rods")
    # the tip sag's best reference: the exact rods model under gravity (nonlinear), else the beam FE
    sref = zr if _ok(zr) else bs
    row["sag_reference"] = "rods" if _ok(zr) else ("beam" if _ok(bs) else None)
    row["ref_sag_mm"] = (float(np.linalg.norm(np.asarray(sref["tip_m"]) - [0, 0, L])) * 1e3) if _ok(sref) else None
    row["beam_sag_mm"] = (float(np.linalg.norm(np.asarray(bs["tip_m"]) - [0, 0, L])) * 1e3) if _ok(bs) else None
    row["beam_vs_rods_sag_pct"] = tip_error_pct(L, bs, zr)
    row["ref_f1_hz"] = bm.get("f1_hz") if _ok(bm) else None
    for n in ladder["sag"]:
        row[f"sag_n{n}_pct"] = tip_error_pct(L, rec.get(f"vp_static_n{n}"), sref)
        row[f"sag_beam_n{n}_pct"] = tip_error_pct(L, rec.get(f"vp_static_n{n}"), bs)
        row[f"sag_n{n}_ok"] = _ok(rec.get(f"vp_static_n{n}"))
    for n in ladder["f1"]:
        m = rec.get(f"vp_modes_n{n}")
        row[f"f1_n{n}_pct"] = (abs(m["f1_hz"] - bm["f1_hz"]) / bm["f1_hz"] * 100.0) if _ok(m) and _ok(bm) else None
        row[f"f1_n{n}_ok"] = _ok(m)
    variants = ["paper_n1"] + [f"coupled_n{n}" for n in ladder["coupled"]]
    ref_ok = all(_ok(rec.get(f"{c}|rods")) for c in ACTUATED_CASES)
    row["rods_converged"] = ref_ok
    row["rods_failed_cases"] = ",".join(c for c in ACTUATED_CASES if not _ok(rec.get(f"{c}|rods")))
    for c in ACTUATED_CASES:
        ref = rec.get(f"{c}|rods")
        row[f"{c}_ref_deflection_mm"] = (float(np.linalg.norm(np.asarray(ref["tip_m"]) - [0, 0, L])) * 1e3
                                         if _ok(ref) else None)
        for v in variants:
            row[f"{c}|{v}_pct"] = tip_error_pct(L, rec.get(f"{c}|{v}"), ref)
    for v in variants:
        errs = [row[f"{c}|{v}_pct"] for c in ACTUATED_CASES]
        conv = [_ok(rec.get(f"{c}|{v}")) for c in ACTUATED_CASES if f"{c}|{v}" in rec]
        row[f"act_{v}_converged"] = all(conv) if conv else None
        # worst over the three actuated cases; None when any case lacks a number
        row[f"act_{v}_pct"] = max(errs) if ref_ok and all(e is not None for e in errs) else None
    # smallest coupled subsegment count meeting tol on every actuated case (per case the
    # smallest level of the ladder that meets it; the design needs the largest of those)
    row["min_n_coupled"] = None
    row["coupled_failed"] = any(f"{c}|coupled_n1" in rec and not _ok(rec[f"{c}|coupled_n1"]) for c in ACTUATED_CASES)
    row["paper_failed"] = any(f"{c}|paper_n1" in rec and not _ok(rec[f"{c}|paper_n1"]) for c in ACTUATED_CASES)
    if ref_ok:
        need: list = []
        for c in ACTUATED_CASES:
            ok_n = [n for n in ladder["coupled"] if row.get(f"{c}|coupled_n{n}_pct") is not None
                    and row[f"{c}|coupled_n{n}_pct"] <= tol]
            need.append(min(ok_n) if ok_n else None)
            row[f"{c}_min_n_coupled"] = need[-1]
        row["min_n_coupled"] = None if any(x is None for x in need) else max(need)
        row["coupled_stalled"] = ",".join(c for c in ACTUATED_CASES if f"{c}|coupled_stalled" in rec)
        # the finest level computed in every case: its worst error (the best the ladder did)
        row["act_coupled_best_pct"] = max((min((row[f"{c}|coupled_n{n}_pct"] for n in ladder["coupled"]
                                                if row.get(f"{c}|coupled_n{n}_pct") is not None), default=math.inf)
                                           for c in ACTUATED_CASES), default=None)
    row["min_n_sag"] = next((n for n in ladder["sag"] if row[f"sag_n{n}_pct"] is not None
                             and row[f"sag_n{n}_pct"] <= tol), None)
    # times (s) and speed ratios (reference / VP at n = 1)
    t_rods = sum(rec[f"{c}|rods"]["wall_time_s"] for c in ACTUATED_CASES if f"{c}|rods" in rec)
    t_cpl = sum(rec[f"{c}|coupled_n1"]["wall_time_s"] for c in ACTUATED_CASES if f"{c}|coupled_n1" in rec)
    t_pap = sum(rec[f"{c}|paper_n1"]["wall_time_s"] for c in ACTUATED_CASES if f"{c}|paper_n1" in rec)
    row.update({"time_rods_s": t_rods, "time_coupled_n1_s": t_cpl, "time_paper_n1_s": t_pap,
                "time_beam_static_s": (bs or {}).get("wall_time_s"), "time_beam_modes_s": (bm or {}).get("wall_time_s"),
                "time_vp_static_n1_s": (rec.get("vp_static_n1") or {}).get("wall_time_s"),
                "time_vp_modes_n1_s": (rec.get("vp_modes_n1") or {}).get("wall_time_s"),
                "time_point_s": rec.get("point_wall_time_s")})
    row["speed_ratio_actuated"] = t_rods / t_cpl if t_cpl > 0 else None
    row["speed_ratio_paper"] = t_rods / t_pap if t_pap > 0 else None
    vs, vm = row["time_vp_static_n1_s"], row["time_vp_modes_n1_s"]
    row["time_rods_zero_s"] = (zr or {}).get("wall_time_s")
    row["speed_ratio_sag"] = row["time_beam_static_s"] / vs if vs and row["time_beam_static_s"] else None
    row["speed_ratio_sag_rods"] = row["time_rods_zero_s"] / vs if vs and row["time_rods_zero_s"] else None
    row["speed_ratio_f1"] = row["time_beam_modes_s"] / vm if vm and row["time_beam_modes_s"] else None
    if trib and "error" not in trib:
        for n in (1, 4):
            row[f"trib_sag_n{n}_pct"] = tip_error_pct(L, trib.get(f"vp_static_n{n}"), sref)
        tm = trib.get("vp_modes_n1")
        row["trib_f1_n1_pct"] = (abs(tm["f1_hz"] - bm["f1_hz"]) / bm["f1_hz"] * 100.0) if _ok(tm) and _ok(bm) else None
        errs = [tip_error_pct(L, trib.get(f"{c}|coupled_n1"), rec.get(f"{c}|rods")) for c in ACTUATED_CASES]
        for c, e in zip(ACTUATED_CASES, errs):
            row[f"{c}|trib_coupled_n1_pct"] = e
        need = []
        for c in ACTUATED_CASES:
            ok_n = [n for n in ladder["coupled"] if (e := tip_error_pct(L, trib.get(f"{c}|coupled_n{n}"),
                                                                     rec.get(f"{c}|rods"))) is not None and e <= tol]
            need.append(min(ok_n) if ok_n else None)
        row["min_n_trib"] = None if (not ref_ok or any(x is None for x in need)) else max(need)
        row["trib_coupled_failed"] = any(not _ok(trib.get(f"{c}|coupled_n1")) for c in ACTUATED_CASES)
        row["act_trib_coupled_n1_pct"] = max(errs) if ref_ok and all(e is not None for e in errs) else None
        t_tr = sum((trib.get(f"{c}|coupled_n1") or {}).get("wall_time_s") or 0 for c in ACTUATED_CASES)
        row["time_trib_coupled_n1_s"] = t_tr
        row["speed_ratio_trib"] = t_rods / t_tr if t_tr > 0 else None
    if solid:
        ss, sm = solid.get("solid_static"), solid.get("solid_modes")
        row["solid_sag_mm"] = (float(np.linalg.norm(np.asarray(ss["tip_m"]) - [0, 0, L])) * 1e3) if _ok(ss) else None
        row["solid_f1_hz"] = sm.get("f1_hz") if _ok(sm) else None
        row["beam_vs_solid_sag_pct"] = tip_error_pct(L, bs, ss)
        row["beam_vs_solid_f1_pct"] = (abs(bm["f1_hz"] - sm["f1_hz"]) / sm["f1_hz"] * 100
                                       if _ok(bm) and _ok(sm) else None)
        row["vp_vs_solid_sag_pct"] = tip_error_pct(L, rec.get("vp_static_n1"), ss)
        row["vp_vs_solid_f1_pct"] = (abs(rec["vp_modes_n1"]["f1_hz"] - sm["f1_hz"]) / sm["f1_hz"] * 100
                                     if _ok(rec.get("vp_modes_n1")) and _ok(sm) else None)
        row["time_solid_s"] = ((ss or {}).get("wall_time_s") or 0) + ((sm or {}).get("wall_time_s") or 0)
    return row


# --- the sweep ------------------------------------------------------------------------------------

class _Missing:
    def exists(self) -> bool:
        return False


@dataclass
class SweepResult:
    plan: SweepPlan
    rows: list
    records: list
    computed: int
    loaded: int
    wall_time_s: float
    ladder: dict
    solid_ids: list = field(default_factory=list)
    serial_grids: list = field(default_factory=list)


def default_design_count(quick: bool) -> int:
    return 6 if quick else DEFAULT_DESIGNS


#: designs of the default run: the issue's "few hundred".  Measured (Dec 2026, this default: 300
#: valid designs of 525 sampled, 2 workers on the 2-core machine shared with other work at
#: nice 0): 3831 s wall (64 min); 23 s per design per worker on average, very uneven --
#: median 1.4 s, 3 segments median 43 s, the slowest 1706 s -- because the rods reference of a
#: three-segment robot is spatial (its rod layout has no mirror plane).  Thousands of designs are
#: ``--designs N --scheduler ADDRESS`` (6.4 worker-hours per 1000 designs).
DEFAULT_DESIGNS = 300
DEFAULT_SOLID = 2


def run_sweep(runner, n: int | None = None, *, quick: bool = False, explicit: list[dict] | None = None,
              solid: int | None = None, seed: int = SEED, point_fn=None, cached_only: bool = False,
              tributary: bool | None = None) -> SweepResult:
    """Plan (validate every design first), then run the grid through ``runner`` (a
    :class:`~validation.studies.runner.GridRunner`; resumable from its cache).

    ``tributary`` (default: not when quick): also run :func:`tributary_point` on every design
    (the VP with tributary wire lumping, a grid of its own).  ``point_fn`` replaces
    :func:`design_point` (tests).  ``solid``: how many designs (the
    smallest of the plan) also run the solid model, serially (default :data:`DEFAULT_SOLID`, 0
    when quick or cached-only).  ``cached_only``: use only the designs whose points are in the
    cache (an interrupted run's), computing none of the main grid."""
    t0 = time.perf_counter()
    plan = plan_sweep(n if n is not None else default_design_count(quick), explicit, seed,
                      max_disks=QUICK_MAX_DISKS if quick else None)
    ladder = QUICK_LADDER if quick else LADDER
    points = [{"v": POINT_VERSION, **d, "ladder": {k: list(v) for k, v in ladder.items()}} for d in plan.designs]
    if cached_only:          # chart what an interrupted run finished, computing nothing
        points = [q for q in points if (runner.path(NAME, q) or _Missing()).exists()]
        plan.designs = [d for d in plan.designs if any(q["id"] == d["id"] for q in points)]
    recs = runner.run(NAME, points, point_fn or design_point, desc="design sweep")
    computed, loaded = runner.computed, runner.loaded
    k = (0 if quick or cached_only else DEFAULT_SOLID) if solid is None else solid
    solid_recs: dict = {}
    solid_ids = []
    if k > 0 and point_fn is None:
        # the designs nearest the prototype's size first: the solid mesh grows with the robot
        order = sorted(points, key=lambda q: q["n_segments"] * q["disks_per_segment"])[:k]
        srecs = runner.run(NAME + "_solid", [{"v": POINT_VERSION, "solid": True, **{kk: q[kk] for kk in
                                              ("id", *PARAMS)}} for q in order], solid_point,
                           desc="solid subset", serial=True)
        computed += runner.computed
        loaded += runner.loaded
        for q, r in zip(order, srecs):
            solid_recs[q["id"]] = r
            solid_ids.append(q["id"])
    trib_recs: dict = {}
    if (not quick and point_fn is None if tributary is None else tributary) and points:
        def ref_tips(r):
            return {c: (r[f"{c}|rods"]["tip_m"] if _ok(r.get(f"{c}|rods")) else None) for c in ACTUATED_CASES}

        tq = [{"v": TRIBUTARY_VERSION, "tributary": True, **{kk: q[kk] for kk in ("id", *PARAMS)},
               "ladder": list(ladder["coupled"]), "ref_tips": ref_tips(r)} for q, r in zip(points, recs)]
        trs = runner.run(NAME + "_tributary", tq, tributary_point, desc="VP tributary lumping")
        computed += runner.computed
        loaded += runner.loaded
        trib_recs = {q["id"]: r for q, r in zip(points, trs)}
    rows = [design_row(q, r, solid_recs.get(q["id"]), trib=trib_recs.get(q["id"])) for q, r in zip(points, recs)]
    return SweepResult(plan=plan, rows=rows, records=recs, computed=computed, loaded=loaded,
                       wall_time_s=time.perf_counter() - t0, ladder=ladder, solid_ids=solid_ids,
                       serial_grids=list(getattr(runner, "serial_grids", [])))


def split(ids: list[str], holdout: float = 0.3, seed: int = SEED) -> tuple[set, set]:
    """A deterministic train / held-out split of design ids."""
    rng = np.random.default_rng(seed)
    order = list(rng.permutation(len(ids)))
    k = int(round(holdout * len(ids)))
    held = {ids[i] for i in order[:k]}
    return set(ids) - held, held
