"""Benchmark of the VP dynamics: ``python -m validation.bench dynamics [--part ...]``.

Parts (default ``speed``):

``speed``
    The right-hand side's per-call cost (fast planar path and the general chain, side by
    side), then the 2.56 s zero-actuation response (frictionless, from straight) and the
    rod 1-1 10 N step with friction (mu = PAPER_MU_ESTIMATE, from the zero-actuation
    equilibrium), for RK45, Radau, LSODA and the fixed-step Newmark ("newmark"): wall time,
    real-time factor (simulated s per wall s), nfev, njev, nlu, steps, step, and the errors of
    the tip x history against a tight reference (DOP853 / Radau at rtol 1e-8, cached in
    ``--ref-cache``): mean, peak-to-peak, FFT peak (parabolic refinement), max abs.
``profile``
    cProfile of one run (``--case``, ``--method``): the hot spots.
``modes``
    f1..f6 by linearisation for the lumping choices and subsegments 1, 2, 4, 8 (tributary
    wire), and the FFT route on a 2.56 s record, next to the paper's 7.81 Hz.
``table3``
    Sec. 6.4 / Table 3: the dynamic response's steady-state component (mean over the last
    half of the record) and final state against the static model, per disk in % of the
    disk's distance from the base and in mm, for rods 1-1 and 2-2 at 10 N.

``--backend`` (auto, numba, numpy; :mod:`vp_model.backend`) picks where the runs of ``speed``,
``profile``, ``modes`` and ``table3`` execute; the right-hand side's cost is shown for both
backends side by side (numpy reference path and compiled kernels).

Timings are noisy on a shared machine: each figure is the median of ``--repeats`` runs.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import os
import pstats
import statistics
import time

import numpy as np

from vp_model import (
    Friction,
    LoadCase,
    Lumping,
    VPDynamics,
    VPOptions,
    cached_model,
    fft_peak,
    load_design,
    prototype,
    simulate,
    solve_static,
    vp_modes,
)
from vp_model.backend import BACKENDS, numba_importable

from validation.cases import PAPER_MU_ESTIMATE, get_case


def _case(name: str):
    c = get_case(name, dynamic=True)
    return c.load, c.start


#: Tight references of the speed part: (method, rtol, atol).
REFERENCE = {"zero-actuation": ("DOP853", 1e-8, 1e-11), "rod11-10N": ("Radau", 1e-8, 1e-11)}
#: The speed part's method list: solve_ivp's and the fixed-step Newmark of vp_model.dynamics.integrators.
SPEED_METHODS = ["RK45", "Radau", "LSODA", "newmark"]
#: Runs longer than this (s) are not repeated by ``--repeats``.
CHEAP_S = 5.0


def _friction(name: str, mu: float) -> Friction:
    return Friction() if name == "zero-actuation" else Friction(mu=mu)


def reference(design, name: str, t_end: float, mu: float, cache_dir: str | None):
    """(t, tip x (m)) of the tight reference run for a speed case, cached as NPZ in ``cache_dir``."""
    import hashlib
    import os

    method, rtol, atol = REFERENCE[name]
    key = hashlib.sha1(repr((repr(design), name, t_end, mu, method, rtol, atol, 1e-3)).encode()).hexdigest()[:12]
    path = os.path.join(cache_dir, f"dyn-ref-{name}-{key}.npz") if cache_dir else None
    if path and os.path.exists(path):
        d = np.load(path)
        return d["t"], d["tip_x"], float(d["wall"]), str(d["label"])
    load, start = _case(name)
    r = simulate(
        design,
        load,
        t_end,
        method=method,
        rtol=rtol,
        atol=atol,
        start=start,
        friction=_friction(name, mu),
        contact="paper",
        energy=False,
    )
    if not r.success:
        raise RuntimeError(f"reference run {name} {method} failed: {r.message}")
    label = f"{method} rtol {rtol:g} atol {atol:g} ({r.steps} steps, {r.nfev} nfev)"
    if path:
        os.makedirs(cache_dir, exist_ok=True)
        tmp = path + ".tmp.npz"
        np.savez(tmp, t=r.t, tip_x=r.tip_path_m[:, 0], wall=r.wall_time_s, label=label)
        os.replace(tmp, path)
    return r.t, r.tip_path_m[:, 0], r.wall_time_s, label


def tip_errors(t, x, t_ref, x_ref) -> dict:
    """Errors of a tip-x history against the reference on the same samples."""
    if t.shape != t_ref.shape or not np.allclose(t, t_ref):
        raise ValueError("tip histories must share their output samples")
    pk, pk_ref = fft_peak(t, x), fft_peak(t_ref, x_ref)
    return {
        "mean_rel": (x.mean() - x_ref.mean()) / abs(x_ref.mean()),
        "p2p_rel": (np.ptp(x) - np.ptp(x_ref)) / np.ptp(x_ref),
        "fft_hz": pk.refined_hz,
        "fft_ref_hz": pk_ref.refined_hz,
        "fft_bin_hz": pk.frequency_hz,
        "fft_bin_ref_hz": pk_ref.frequency_hz,
        "max_abs_m": float(np.max(np.abs(x - x_ref))),
        "rms_m": float(np.sqrt(np.mean((x - x_ref) ** 2))),
    }


def speed(design, methods, t_end, rtol, repeats, mu, cache_dir=None, newmark_kw=None, backend="auto") -> None:
    """Side by side in one run: wall (median of ``repeats``), real-time factor, counts, errors."""
    newmark_kw = newmark_kw or {}
    opts = VPOptions(backend=backend)
    print(
        f"VP dynamics speed, t_end = {t_end} s, rtol = {rtol:g}, atol = {rtol * 1e-3:g} (solve_ivp methods); "
        f"newmark {newmark_kw or 'defaults (rho_inf 1, period_tol 1e-3)'}; median of {repeats} for runs "
        f"under {CHEAP_S:g} s "
        f"(shared machine: timings noisy, compare within this table)"
    )
    for name in ("zero-actuation", "rod11-10N"):
        t_ref, x_ref, w_ref, label = reference(design, name, t_end, mu, cache_dir)
        print(
            f"\n{name} (mu = {_friction(name, mu).mu}); reference {label}, wall {w_ref:.1f} s: tip x mean "
            f"{x_ref.mean() * 1e3:.4f} mm, p2p {np.ptp(x_ref) * 1e3:.4f} mm"
        )
        print(
            "| method | wall (s) | real-time factor | nfev | njev | nlu | steps | step (ms) | mean tip x err (%) "
            "| p2p err (%) | FFT peak (Hz) [ref] | max abs err (mm) |"
        )
        print("|---|---|---|---|---|---|---|---|---|---|---|---|")
        load, start = _case(name)
        for m in methods:
            walls, r = [], None
            for _ in range(repeats):
                kw = newmark_kw if m == "newmark" else {}
                r = simulate(
                    design,
                    load,
                    t_end,
                    method=m,
                    rtol=rtol,
                    start=start,
                    friction=_friction(name, mu),
                    contact="paper",
                    energy=False,
                    options=opts,
                    **kw,
                )
                walls.append(r.wall_time_s)
                if r.wall_time_s > CHEAP_S:  # repeat only the cheap runs
                    break
            w = statistics.median(walls)
            e = tip_errors(r.t, r.tip_path_m[:, 0], t_ref, x_ref)
            h = r.details.get("integrator", {}).get("step_s")
            hs = f"{h * 1e3:.3f}" if h else f"{t_end / max(r.steps, 1) * 1e3:.3f} (mean)"
            print(
                f"| {m} | {w:.3f} | {t_end / w:.2f} | {r.nfev} | {r.njev} | {r.nlu} | {r.steps} | {hs} | "
                f"{100 * e['mean_rel']:+.4f} | {100 * e['p2p_rel']:+.4f} | {e['fft_hz']:.4f} [{e['fft_ref_hz']:.4f}] | "
                f"{e['max_abs_m'] * 1e3:.4f} |",
                flush=True,
            )


def rhs_cost(design, mu, n=2000) -> None:
    """Per-call cost of the right-hand side and the complex-step Jacobian, side by side: the fast
    planar path and the general chain, each on the numpy path and on the compiled kernels."""
    model = cached_model(design, 1, Lumping())
    print("\nRight-hand side cost per call (us), one real state / the 2n-lane complex-step Jacobian")
    print("| case | path | backend | rhs (us) | jac (us) |")
    print("|---|---|---|---|---|")
    rng = np.random.default_rng(0)
    backends = ("numpy", "numba") if numba_importable()[0] else ("numpy",)
    for name in ("zero-actuation", "rod11-10N"):
        load, _ = _case(name)
        X = np.concatenate([rng.normal(size=8) * 0.5, rng.normal(size=8)])
        for label, fast, be in [
            (lb, f, b)
            for lb, f in (("fast planar (dynamics_planar)", True), ("general chain, beta columns", False))
            for b in backends
        ]:
            sysd = VPDynamics(
                model,
                load.tension_vector(design),
                load.gravity_vector_m_s2,
                _friction(name, mu),
                planar=True,
                fast_planar=fast,
                backend=be,
            )
            for f in (sysd.rhs, sysd.jac):
                f(0.0, X)
            t0 = time.perf_counter()
            for _ in range(n):
                sysd.rhs(0.0, X)
            t1 = time.perf_counter()
            for _ in range(n // 10):
                sysd.jac(0.0, X)
            t2 = time.perf_counter()
            ran = "numba" if sysd.kernel is not None else "numpy"
            print(
                f"| {name} | {label} | {be} (ran {ran}) | {(t1 - t0) / n * 1e6:.1f} | "
                f"{(t2 - t1) / (n // 10) * 1e6:.1f} |",
                flush=True,
            )


def profile(design, name, method, t_end, rtol, mu, top, backend="auto") -> None:
    load, start = _case(name)
    fr = Friction(mu=mu) if np.any(load.tension_vector(design)) else Friction()
    pr = cProfile.Profile()
    pr.enable()
    r = simulate(
        design,
        load,
        t_end,
        method=method,
        rtol=rtol,
        start=start,
        friction=fr,
        contact="paper",
        energy=False,
        options=VPOptions(backend=backend),
    )
    pr.disable()
    print(f"profile: {name}, {method}, t_end {t_end} s: wall {r.wall_time_s:.2f} s, nfev {r.nfev}, njev {r.njev}")
    s = io.StringIO()
    pstats.Stats(pr, stream=s).sort_stats("tottime").print_stats(top)
    print(s.getvalue())


def modes(design, fft_method, fft_rtol, backend="auto") -> None:
    opts = VPOptions(backend=backend)
    print("VP natural frequencies by linearisation (zero actuation, both bending planes), Hz")
    print("| mass | inertia | wire | subsegments | dofs | f1 | f2 | f3 | f4 | f5 | f6 | labels |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    rows = [
        (Lumping(mass=m, inertia=i, wire=w), 1)
        for m in ("table1", "geometry")
        for i in ("geometry", "table1")
        for w in ("paper", "tributary")
    ]
    rows += [(Lumping(wire="tributary"), n) for n in (2, 4, 8)]
    rows += [(Lumping(wire="tributary", inertia="table1"), n) for n in (2, 4, 8)]
    for lump, n in rows:
        r = vp_modes(design, LoadCase(), 6, subsegments=n, lumping=lump, contact="paper", backend=backend)
        fs = " | ".join(f"{f:.4f}" for f in r.frequencies_hz)
        lab = " ".join({"bending-x": "x", "bending-y": "y"}.get(x, "m") for x in r.labels)
        print(f"| {lump.mass} | {lump.inertia} | {lump.wire} | {n} | {r.dofs} | {fs} | {lab} |", flush=True)
    print("\nFFT route (Sec. 6.5): zero actuation released from straight, x of the disk, 2.56 s record")
    print("| inertia | disk | f1 linearised | FFT peak | +- | bin | refined (parabolic) | paper |")
    print("|---|---|---|---|---|---|---|---|")
    for inertia in ("geometry", "table1"):
        lump = Lumping(inertia=inertia)
        f1 = vp_modes(
            design, LoadCase(), 1, lumping=lump, planar=True, contact="paper", backend=backend
        ).frequencies_hz[0]
        r = simulate(
            design,
            LoadCase(),
            2.56,
            method=fft_method,
            rtol=fft_rtol,
            start="straight",
            lumping=lump,
            contact="paper",
            energy=False,
            options=opts,
        )
        for disk in (1, 8):
            pk = r.fft_peak(disk)
            print(
                f"| {inertia} | {disk} | {f1:.4f} | {pk.frequency_hz:.4f} | {pk.uncertainty_hz:.4f} | "
                f"{pk.bin_hz:.6f} | {pk.refined_hz:.4f} | 7.81 (VP), 9.76 (FEA) |",
                flush=True,
            )
        tip = r.tip_x_stats()
        print(
            f"  tip x ({inertia}): min {tip['min_m'] * 1e3:.4f} max {tip['max_m'] * 1e3:.4f} mean "
            f"{tip['mean_m'] * 1e3:.4f} p2p {tip['peak_to_peak_m'] * 1e3:.4f} mm "
            f"(Fig. 8: 9.48 mm about -4.74 mm)"
        )


def table3(design, t_end, method, rtol, mu, backend="auto") -> None:
    opts = VPOptions(backend=backend)
    z = np.cumsum(design.disk_spacings_m)
    for name in ("rod11-10N", "rod22-10N"):
        load, start = _case(name)
        fr = Friction(mu=mu)
        r = simulate(
            design, load, t_end, method=method, rtol=rtol, start=start, friction=fr, contact="paper", options=opts
        )
        st_mu = solve_static(design, load, opts, friction=fr, contact="paper")
        st_0 = solve_static(design, load, opts, friction=Friction(mu=0.0), contact="paper")
        ss = r.steady_state_disk_positions_m()
        print(
            f"\n{name}, mu = {mu}, d_sat = {fr.d_sat_m_s} m/s, {method} rtol {rtol:g}, t_end {t_end} s "
            f"(wall {r.wall_time_s:.1f} s): steady-state component = mean over the last half"
        )
        print("| disk | ss vs static mu (%) | (mm) | ss vs static mu=0 (%) | (mm) | final vs static mu (%) | (mm) |")
        print("|---|---|---|---|---|---|---|")
        for d in range(design.n_disks):
            e1 = np.linalg.norm(ss[d] - st_mu.disk_positions_m[d])
            e0 = np.linalg.norm(ss[d] - st_0.disk_positions_m[d])
            ef = np.linalg.norm(r.disk_positions_m[-1, d] - st_mu.disk_positions_m[d])
            print(
                f"| {d + 1} | {100 * e1 / z[d]:.4f} | {1e3 * e1:.4f} | {100 * e0 / z[d]:.4f} | {1e3 * e0:.4f} | "
                f"{100 * ef / z[d]:.4f} | {1e3 * ef:.4f} |"
            )
        tip = r.tip_x_stats(0.5)
        print(
            f"tip x over the last half: p2p {tip['peak_to_peak_m'] * 1e3:.3f} mm; friction work "
            f"{r.friction_work_j[-1]:.4e} J, tension work {r.tension_work_j[-1]:.4e} J, "
            f"energy-balance residual max {np.max(np.abs(r.energy_balance_j)):.3e} J",
            flush=True,
        )


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m validation.bench dynamics", description=__doc__.splitlines()[0])
    p.add_argument("--robot", help="robot TOML (default: the prototype)")
    p.add_argument("--part", choices=("speed", "profile", "modes", "table3", "all"), default="speed")
    p.add_argument("--methods", nargs="+", default=SPEED_METHODS)
    p.add_argument("--method", default="Radau", help="for profile / table3 / the FFT run")
    p.add_argument("--case", default="zero-actuation", help="for profile")
    p.add_argument("--t-end", type=float, default=2.56)
    p.add_argument("--rtol", type=float, default=1e-3)
    p.add_argument("--mu", type=float, default=PAPER_MU_ESTIMATE)
    p.add_argument("--repeats", type=int, default=1)
    p.add_argument("--top", type=int, default=20)
    p.add_argument(
        "--ref-cache",
        default=os.path.join(os.path.expanduser("~"), ".cache", "vpfea"),
        help="directory caching the tight reference runs ('' disables)",
    )
    p.add_argument("--rho-inf", type=float, default=1.0, help="newmark: spectral radius at infinity")
    p.add_argument("--period-tol", type=float, default=1e-3, help="newmark: period error of mode 1 setting the step")
    p.add_argument(
        "--backend",
        choices=BACKENDS,
        default="auto",
        help="where the runs execute (vp_model.backend; the RHS cost table shows both)",
    )
    a = p.parse_args(argv)
    design = load_design(a.robot) if a.robot else prototype()
    t0 = time.perf_counter()
    if a.part in ("speed", "all"):
        rhs_cost(design, a.mu)
        speed(
            design,
            a.methods,
            a.t_end,
            a.rtol,
            a.repeats,
            a.mu,
            a.ref_cache or None,
            {"rho_inf": a.rho_inf, "period_tol": a.period_tol},
            a.backend,
        )
    if a.part in ("profile", "all"):
        profile(design, a.case, a.method, a.t_end, a.rtol, a.mu, a.top, a.backend)
    if a.part in ("modes", "all"):
        modes(design, a.method, a.rtol, a.backend)
    if a.part in ("table3", "all"):
        table3(design, a.t_end, a.method, a.rtol, a.mu, a.backend)
    print(f"\n(total {time.perf_counter() - t0:.1f} s)")
    return 0
