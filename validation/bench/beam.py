"""Benchmark of the beam model: ``python -m validation.bench beam [--table] [options]``.

Default: a refinement study (elements per disk spacing 1, 2, 4, ...) of the prototype
printing DOFs, median wall time, f1 and the tip sag with their change per refinement.
``--table``: the modelling-choice table (every rod coupling x mass model x
disk-inertia source: tip sag and the first six frequencies, DOFs, wall time).
"""

from __future__ import annotations

import argparse
import itertools

from fea_reference.beam import DISK_INERTIA_SOURCES, ROD_COUPLINGS, BeamOptions, solve_modes, solve_static
from vp_model.design import prototype
from vp_model.design_io import load_design
from vp_model.loadcase import LoadCase

from validation.metrics import median_timed


def _timed(fn, repeats: int):
    out, median, _ = median_timed(fn, repeats)
    return out, median


def refinement(design, base: BeamOptions, levels: list[int], repeats: int) -> None:
    print(f"beam refinement: rods={base.rods} mass={base.mass} beam={base.beam} disk_inertia={base.disk_inertia}")
    print(
        f"{'n/spacing':>9} {'dofs':>6} {'t_modes ms':>10} {'t_static ms':>11} {'f1 Hz':>12} "
        f"{'d f1 rel':>9} {'tip sag mm':>11} {'d sag rel':>9}"
    )
    prev = None
    for n in levels:
        o = BeamOptions(
            rods=base.rods, mass=base.mass, beam=base.beam, disk_inertia=base.disk_inertia, elements_per_spacing=n
        )
        modes, tm = _timed(lambda: solve_modes(design, None, 6, o), repeats)
        stat, ts = _timed(lambda: solve_static(design, LoadCase(), o), repeats)
        f1, sag = modes.frequencies_hz[0], -stat.tip_position_m[0]
        df = "" if prev is None else f"{abs(f1 - prev[0]) / f1:9.1e}"
        ds = "" if prev is None else f"{abs(sag - prev[1]) / sag:9.1e}"
        print(f"{n:9d} {modes.dofs:6d} {tm * 1e3:10.1f} {ts * 1e3:11.1f} {f1:12.6f} {df:>9} {sag * 1e3:11.6f} {ds:>9}")
        prev = (f1, sag)


def table(design, n: int, beam: str, repeats: int) -> None:
    print(f"beam model, {n} elements per spacing, {beam}; tip sag = -x of disk 8 under gravity 9.81 m/s^2")
    print(
        "| rods | mass | disk inertia | tip sag (mm) | f1 | f2 | f3 | f4 | f5 | f6 (Hz) | modes | dofs | "
        "t static (ms) | t modes (ms) |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for rods, mass, inertia in itertools.product(ROD_COUPLINGS, ("consistent", "lumped"), DISK_INERTIA_SOURCES):
        o = BeamOptions(rods=rods, mass=mass, disk_inertia=inertia, elements_per_spacing=n, beam=beam)
        st, ts = _timed(lambda: solve_static(design, LoadCase(), o), repeats)
        md, tm = _timed(lambda: solve_modes(design, None, 6, o), repeats)
        fs = " | ".join(f"{f:.3f}" for f in md.frequencies_hz)
        labels = " ".join(
            {"bending-x": "bx", "bending-y": "by", "torsion": "t", "axial": "a"}.get(l, "m") for l in md.labels
        )
        print(
            f"| {rods} | {mass} | {inertia} | {-st.tip_position_m[0] * 1e3:.4f} | {fs} | {labels} | {md.dofs} | "
            f"{ts * 1e3:.1f} | {tm * 1e3:.1f} |"
        )


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m validation.bench beam", description=__doc__.splitlines()[0])
    p.add_argument("--robot", help="robot TOML (default: the prototype)")
    p.add_argument("--table", action="store_true", help="print the modelling-choice table instead")
    p.add_argument("--rods", choices=ROD_COUPLINGS, default="sliding")
    p.add_argument("--mass", choices=("consistent", "lumped"), default="consistent")
    p.add_argument("--beam", choices=("euler", "timoshenko"), default="euler")
    p.add_argument("--disk-inertia", choices=DISK_INERTIA_SOURCES, default="geometry")
    p.add_argument("--levels", type=int, nargs="+", default=[1, 2, 4, 8, 16, 32])
    p.add_argument("--elements-per-spacing", type=int, default=8, help="for --table (default 8)")
    p.add_argument("--repeats", type=int, default=3)
    a = p.parse_args(argv)
    design = load_design(a.robot) if a.robot else prototype()
    if a.table:
        table(design, a.elements_per_spacing, a.beam, a.repeats)
    else:
        refinement(
            design, BeamOptions(rods=a.rods, mass=a.mass, beam=a.beam, disk_inertia=a.disk_inertia), a.levels, a.repeats
        )
    return 0
