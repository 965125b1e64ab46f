"""``vpfea select`` with dynamic tolerances: the measures on synthetic records, the ranking, the
refusals, and (with the rods reference's dynamics) the cached grid through the command line."""

from __future__ import annotations

import json
import math
from types import SimpleNamespace

import numpy as np
import pytest

from validation.cli import main
from validation.execution.runner import GridRunner
from validation.studies import selection as sel

T_END, DT = 1.28, 1e-3


def _rec(
    f_hz=10.0, final_m=0.02, overshoot=None, labels=("bending-x", "bending-y"), freqs=None, modes_s=0.1, sim_s=1.0
):
    """A record as :func:`selection.dynamic_point` writes it: an undamped tip stepping by ``final_m``
    in x, u(t) = final (1 - cos(2 pi f t)) (100 % overshoot; ``overshoot`` (%) overrides the metric)."""
    from validation.step_response import step_response

    t = np.arange(0.0, T_END + 0.5 * DT, DT)
    tip0 = np.array([0.0, 0.0, 0.24])
    x = tip0[0] + final_m * (1 - np.cos(2 * np.pi * f_hz * t))
    step = step_response(t, x, unit="m", damped=False).to_dict()
    if overshoot is not None:
        step["overshoot_pct"] = overshoot
    return {
        "frequencies_hz": list(freqs or (f_hz, f_hz * 1.01)),
        "labels": list(labels),
        "unstable": False,
        "static_converged": True,
        "static_tip_m": tip0 + [final_m, 0, 0],
        "static_time_s": 0.01,
        "modes_time_s": modes_s,
        "sim_success": True,
        "sim_message": "",
        "sim_wall_time_s": sim_s,
        "sim_t_end_s": T_END,
        "step": step,
        "dofs": 16,
        "sim_dofs": 16,
    }


def test_the_step_metrics_of_a_synthetic_record():
    """u(t) = 0.02 (1 - cos 2 pi 10 t): final value 0.02 (the centre of oscillation), overshoot 100 %."""
    m = _rec(f_hz=10.0, final_m=0.02)["step"]
    assert m["dominant_frequency_hz"] == pytest.approx(10.0, rel=1e-6)
    assert m["final_value"] == pytest.approx(0.02, rel=1e-6) and m["step_size"] == pytest.approx(0.02, rel=1e-6)
    assert m["overshoot_pct"] == pytest.approx(100.0, abs=0.01)


def test_dynamic_errors_measure_frequency_step_and_tip(prototype):
    ref = _rec(f_hz=10.0, final_m=0.02, labels=("bending-y", "bending-x"), freqs=(10.0, 11.0))
    # candidate: its bending-y mode is 2 % high (its first mode is bending-x at 8 Hz: not compared);
    # its step 3 % long, its overshoot 90 % (10 percentage points below the reference's 100 %)
    c = _rec(f_hz=10.2, final_m=0.0206, overshoot=90.0, labels=("bending-x", "bending-y"), freqs=(8.0, 10.2))
    e = sel.dynamic_errors(c, ref, prototype)
    assert e["freq"] == pytest.approx(2.0, rel=1e-9)
    assert e["final_value_pct"] == pytest.approx(3.0, abs=0.01)  # 0.0206 vs 0.02 in % of 0.02
    assert e["overshoot_pp"] == pytest.approx(10.0, abs=0.01)  # 90 % vs 100 %
    assert e["step"] == pytest.approx(e["overshoot_pp"])
    deflection = np.linalg.norm(np.asarray(ref["static_tip_m"]) - [0, 0, prototype.length_m])
    assert e["tip"] == pytest.approx(0.0006 / deflection * 100, rel=1e-9)
    bad = dict(c, unstable=True, sim_success=False, sim_message="Newton failed", step=None)
    e = sel.dynamic_errors(bad, ref, prototype)
    assert e["freq"] == math.inf and e["step"] == math.inf and len(e["flags"]) == 2
    assert "unstable" in e["flags"][0] and "Newton failed" in e["flags"][1]
    crashed = {"modes_error": "SingularMassError: M singular", "static_converged": False}
    e = sel.dynamic_errors(crashed, ref, prototype)
    assert e["freq"] == e["step"] == e["tip"] == math.inf and e["flags"] == ["modes: SingularMassError: M singular"]


def _scene():
    ref = _rec(f_hz=10.0, final_m=0.02)
    recs = {
        "good, slow": _rec(f_hz=10.05, final_m=0.0201, modes_s=0.2, sim_s=2.0),  # f 0.5 %, step 0.5 %
        "fast, off": _rec(f_hz=10.3, final_m=0.0208, overshoot=93.0, modes_s=0.01, sim_s=0.1),  # 3 %, 7 pp
        "unstable, fastest": dict(_rec(f_hz=10.0), unstable=True, modes_s=0.001, sim_s=0.01),
    }
    return ref, recs


@pytest.mark.parametrize(
    "tols,choice",
    [
        ({"freq": 1.0}, "good, slow"),
        ({"freq": 5.0}, "fast, off"),
        ({"step": 5.0}, "good, slow"),
        ({"freq": 5.0, "step": 8.0}, "fast, off"),
        ({"freq": 5.0, "step": 6.0}, "good, slow"),
        ({"freq": 0.1}, None),
    ],
)
def test_select_dynamic_is_the_cheapest_that_meets_every_tolerance(prototype, tols, choice):
    ref, recs = _scene()
    s = sel.select_dynamic(ref, recs, prototype, "rod11-10N", tols)
    got = s["choice"]["level"] if s["choice"] else None
    assert got == choice, [(c["level"], c["freq_error_pct"], c["step_error_pct"]) for c in s["candidates"]]
    unstable = next(c for c in s["candidates"] if c["level"].startswith("unstable"))
    assert unstable["freq_error_pct"] == math.inf and "unstable" in unstable["flags"][0]
    assert s["reference_f1_hz"] == 10.0 and (choice is not None or "no VP variant meets" in s["message"])
    # the cost is the costliest measure asked for: the step response's time per simulated second
    good = next(c for c in s["candidates"] if c["level"] == "good, slow")
    assert good["cost_s"] == pytest.approx(2.0 / T_END if "step" in tols else 0.2)


def test_select_dynamic_refuses_bad_tolerances_and_a_failed_reference(prototype):
    ref, recs = _scene()
    with pytest.raises(ValueError, match="tolerances must be some of"):
        sel.select_dynamic(ref, recs, prototype, "rod11-10N", {"f1": 1.0})
    with pytest.raises(ValueError, match="must be > 0"):
        sel.select_dynamic(ref, recs, prototype, "rod11-10N", {"freq": 0.0})
    with pytest.raises(RuntimeError, match="rods reference failed"):
        sel.select_dynamic(dict(ref, step=None, step_error="x"), recs, prototype, "rod11-10N", {"step": 1})
    # a reference without a transient still answers a frequency-only scene
    s = sel.select_dynamic(dict(ref, step=None, step_error="x"), recs, prototype, "rod11-10N", {"freq": 1})
    assert s["choice"]["level"] == "good, slow"


@pytest.mark.parametrize(
    "details,unstable,neg",
    [
        ({"eigenvalues_rad2_s2": [[3281.1, 0.0], [3321.6, 0.0]], "stable": True}, False, []),
        ({"eigenvalues_rad2_s2": [[3281.1, 0.0], [3300.0, 40.0], [3300.0, -40.0]]}, True, []),  # flutter
        ({"omega2_rad2_s2": [-12.5, 3300.0]}, True, [-12.5]),
        ({"omega2_rad2_s2": [-1e-12, 3300.0]}, False, []),  # round-off of a zero mode
        ({"eigenvalues_rad2_s2": [[3281.1, 0.0]], "stable": False}, True, []),
    ],
)
def test_modal_instability(details, unstable, neg):
    assert sel.modal_instability(SimpleNamespace(details=details)) == (unstable, neg)


@pytest.mark.parametrize(
    "argv,words",
    [
        (["--case", "rod11-10N"], ("--tol", "--freq-tol")),
        (["--case", "rod11-30N", "--freq-tol", "1"], ("--case", "not a dynamic case")),
        (["--map", "nope.json", "--freq-tol", "1"], ("--map",)),
        (["--output", "f1", "--tol", "1", "--freq-tol", "1"], ("--freq-tol",)),
        (["--freq-tol", "-1"], ("--freq-tol",)),
    ],
)
def test_select_refuses_bad_dynamic_requests(capsys, tmp_path, argv, words):
    with pytest.raises(SystemExit) as exc:
        main(["select", "--cache", str(tmp_path)] + argv)
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert exc.value.code == 2 and all(w in err for w in words), err


def _has_simulate() -> bool:
    try:
        from fea_reference.rods import simulate  # noqa: F401
    except ImportError:
        return False
    return True


@pytest.mark.skipif(not _has_simulate(), reason="fea_reference.rods.simulate not available yet")
def test_select_dynamic_cli_runs_the_grid_once(tmp_path, capsys, monkeypatch):
    """A short record and a coarse reference: the VP's paper and coupled contact at one
    subsegment against the rods, computed once, then served from the cache."""
    monkeypatch.setattr(sel, "STEP_RECORD_S", {True: 0.3, False: 0.3})
    monkeypatch.setattr(sel, "REFERENCE_OPTIONS", {"dyn_elements_per_spacing": 2})
    monkeypatch.setattr(
        sel, "DYNAMIC_VARIANTS", ({"contact": "paper", "subsegments": 1}, {"contact": "coupled", "subsegments": 1})
    )
    argv = ["select", "--case", "rod11-10N", "--freq-tol", "5", "--step-tol", "50", "--cache", str(tmp_path), "--json"]
    # one code fingerprint for both runs (a source file edited meanwhile must not make this a miss)
    monkeypatch.setattr("validation.execution.cache.code_fingerprint", lambda *a, **k: "test-fingerprint")
    stored = []  # the grid points computed and written to the cache (the runner's statistics, not a clock)
    store = GridRunner._store
    monkeypatch.setattr(
        GridRunner, "_store", lambda self, study, p, res: stored.append(p) or store(self, study, p, res)
    )
    rc = main(argv)
    d = json.loads(capsys.readouterr().out)
    assert [c["level"] for c in d["candidates"]] == ["VP paper contact, n=1", "VP coupled contact, n=1"]
    assert d["reference_f1_hz"] == pytest.approx(9.1, rel=0.03) and d["record_s"] == pytest.approx(0.3)
    for c in d["candidates"]:
        assert 0 <= c["freq_error_pct"] < 10 and 0 <= c["step_error_pct"] < 100 and c["cost_s"] > 0
    assert (rc == 0) == (d["choice"] is not None)
    assert sorted(p["kind"] for p in stored) == ["rods", "vp", "vp"]  # the reference and both variants
    stored.clear()

    def refuse(*a, **k):
        raise AssertionError("a grid point was computed again")

    monkeypatch.setattr(sel, "dynamic_point", refuse)
    assert main(argv) == rc
    again = json.loads(capsys.readouterr().out)
    assert again["candidates"] == d["candidates"] and stored == []
