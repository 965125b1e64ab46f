"""Resource guards of the command line: inputs that would need absurd memory or time are
refused before any work, with the estimate and the limit (exit 2).

The limits are generous for the field (the prototype needs 16 VP unknowns, ~1,000 beam dofs,
~200k solid dofs); they exist so that a typo (``--subsegments 1000000``, ``--dt-out 1e-9``)
ends in one sentence instead of an out-of-memory kill an hour later.

Between "fine" and "absurd" the VP's cost is *estimated* before the work (:func:`vp_cost`,
from the unknowns of the chosen contact model and the scaling measured on the 2-core
development machine, see :data:`VP_COST_FITS`): a run estimated above :data:`SLOW_S` is
announced with its estimate (a warning; it runs), one whose memory estimate exceeds this
machine's memory or whose time estimate exceeds :data:`MAX_S` is refused naming the flag to
change and the largest value that fits.  The estimates are within a factor of a few (the
Newton iterations of a long robot grow with its length); they are for the order of magnitude.
"""

from __future__ import annotations

import math
import warnings

from .common import CLIError

#: designs
MAX_DISKS = 1000
#: VP unknowns (2 per subsegment): the complex-step Jacobian holds n^2 complex numbers
MAX_VP_UNKNOWNS = 4096
#: beam elements along the core
MAX_BEAM_ELEMENTS = 200_000
#: solid: estimated tetrahedra
MAX_SOLID_ELEMENTS = 4_000_000
#: dynamics: output samples and Newmark steps
MAX_OUTPUT_SAMPLES = 2_000_000
MAX_NEWMARK_STEPS = 2_000_000

_BYTES_PER_GB = 1024**3
#: a run estimated above this many seconds is announced with its estimate (warning)
SLOW_S = 60.0
#: a run estimated above this many seconds (a day) is refused
MAX_S = 86400.0
#: a mesh estimated above this many tetrahedra is announced (the default mesh has ~35,000)
SLOW_SOLID_ELEMENTS = 1_000_000


def check_design(design, flag: str = "--robot") -> None:
    if design.n_disks > MAX_DISKS:
        raise CLIError(
            f"{flag}: {design.n_disks} disks (limit {MAX_DISKS}): the VP alone would solve "
            f"{2 * design.n_disks} unknowns with a {16 * (2 * design.n_disks) ** 2 / _BYTES_PER_GB:.2g} GB "
            "Jacobian per Newton step"
        )


def check_vp(design, subsegments: int) -> None:
    n = 2 * subsegments * design.n_disks
    if n > MAX_VP_UNKNOWNS:
        raise CLIError(
            f"--subsegments {subsegments}: {n:,} VP unknowns (limit {MAX_VP_UNKNOWNS:,}); the complex-step "
            f"Jacobian alone would take {16.0 * n * n / _BYTES_PER_GB:.3g} GB and ~n^3 = {n**3:.2g} "
            "operations per Newton step"
        )


def check_beam(design, elements_per_spacing: int) -> None:
    n = elements_per_spacing * design.n_disks
    if n > MAX_BEAM_ELEMENTS:
        raise CLIError(
            f"--elements-per-spacing {elements_per_spacing}: {n:,} core elements (limit "
            f"{MAX_BEAM_ELEMENTS:,}), about {n * 6 * 7:,} dofs with the rods"
        )


def rod_crossings(design) -> int:
    """Rod-disk crossings: every rod of segment k passes the disks of segments 1..k."""
    total, disks = 0, 0
    for seg in design.segments:
        disks += seg.n_disks
        total += seg.n_rods * disks
    return total


#: the structured mesh's size, measured on the prototype (Dec 2026): default mesh 34,713
#: tetrahedra, --rods bonded 83,151, --mesh-size 0.0012 45,081, --circumferential 36 61,572,
#: --disk-size 0.002 41,328; the free route 118,005 (x3.4)
FREE_ROUTE_FACTOR = 3.4


def solid_element_estimate(design, mesh) -> float:
    """Tetrahedra of the robot's mesh (within ~25 % of the measured counts above): the
    cross-section triangulation (about 1.85 n triangles inside each wire of ``circumferential``
    n segments, 7.2 n around each circle in a disk, the disk annulus at ``disk_size_m``)
    extruded through z-layers (``element_length_m`` along the free spans, ``disk_layers``
    through each disk), 3 tetrahedra per prism; x :data:`FREE_ROUTE_FACTOR` for the free route."""
    n = mesh.circumferential
    bonded = getattr(mesh, "rods", "smeared") == "bonded"
    rods = sum(s.n_rods for s in design.segments)
    disk_t = sum(s.n_disks * getattr(s.disk, "thickness_m", 0.0) for s in design.segments if s.disk is not None)
    spans = design.n_disks
    free_layers = max(design.length_m - disk_t, 0.0) / mesh.element_length_m + spans
    wires = 1 + (rods if bonded else 0)
    free = free_layers * wires * 1.85 * n
    layers = getattr(mesh, "disk_layers", 1)
    if getattr(mesh, "order", 2) == 1 and layers % 2:
        layers += 1
    seg = design.segments[0]
    disk_r = seg.disk.radius_m if seg.disk is not None else seg.core.diameter_m
    annulus = math.pi * disk_r**2 / (0.433 * mesh.disk_size_m**2)
    disks = design.n_disks * layers * (annulus + (1 + rods) * 7.2 * n)
    est = 3.0 * (free + disks)
    return est * (FREE_ROUTE_FACTOR if getattr(mesh, "route", "structured") == "free" else 1.0)


def check_solid(design, mesh) -> None:
    """Refuse a mesh above :data:`MAX_SOLID_ELEMENTS` tetrahedra; announce one above
    :data:`SLOW_SOLID_ELEMENTS` (a warning with the estimate)."""
    n = solid_element_estimate(design, mesh)
    flags = (
        f"--mesh-size {mesh.element_length_m:g} / --circumferential {mesh.circumferential} / "
        f"--disk-size {mesh.disk_size_m:g} / --disk-layers {getattr(mesh, 'disk_layers', 1)}"
    )
    if n > MAX_SOLID_ELEMENTS:
        raise CLIError(
            f"{flags}: about {n:.2g} tetrahedra (limit {MAX_SOLID_ELEMENTS:.0e}); coarsen the mesh "
            "(a larger --mesh-size or --disk-size, a smaller --circumferential or --disk-layers)"
        )
    if n > SLOW_SOLID_ELEMENTS:
        dofs = (5.8 if getattr(mesh, "order", 2) == 2 else 0.6) * n
        warnings.warn(
            f"{flags}: about {n:.2g} tetrahedra ({n / 35_000:.0f} times the default mesh's 35,000): "
            f"meshing alone takes minutes and a solve has about {dofs:.2g} dofs",
            RuntimeWarning,
            stacklevel=2,
        )


def check_dynamic(t_end_s: float, dt_out: float, n_disks: int, n_unknowns: int) -> None:
    samples = t_end_s / dt_out + 1
    if samples > MAX_OUTPUT_SAMPLES:
        per = 8 * (3 * n_disks + 4 * n_unknowns + 6)
        raise CLIError(
            f"--dt-out {dt_out:g}: {samples:.3g} output samples over {t_end_s:g} s (limit "
            f"{MAX_OUTPUT_SAMPLES:.0e}), about {samples * per / _BYTES_PER_GB:.3g} GB of results"
        )


def check_newmark_steps(t_end_s: float, f1_hz: float, period_tol: float) -> None:
    """Newmark's step from the lowest mode's period error: h = sqrt(12 tol) / omega_1."""
    if not (f1_hz > 0):
        return
    h = math.sqrt(12 * period_tol) / (2 * math.pi * f1_hz)
    steps = t_end_s / h
    if steps > MAX_NEWMARK_STEPS:
        raise CLIError(
            f"--period-tol {period_tol:g}: a step of {h:.3g} s, {steps:.3g} steps over {t_end_s:g} s "
            f"(limit {MAX_NEWMARK_STEPS:.0e}); the period error of the lowest mode ({f1_hz:.3g} Hz) "
            f"needs --period-tol >= {12**-1 * (2 * math.pi * f1_hz * t_end_s / MAX_NEWMARK_STEPS) ** 2:.1e}"
        )


# --- the VP's cost: estimated before the work --------------------------------------------------

#: (what the unknowns u are, t(u) in s, memory(u) in GB) per command and contact model, fitted to
#: the wall time of the solve and the peak memory measured on the 2-core development machine
#: (Dec 2026, the prototype with --subsegments 2..64 and designs of 16..128 disks):
#: coupled statics 22 s / 0.33 GB at u = 1868 and 52 s / 0.82 GB at 3660; paper statics 8.3 s
#: at u = 128 and 31 s at 256; coupled modes 19 s / 0.57 GB at u = 524, 106 s / 3.3 GB at 972,
#: 493 s at 1868.
VP_COST_FITS = {
    "static-coupled": ("unknowns of the core, the rods and their multipliers", 3.0, 25.0, 2000.0, 1.5, 56e-9, 2.0),
    "static-paper": ("core unknowns (subsegments x disks)", 3.0, 31.0, 256.0, 2.0, 4e-6, 2.0),
    "modes-coupled": ("unknowns of the core, the rods and their multipliers", 3.0, 106.0, 972.0, 2.5, 3.2, 2.5),
    "modes-paper": ("core unknowns (subsegments x disks)", 3.0, 31.0, 256.0, 2.0, 4e-6, 2.0),
}


def vp_unknowns(design, subsegments: int, contact: str = "coupled", rod_subsegments: int | None = None) -> int:
    """The VP's unknowns in the plane (a spatial solve has about twice as many): the core's
    ``subsegments x disks`` curvatures, and for the coupled contact every rod's arcs
    (``rod_subsegments``, default 2 x subsegments, about (2 r + 2) / 3 per rod-disk crossing)
    and about 1.45 multipliers per crossing (exact for the prototype's counts)."""
    core = subsegments * design.n_disks
    if contact != "coupled":
        return core
    rs = rod_subsegments if rod_subsegments is not None else 2 * subsegments
    return int(round(core + rod_crossings(design) * ((2 * rs + 2) / 3 + 1.45)))


def vp_cost(command: str, design, subsegments: int, contact: str = "coupled", rod_subsegments=None):
    """(unknowns, seconds, GB) estimated for ``vpfea COMMAND`` with the VP (see
    :data:`VP_COST_FITS`); ``dynamic`` counts its initial static solve only (a lower bound)."""
    kind = "modes" if command == "modes" else "static"
    what, t0, t1, u1, p_t, m1, p_m = VP_COST_FITS[f"{kind}-{'coupled' if contact == 'coupled' else 'paper'}"]
    u = vp_unknowns(design, subsegments, contact, rod_subsegments)
    seconds = t0 + t1 * (u / u1) ** p_t
    gb = 0.15 + (m1 * u**p_m if kind == "static" else m1 * (u / u1) ** p_m)
    return u, seconds, gb


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def check_vp_cost(command: str, design, subsegments: int, contact: str, rod_subsegments=None, flag=None) -> None:
    """Refuse a VP run whose memory estimate exceeds this machine's memory or whose time
    estimate exceeds :data:`MAX_S`, naming the flag to change (``flag``, default
    ``--subsegments``) and the largest subsegment count that fits; announce one estimated
    above :data:`SLOW_S` (a warning, it runs)."""
    from validation.execution.executors import physical_memory_gb

    u, t, gb = vp_cost(command, design, subsegments, contact, rod_subsegments)
    ram = physical_memory_gb()
    what = (
        f"vpfea {command} with the {contact} contact, {design.n_disks} disks and {subsegments} subsegment(s): "
        f"about {u:,} unknowns, an estimated {_duration(t)} and {gb:.2g} GB"
        + (" for its initial static solve alone" if command == "dynamic" else "")
    )
    if (ram is not None and gb > 0.8 * ram) or t > MAX_S:
        fits = [
            k
            for k in range(subsegments - 1, 0, -1)
            if (lambda c: c[1] <= MAX_S and (ram is None or c[2] <= 0.8 * ram))(
                vp_cost(command, design, k, contact, None if rod_subsegments is None else 2 * k)
            )
        ]
        limit = f"this machine has {ram:.0f} GB" if ram is not None and gb > 0.8 * ram else f"limit {_duration(MAX_S)}"
        fix = f"use --subsegments {fits[0]} or fewer" if fits else "use a design with fewer disks (--robot)"
        raise CLIError(f"{flag or '--subsegments'} {subsegments}: {what} ({limit}); {fix}")
    if t > SLOW_S:
        warnings.warn(f"{what} (estimated from the scaling measured on 2 cores)", RuntimeWarning, stacklevel=2)


def preflight(args) -> None:
    """The cost guards that need the parsed flags and the design, before a command's work:
    ``vpfea static/modes/dynamic --model vp`` (:func:`check_vp_cost`)."""
    if getattr(args, "command", None) not in ("static", "modes", "dynamic") or getattr(args, "model", "vp") != "vp":
        return
    if getattr(args, "list_cases", False):
        return
    from vp_model.options import VPOptions

    from .common import load_robot

    d = VPOptions()
    subsegments = getattr(args, "subsegments", None) or d.subsegments
    contact = getattr(args, "contact_model", None) or d.contact
    rs = getattr(args, "rod_subsegments", None)
    design = load_robot(args)
    flag = "--rod-subsegments" if rs is not None and getattr(args, "subsegments", None) is None else None
    if design.n_disks * subsegments > MAX_VP_UNKNOWNS:
        return  # check_vp refuses it with the Jacobian's memory, in the command
    check_vp_cost(args.command, design, subsegments, contact, rs, flag=flag)


# --- the design sweep --------------------------------------------------------------------------

#: the most designs ``vpfea sweep --designs`` plans (~640 worker-hours at the measured rate)
MAX_SWEEP_DESIGNS = 100_000
#: seconds per design per worker, measured for the default run (validation/sweep/run.py: 300
#: designs, 2 workers, 3831 s wall; very uneven, median 1.4 s)
SWEEP_S_PER_DESIGN = 23.0


def check_sweep(designs: int, workers: int = 1, remote: bool = False) -> None:
    """``--designs N``: refused above :data:`MAX_SWEEP_DESIGNS` (planning alone samples and checks
    every design), announced with the estimate when it takes more than an hour on ``workers``
    local workers (``remote``: a scheduler's workers, whose number is not known here)."""
    hours = designs * SWEEP_S_PER_DESIGN / 3600
    if designs > MAX_SWEEP_DESIGNS:
        raise CLIError(
            f"--designs {designs}: limit {MAX_SWEEP_DESIGNS:,} (about {hours:,.0f} worker-hours at the measured "
            f"{SWEEP_S_PER_DESIGN:g} s per design per worker); split the sweep or use fewer designs"
        )
    wall = hours / max(1, workers)
    if not remote and wall > 1.0:
        warnings.warn(
            f"--designs {designs}: about {hours:.0f} worker-hours ({SWEEP_S_PER_DESIGN:g} s per design per worker "
            f"measured), so about {wall:.0f} h on {max(1, workers)} worker(s); finished designs are cached "
            "(an interrupted sweep resumes), and --scheduler runs them on more machines",
            RuntimeWarning,
            stacklevel=2,
        )
