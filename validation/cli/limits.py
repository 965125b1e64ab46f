"""Resource guards of the command line: inputs that would need absurd memory or time are
refused before any work, with the estimate and the limit (exit 2).

The limits are generous for the field (the prototype needs 16 VP unknowns, ~1,000 beam dofs,
~200k solid dofs); they exist so that a typo (``--subsegments 1000000``, ``--dt-out 1e-9``)
ends in one sentence instead of an out-of-memory kill an hour later.
"""

from __future__ import annotations

import math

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


def solid_element_estimate(design, mesh) -> float:
    """Rough tetrahedron count of the structured mesh: layers along the robot times the
    triangles of the cross-section (wires of ``circumferential`` segments, disks of
    ``disk_size_m``) times 3 tetrahedra per prism."""
    layers = design.length_m / mesh.element_length_m
    wires = 1 + sum(s.n_rods for s in design.segments)
    seg = design.segments[0]
    disk_r = seg.disk.radius_m if seg.disk is not None else seg.core.diameter_m
    tri = wires * mesh.circumferential**2 / 2 + math.pi * disk_r**2 / (mesh.disk_size_m**2 / 2) * 0.1
    return 3.0 * layers * tri


def check_solid(design, mesh) -> None:
    n = solid_element_estimate(design, mesh)
    if n > MAX_SOLID_ELEMENTS:
        raise CLIError(
            f"--mesh-size {mesh.element_length_m:g} / --circumferential {mesh.circumferential}: about "
            f"{n:.2g} tetrahedra (limit {MAX_SOLID_ELEMENTS:.0e}); coarsen the mesh"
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
