"""The grid points of the actuated dynamics study: what one modal solve or step run computes.

Each function takes the point's parameters (a dict, the cache key's ``params``) and the design,
and returns a JSON-serialisable record; a failure (a static start that does not converge, an
input a model refuses) is data (``converged = False`` with the message), never a silent number.
The grids, tables and verdict are in :mod:`validation.studies.actuated_dynamics`.

Stability of a linearisation (``stable``, ``stability_source``): every model reports it itself.
The VP's :class:`~vp_model.results.ModalResult` carries ``stable`` and ``unstable_modes`` (every
finite eigenvalue omega^2 of its linearisation classified by the rods reference's rule,
:func:`vp_model.dynamics.modes.classify_spectrum`: complex = flutter, negative = divergence; their
frequencies are NaN), read by :func:`vp_stability` (``stability_source`` "model"); the rods
reference's own flag and eigenvalues (:func:`eigen_stability` on them); the beam is linear about
the straight pose.  Until POINT_VERSION 3 the VP's flag was recomputed here from its K and M (the
VP kept real parts only); on the study's grid the two agree at every point.

Timings: modal solves are warm medians (:func:`validation.metrics.warm_timed`); a step run is
timed once after a short warm-up run of the same model and options (:data:`WARMUP_S` simulated
seconds: numba compilation, cache loading and the static start's first touch happen there), so
``wall_time_s`` / ``t_end_s`` compares integrators, not compilers.  A VP step run with friction has
``energy=False``: no energy control applies there, and the coupled rods' energies cost 2.1-3.8 s.
"""

from __future__ import annotations

import math
import time

import numpy as np

from validation.registry import get_model

#: version of a point's record (part of its cache key: the studies are not in the code fingerprint, so a
#: change of what a point computes bumps it); 2 = mode shapes stored; 3 = a failed warm-up is not the run's failure;
#: 4 = the VP's stability from its own ModalResult (unstable modes' frequencies NaN); 5 = the VP's default lumping;
#: 6 = the VP's step runs with friction without energies
POINT_VERSION = 6
LUMPING = "tributary"  #: the VP's lumping (a preset of vp_model.lumping.LUMPINGS): the default, converging
#: |Im omega^2| / |omega^2| above which an eigenvalue counts as complex (flutter; :func:`eigen_stability`)
COMPLEX_TOL = 1e-6
#: warm modal solves after the warm-up (fewer once TIMING_BUDGET_S were spent); a point's ``repeats`` wins (quick: 1)
TIMING_REPEATS, QUICK_TIMING_REPEATS = 3, 1
TIMING_BUDGET_S = 0.5
#: simulated seconds of the untimed warm-up run before a timed step run
WARMUP_S = 0.01
#: stored trajectories are decimated to at most this many samples (the metrics use every sample)
MAX_STORED_SAMPLES = 1400
#: disk whose x displacement the step metrics measure (1-based; 8 = the tip)
TIP_DISK = 8


def load_for(rod: str, tension_n: float, gravity: float):
    from vp_model.loadcase import LoadCase

    return LoadCase({rod: float(tension_n)} if tension_n else {}, gravity_m_s2=float(gravity))


def _timing(r, t, times, first) -> dict:
    import multiprocessing

    from validation.metrics import machine_description

    return {
        "wall_time_s": t,
        "first_call_s": first,
        "repeats": len(times),
        "timing": "warm",
        "machine": machine_description(),
        "timed_in": "worker process" if multiprocessing.parent_process() is not None else "main process",
    }


def eigen_stability(omega2) -> dict:
    """Stability of the eigenvalues omega^2 (rad^2/s^2, complex allowed) of K phi = omega^2 M phi."""
    lam = np.asarray(omega2, dtype=complex).ravel()
    lam = lam[np.isfinite(lam)]
    if not lam.size:
        return {"stable": None, "n_unstable": None, "max_growth_rate_per_s": None, "unstable_frequencies_hz": []}
    scale = max(float(np.max(np.abs(lam))), 1e-300)
    cplx = np.abs(lam.imag) > COMPLEX_TOL * np.maximum(np.abs(lam), 1e-12 * scale)
    neg = (lam.real < -1e-12 * scale) & ~cplx
    bad = cplx | neg
    s = np.sqrt(lam[bad])
    n_pairs = int(np.count_nonzero(cplx)) // 2 + int(np.count_nonzero(cplx)) % 2
    return {
        "stable": not bool(np.any(bad)),
        "n_unstable": n_pairs + int(np.count_nonzero(neg)),
        "n_complex": int(np.count_nonzero(cplx)),
        "n_negative": int(np.count_nonzero(neg)),
        "max_growth_rate_per_s": float(np.max(np.abs(s.imag))) if s.size else 0.0,
        "unstable_frequencies_hz": sorted({round(float(abs(z.real)) / (2 * np.pi), 4) for z in s}),
    }


def vp_stability(r) -> dict:
    """The stability columns of a VP :class:`~vp_model.results.ModalResult` from its own ``stable`` and
    ``unstable_modes`` (the keys of :func:`eigen_stability`; a complex pair counts once)."""
    u = list(r.unstable_modes)
    n_c = sum(m["kind"].startswith("flutter") for m in u)
    n_n = sum(m["kind"].startswith("divergence") for m in u)
    n_d = len(u) - n_c - n_n  # negative damping (friction inside its saturation band)
    s = [np.sqrt(complex(*m["eigenvalue_rad2_s2"])) for m in u]
    return {
        "stable": bool(r.stable),
        "n_unstable": n_c // 2 + n_c % 2 + n_n + n_d,
        "n_complex": n_c,
        "n_negative": n_n,
        "n_negatively_damped": n_d,
        "max_growth_rate_per_s": max((float(m["growth_rate_per_s"]) for m in u), default=0.0),
        "unstable_frequencies_hz": sorted({round(float(abs(z.real)) / (2 * np.pi), 4) for z in s}),
        "stability_source": "model",
        "stiffness_asymmetry": r.details.get("stiffness_asymmetry"),
    }


def modes_point(p: dict, design) -> dict:
    """Natural frequencies (Hz) of one model about the equilibrium under (rod, tension, gravity)."""
    from vp_model.results import ConvergenceError, InputError

    from validation.metrics import warm_timed

    load = load_for(p["rod"], p["tension_n"], p["gravity"])
    n, model, reps = int(p["n_modes"]), p["model"], p.get("repeats", TIMING_REPEATS)
    try:
        if model == "vp":
            vp = get_model("vp")
            kw = {"contact": p["contact"], "subsegments": p["subsegments"], "lumping": LUMPING}
            if p["contact"] == "coupled":
                kw["holes"] = p["holes"]
            r, *tm = warm_timed(lambda: vp.solve_modes(design, load, n, **kw), reps, TIMING_BUDGET_S)
            stab = vp_stability(r)
        elif model == "rods":
            rods = get_model("rods")
            kw = {"holes": p["holes"], "dyn_elements_per_spacing": p["elements"]}
            r, *tm = warm_timed(lambda: rods.solve_modes(design, load, n, **kw), 1, TIMING_BUDGET_S)
            d = r.details
            stab = eigen_stability(d["eigenvalues_rad2_s2"]) if d.get("eigenvalues_rad2_s2") is not None else {}
            if d.get("stable") is not None:
                stab["stable"] = bool(d["stable"])
            stab["stability_source"] = "rods reference (its own eigenvalues)"
        elif model == "beam":
            beam = get_model("beam")
            r, *tm = warm_timed(lambda: beam.solve_modes(design, load, n), reps, TIMING_BUDGET_S)
            stab = {"stable": True, "stability_source": "beam: linear model about the straight pose (K, M symmetric)"}
        else:
            raise ValueError(f"unknown model {model!r}")
    except (ConvergenceError, InputError, RuntimeError, NotImplementedError, ValueError) as exc:
        return {"converged": False, "message": f"{type(exc).__name__}: {exc}"}
    return {
        "converged": True,
        "frequencies_hz": np.asarray(r.frequencies_hz, float)[:n].tolist(),
        "labels": list(r.labels[:n]),
        "mode_shapes": np.round(np.asarray(r.mode_shapes, float)[:n], 6).tolist(),
        "dofs": int(r.dofs),
        "solver_wall_time_s": float(r.wall_time_s),
        **_timing(r, *tm),
        **stab,
        "message": "",
    }


def _decimate(n: int) -> int:
    return max(1, int(math.ceil(n / MAX_STORED_SAMPLES)))


def step_point(p: dict, design) -> dict:
    """A step run of the paper's case ``p["case"]`` from the zero-tension equilibrium: its
    step metrics (disk-8 x, mm), steady state against its own statics, decimated trajectories."""
    from vp_model.contact import Friction
    from vp_model.results import ConvergenceError, InputError

    from validation.cases import DYNAMIC_CASES
    from validation.step_response import steady_positions, step_response

    load = DYNAMIC_CASES[p["case"]].load
    model = p["model"]
    try:
        if model == "vp":
            spec = get_model("vp")
            kw = {"contact": p["contact"], "subsegments": p["subsegments"], "friction": Friction(mu=p["mu"])}
            kw["lumping"] = LUMPING
            if p["contact"] == "coupled":
                kw["holes"] = p["holes"]
            stat_kw = dict(kw)
            if p["mu"] > 0:  # the energies would only be reported (no energy control with friction)
                kw["energy"] = False
        else:
            spec = get_model("rods")
            kw = {"holes": p["holes"], "dyn_elements_per_spacing": p["elements"], "mu": p["mu"]}
            stat_kw = {"holes": p["holes"], "mu": p["mu"]}

        def run(t_end):
            return spec.simulate(design, load, t_end, start="equilibrium", **kw)

        t0 = time.perf_counter()
        try:
            run(WARMUP_S)
            warm = ""
        except Exception as exc:  # noqa: BLE001 -- the warm-up only compiles; its failure is recorded
            warm = f"{type(exc).__name__}: {exc}"
        first = time.perf_counter() - t0
        t0 = time.perf_counter()
        r = run(float(p["t_end"]))
        wall = time.perf_counter() - t0
    except (ConvergenceError, InputError, RuntimeError, NotImplementedError, ValueError, TypeError) as exc:
        return {"converged": False, "message": f"{type(exc).__name__}: {exc}"}
    if not r.success:
        return {"converged": False, "message": f"integration failed: {r.message}", "wall_time_s": wall}
    t = np.asarray(r.t, float)
    P = np.asarray(r.disk_positions_m, float)
    x_mm = P[:, TIP_DISK - 1, 0] * 1e3
    damped = p["mu"] > 0
    try:
        m = step_response(t, x_mm, t0=0.0, unit="mm", damped=damped)
    except InputError as exc:
        return {"converged": False, "message": f"step metrics: {exc}", "wall_time_s": wall}
    steady = steady_positions(t, P, 1.0 / m.dominant_frequency_hz)
    static = _static_compare(spec, design, load, stat_kw, steady)
    k = _decimate(t.size)
    rec = {
        "converged": True,
        "metrics": m.to_dict(),
        "t_end_s": float(t[-1]),
        "wall_time_s": wall,
        "first_call_s": first,
        "solver_wall_time_s": float(r.wall_time_s),
        "runtime_per_simulated_s": wall / float(t[-1]),
        "timing": f"one run after a {WARMUP_S:g} s warm-up run"
        + (f" (the warm-up failed, so compilation may be timed: {warm})" if warm else "")
        + ("; energies off (friction)" if kw.get("energy") is False else ""),
        "dofs": int(getattr(r, "dofs", 0) or getattr(r, "states", 0)),
        "method": str(r.method),
        "steady_state_m": steady.tolist(),
        **static,
        "t_s": t[::k].tolist(),
        "tip_m": P[::k, -1, :].tolist(),
        "disk_x_m": P[::k, :, 0].tolist(),
        "message": str(r.message),
    }
    eb = getattr(r, "energy_balance_j", None)
    if eb is not None and np.all(np.isfinite(eb)):
        rec["energy_balance_max_j"] = float(np.max(np.abs(eb)))
    return rec


def _static_compare(spec, design, load, kw, steady) -> dict:
    """The dynamic steady state against the same model's static solution (Sec. 6.4, Table 3):
    the paper's % per disk (|p_dyn - p_st| / |p_st|, the disk's distance from the base)."""
    try:
        st = spec.solve_static(design, load, **kw)
    except Exception as exc:  # noqa: BLE001 -- a failed comparison is reported, the run is kept
        return {"static_message": f"{type(exc).__name__}: {exc}"}
    if not st.converged:
        return {"static_message": f"static solve did not converge: {st.message}"}
    ps = np.asarray(st.disk_positions_m, float)
    e = np.linalg.norm(steady - ps, axis=1)
    if not np.all(np.isfinite(e)):
        return {"static_message": "steady state undefined (record shorter than one period)"}
    return {
        "static_tip_m": ps[-1].tolist(),
        "steady_vs_static_pct": (e / np.linalg.norm(ps, axis=1) * 100).tolist(),
        "steady_vs_static_tip_mm": float(e[-1] * 1e3),
        "static_message": "",
    }


# --- records to rows -----------------------------------------------------------------------

#: the reference's name in the tables
REFERENCE = "rods, free holes (reference)"


def label(p: dict) -> str:
    """A model variant's name in the tables and figures."""
    if p["model"] == "rods":
        return REFERENCE if p["holes"] == "free" else f"rods, {p['holes']} holes"
    if p["model"] == "beam":
        return "beam (straight pose)"
    return f"VP {p['contact']} contact, n={p['subsegments']}"


#: modes compared: the first two, four for the out-of-plane rod 2-1
N_MODES = {"2-1": 4}
N_MODES_DEFAULT = 2


def n_compared(rod: str) -> int:
    return N_MODES.get(rod, N_MODES_DEFAULT)


def pct(a, b):
    """(a - b) / b in %; None without both (an unstable mode's frequency is NaN: no error)."""
    ok = a is not None and b not in (None, 0) and math.isfinite(a) and math.isfinite(b)
    return (a - b) / b * 100.0 if ok else None


def frequency_rows(pts: list[dict], recs: list[dict], rods: tuple, tensions: tuple) -> list[dict]:
    """One row per (rod, tension, model variant); errors against the free-hole reference (and,
    for VP rows, the tied-hole reference) of the same rod and tension, mode by mode."""
    by = {}
    for p, r in zip(pts, recs):
        by[(p["rod"], p["tension_n"], label(p))] = (p, r)
    rows = []
    for rod in rods:
        n = n_compared(rod)
        for t in tensions:
            key = rod if t else "-"
            ref = by.get((key, t, REFERENCE), (None, {}))[1]
            tied = by.get((key, t, "rods, tied holes"), (None, {}))[1]
            for (k, tt, lab), (p, r) in by.items():
                if k != key or tt != t or (p["model"] == "beam" and t != 0):
                    continue
                rows.append(_freq_row(rod, t, lab, p, r, ref, tied, n))
    return rows


def matched(rec: dict, ref: dict, n: int) -> tuple[list, list]:
    """For each of the first ``n`` modes of ``rec``: the frequency (Hz) of the ``ref`` mode of the
    most similar shape and its MAC (|a . b|^2 / (|a|^2 |b|^2) of the disk-centre translations),
    assigned one to one over every mode ``ref`` computed (the Hungarian algorithm on the MACs).
    A shape, not an index: under tension the models order their modes differently, and the
    references have torsion modes the VP has none of.  Records without shapes: by index."""
    f, fr = list(rec.get("frequencies_hz", []))[:n], list(ref.get("frequencies_hz", []))
    A, B = np.asarray(rec.get("mode_shapes", []), float), np.asarray(ref.get("mode_shapes", []), float)
    if A.ndim != 3 or B.ndim != 3 or A.shape[1:] != B.shape[1:]:
        return fr[: len(f)], [None] * min(len(f), len(fr))
    from scipy.optimize import linear_sum_assignment

    A, B = A[: len(f)].reshape(len(f), -1), B.reshape(B.shape[0], -1)
    mac = (A @ B.T) ** 2 / np.maximum(np.outer((A * A).sum(1), (B * B).sum(1)), 1e-300)
    i, j = linear_sum_assignment(-mac)
    out_f, out_m = [None] * len(f), [None] * len(f)
    for a, b in zip(i, j):
        out_f[a], out_m[a] = fr[b], float(mac[a, b])
    return out_f, out_m


def _freq_row(rod, t, lab, p, r, ref, tied, n) -> dict:
    ok = bool(r.get("converged"))
    f = list(r.get("frequencies_hz", []))[:n] if ok else []
    row = {
        "rod": rod,
        "tension_n": t,
        "model": lab,
        "contact": p.get("contact", ""),
        "subsegments": p.get("subsegments"),
        "lumping": LUMPING if p["model"] == "vp" else None,
        "holes": p.get("holes", ""),
        "converged": ok,
    }
    for i in range(n):
        row[f"f{i + 1}_hz"] = f[i] if i < len(f) else None
    fr, mac = matched(r, ref, n) if ok and ref.get("converged") else ([], [])
    errs = [pct(f[i], fr[i]) for i in range(len(fr))]
    for i in range(n):
        row[f"f{i + 1}_ref_hz"] = fr[i] if i < len(fr) else None
        row[f"f{i + 1}_error_pct"] = errs[i] if i < len(errs) else None
    good = [e for e in errs if e is not None]
    row["max_abs_error_pct"] = max(abs(e) for e in good) if len(good) == n else None
    row["f12_max_abs_error_pct"] = max(abs(e) for e in good[:2]) if len(good) >= 2 and None not in errs[:2] else None
    row["min_mac"] = min((m for m in mac if m is not None), default=None)
    ft = matched(r, tied, n)[0] if ok and tied.get("converged") else []
    et = [pct(f[i], ft[i]) for i in range(len(ft))]  # None where either is missing or NaN (an unstable mode)
    row["max_abs_error_vs_tied_pct"] = (
        max(map(abs, et)) if len(et) == n and None not in et and p["model"] == "vp" else None
    )
    row["mode_labels"] = "/".join(r.get("labels", [])[:n])
    row["stable"] = r.get("stable") if ok else None
    row["stability_agrees"] = (r.get("stable") == ref.get("stable")) if ok and ref.get("converged") else None
    row["n_unstable"] = r.get("n_unstable")
    row["max_growth_rate_per_s"] = r.get("max_growth_rate_per_s")
    row["stability_source"] = r.get("stability_source", "")
    for k in ("wall_time_s", "first_call_s", "dofs"):
        row[k] = r.get(k)
    row["message"] = r.get("message", r.get("error", ""))
    return row


def step_rows(pts: list[dict], recs: list[dict]) -> tuple[list[dict], dict]:
    """One row per step run with its metrics and errors against the reference run of the same
    case and mu; and the trajectories (label|case|mu -> t, tip, disk x)."""
    refs = {(p["case"], p["mu"]): r for p, r in zip(pts, recs) if label(p) == REFERENCE and r.get("converged")}
    rows, traj = [], {}
    for p, r in zip(pts, recs):
        lab = label(p)
        ok = bool(r.get("converged"))
        m = r.get("metrics", {}) if ok else {}
        ref = refs.get((p["case"], p["mu"]))
        rm = ref["metrics"] if ref else {}
        row = {
            "case": p["case"],
            "mu": p["mu"],
            "model": lab,
            "contact": p.get("contact", ""),
            "subsegments": p.get("subsegments"),
            "lumping": LUMPING if p["model"] == "vp" else None,
            "converged": ok,
            "x_initial_mm": m.get("x_initial"),
            "final_value_mm": m.get("final_value"),
            "final_value_method": m.get("final_value_method"),
            "overshoot_pct": m.get("overshoot_pct"),
            "peak_time_s": m.get("peak_time_s"),
            "dominant_frequency_hz": m.get("dominant_frequency_hz"),
            "decay_rate_per_s": m.get("decay_rate_per_s"),
            "settling_time_s": m.get("settling_time_s"),
            "settled": m.get("settled"),
            "settling_note": m.get("settling_note"),
            "final_error_pct": None,
            "overshoot_error_pp": None,
            "frequency_error_pct": None,
            "step_error_pct": None,
            "trajectory_rms_error_pct": None,
            "steady_vs_static_tip_mm": r.get("steady_vs_static_tip_mm"),
            "steady_vs_static_max_pct": max(r["steady_vs_static_pct"]) if r.get("steady_vs_static_pct") else None,
            "t_end_s": r.get("t_end_s"),
            "wall_time_s": r.get("wall_time_s"),
            "runtime_per_simulated_s": r.get("runtime_per_simulated_s"),
            "first_call_s": r.get("first_call_s"),
            "timing": r.get("timing"),
            "dofs": r.get("dofs"),
            "message": r.get("message", r.get("error", "")),
        }
        if ok and ref:
            row["final_error_pct"] = (m["final_value"] - rm["final_value"]) / abs(rm["step_size"]) * 100
            row["overshoot_error_pp"] = m["overshoot_pct"] - rm["overshoot_pct"]
            row["frequency_error_pct"] = pct(m["dominant_frequency_hz"], rm["dominant_frequency_hz"])
            period = 1.0 / rm["dominant_frequency_hz"]
            row["step_error_pct"] = trajectory_error_pct(r, ref, rm["step_size"], period)
            row["trajectory_rms_error_pct"] = trajectory_error_pct(r, ref, rm["step_size"])
        rows.append(row)
        if ok:
            traj[f"{lab}|{p['case']}|{p['mu']}"] = {k: r[k] for k in ("t_s", "tip_m", "disk_x_m")}
    return rows, traj


def trajectory_error_pct(rec: dict, ref: dict, step_mm: float, window_s: float | None = None) -> float:
    """RMS of disk-8 x (model - reference) over the first ``window_s`` seconds (the step response
    proper: rise and first overshoot; ``None``: the whole common record, where a frequency error
    adds a growing phase drift), in % of the reference's step."""
    t, tr = np.asarray(rec["t_s"]), np.asarray(ref["t_s"])
    x = np.asarray(rec["tip_m"])[:, 0] * 1e3
    xr = np.asarray(ref["tip_m"])[:, 0] * 1e3
    m = tr <= min(t[-1], tr[-1], math.inf if window_s is None else window_s)
    d = np.interp(tr[m], t, x) - xr[m]
    return float(np.sqrt(np.mean(d**2)) / abs(step_mm) * 100)
