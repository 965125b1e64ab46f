"""Benchmark of the VP dynamics: ``python -m validation.bench dynamics [--part ...]``.

Parts (default ``speed``):

``speed``
    The 2.56 s zero-actuation response (frictionless, from straight) and the rod 1-1 10 N
    step with friction (from the zero-actuation equilibrium), for RK45 and the implicit
    methods: wall time, real-time factor (simulated s per wall s), nfev, njev, nlu, steps.
``profile``
    cProfile of one run (``--case``, ``--method``): the hot spots.
``modes``
    f1..f6 by linearisation for the lumping choices and subsegments 1, 2, 4, 8 (tributary
    wire), and the FFT route on a 2.56 s record, next to the paper's 7.81 Hz.
``table3``
    Sec. 6.4 / Table 3: the dynamic response's steady-state component (mean over the last
    half of the record) and final state against the static model, per disk in % of the
    disk's distance from the base and in mm, for rods 1-1 and 2-2 at 10 N.

Timings are noisy on a shared machine: each figure is the median of ``--repeats`` runs.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import statistics
import time

import numpy as np

from vp_model.contact import Friction
from vp_model.design import load_design, prototype
from vp_model.dynamics import simulate
from vp_model.loadcase import LoadCase
from vp_model.lumping import Lumping
from vp_model.modes import vp_modes
from vp_model.statics import solve_static

from validation.cases import PAPER_MU_ESTIMATE, get_case


def _case(name: str):
    c = get_case(name, dynamic=True)
    return c.load, c.start


def speed(design, methods, t_end, rtol, repeats, mu) -> None:
    print(f"VP dynamics speed, t_end = {t_end} s, rtol = {rtol:g}, atol = {rtol * 1e-3:g}, "
          f"median of {repeats} (shared machine: timings noisy)")
    print("| case | method | wall (s) | real-time factor | nfev | njev | nlu | steps | tip x mean (mm) | tip x p2p (mm) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name, fr in (("zero-actuation", Friction()), ("rod11-10N", Friction(mu=mu))):
        load, start = _case(name)
        for m in methods:
            walls, r = [], None
            for _ in range(repeats):
                r = simulate(design, load, t_end, method=m, rtol=rtol, start=start, friction=fr, energy=False)
                walls.append(r.wall_time_s)
            w = statistics.median(walls)
            tip = r.tip_x_stats()
            print(f"| {name} | {m} | {w:.2f} | {t_end / w:.3f} | {r.nfev} | {r.njev} | {r.nlu} | {r.steps} | "
                  f"{tip['mean_m'] * 1e3:.4f} | {tip['peak_to_peak_m'] * 1e3:.4f} |", flush=True)


def profile(design, name, method, t_end, rtol, mu, top) -> None:
    load, start = _case(name)
    fr = Friction(mu=mu) if np.any(load.tension_vector(design)) else Friction()
    pr = cProfile.Profile()
    pr.enable()
    r = simulate(design, load, t_end, method=method, rtol=rtol, start=start, friction=fr, energy=False)
    pr.disable()
    print(f"profile: {name}, {method}, t_end {t_end} s: wall {r.wall_time_s:.2f} s, nfev {r.nfev}, njev {r.njev}")
    s = io.StringIO()
    pstats.Stats(pr, stream=s).sort_stats("tottime").print_stats(top)
    print(s.getvalue())


def modes(design, fft_method, fft_rtol) -> None:
    print("VP natural frequencies by linearisation (zero actuation, both bending planes), Hz")
    print("| mass | inertia | wire | subsegments | dofs | f1 | f2 | f3 | f4 | f5 | f6 | labels |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    rows = [(Lumping(mass=m, inertia=i, wire=w), 1) for m in ("table1", "geometry") for i in ("geometry", "table1")
            for w in ("paper", "tributary")]
    rows += [(Lumping(wire="tributary"), n) for n in (2, 4, 8)]
    rows += [(Lumping(wire="tributary", inertia="table1"), n) for n in (2, 4, 8)]
    for lump, n in rows:
        r = vp_modes(design, LoadCase(), 6, subsegments=n, lumping=lump)
        fs = " | ".join(f"{f:.4f}" for f in r.frequencies_hz)
        lab = " ".join({"bending-x": "x", "bending-y": "y"}.get(x, "m") for x in r.labels)
        print(f"| {lump.mass} | {lump.inertia} | {lump.wire} | {n} | {r.dofs} | {fs} | {lab} |", flush=True)
    print("\nFFT route (Sec. 6.5): zero actuation released from straight, x of the disk, 2.56 s record")
    print("| inertia | disk | f1 linearised | FFT peak | +- | bin | refined (parabolic) | paper |")
    print("|---|---|---|---|---|---|---|---|")
    for inertia in ("geometry", "table1"):
        lump = Lumping(inertia=inertia)
        f1 = vp_modes(design, LoadCase(), 1, lumping=lump, planar=True).frequencies_hz[0]
        r = simulate(design, LoadCase(), 2.56, method=fft_method, rtol=fft_rtol, start="straight", lumping=lump,
                     energy=False)
        for disk in (1, 8):
            pk = r.fft_peak(disk)
            print(f"| {inertia} | {disk} | {f1:.4f} | {pk.frequency_hz:.4f} | {pk.uncertainty_hz:.4f} | "
                  f"{pk.bin_hz:.6f} | {pk.refined_hz:.4f} | 7.81 (VP), 9.76 (FEA) |", flush=True)
        tip = r.tip_x_stats()
        print(f"  tip x ({inertia}): min {tip['min_m'] * 1e3:.4f} max {tip['max_m'] * 1e3:.4f} mean "
              f"{tip['mean_m'] * 1e3:.4f} p2p {tip['peak_to_peak_m'] * 1e3:.4f} mm "
              f"(Fig. 8: 9.48 mm about -4.74 mm)")


def table3(design, t_end, method, rtol, mu) -> None:
    z = np.cumsum(design.disk_spacings_m)
    for name in ("rod11-10N", "rod22-10N"):
        load, start = _case(name)
        fr = Friction(mu=mu)
        r = simulate(design, load, t_end, method=method, rtol=rtol, start=start, friction=fr)
        st_mu = solve_static(design, load, friction=fr)
        st_0 = solve_static(design, load, friction=Friction(mu=0.0))
        ss = r.steady_state_disk_positions_m()
        print(f"\n{name}, mu = {mu}, d_sat = {fr.d_sat_m_s} m/s, {method} rtol {rtol:g}, t_end {t_end} s "
              f"(wall {r.wall_time_s:.1f} s): steady-state component = mean over the last half")
        print("| disk | ss vs static mu (%) | (mm) | ss vs static mu=0 (%) | (mm) | final vs static mu (%) | (mm) |")
        print("|---|---|---|---|---|---|---|")
        for d in range(design.n_disks):
            e1 = np.linalg.norm(ss[d] - st_mu.disk_positions_m[d])
            e0 = np.linalg.norm(ss[d] - st_0.disk_positions_m[d])
            ef = np.linalg.norm(r.disk_positions_m[-1, d] - st_mu.disk_positions_m[d])
            print(f"| {d + 1} | {100 * e1 / z[d]:.4f} | {1e3 * e1:.4f} | {100 * e0 / z[d]:.4f} | {1e3 * e0:.4f} | "
                  f"{100 * ef / z[d]:.4f} | {1e3 * ef:.4f} |")
        tip = r.tip_x_stats(0.5)
        print(f"tip x over the last half: p2p {tip['peak_to_peak_m'] * 1e3:.3f} mm; friction work "
              f"{r.friction_work_j[-1]:.4e} J, tension work {r.tension_work_j[-1]:.4e} J, "
              f"energy-balance residual max {np.max(np.abs(r.energy_balance_j)):.3e} J", flush=True)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m validation.bench dynamics", description=__doc__.splitlines()[0])
    p.add_argument("--robot", help="robot TOML (default: the prototype)")
    p.add_argument("--part", choices=("speed", "profile", "modes", "table3", "all"), default="speed")
    p.add_argument("--methods", nargs="+", default=["RK45", "Radau", "BDF", "LSODA"])
    p.add_argument("--method", default="Radau", help="for profile / table3 / the FFT run")
    p.add_argument("--case", default="zero-actuation", help="for profile")
    p.add_argument("--t-end", type=float, default=2.56)
    p.add_argument("--rtol", type=float, default=1e-3)
    p.add_argument("--mu", type=float, default=PAPER_MU_ESTIMATE)
    p.add_argument("--repeats", type=int, default=1)
    p.add_argument("--top", type=int, default=20)
    a = p.parse_args(argv)
    design = load_design(a.robot) if a.robot else prototype()
    t0 = time.perf_counter()
    if a.part in ("speed", "all"):
        speed(design, a.methods, a.t_end, a.rtol, a.repeats, a.mu)
    if a.part in ("profile", "all"):
        profile(design, a.case, a.method, a.t_end, a.rtol, a.mu, a.top)
    if a.part in ("modes", "all"):
        modes(design, a.method, a.rtol)
    if a.part in ("table3", "all"):
        table3(design, a.t_end, a.method, a.rtol, a.mu)
    print(f"\n(total {time.perf_counter() - t0:.1f} s)")
    return 0
