"""Issue 24: honest reproduction rows, justified tolerances, a steady state that is one, a
discrepancy budget whose remainder is unexplained.

The reproduction rows are built here from synthetic study results (no solve), so each verdict
can be driven to a known answer: a row that misses says so, one inside its tolerance is
reproduced, one whose own number is too uncertain is inconclusive, a solve that did not converge
gives no number, and no "ours" moves when the published numbers do.
"""

import dataclasses
import math
from types import SimpleNamespace

import numpy as np
import pytest

from vp_model import prototype

from validation.cases import PUBLISHED, TABLE3, printed_resolution, published
from validation.studies import reproduction_verdicts as rv
from validation.studies.reproduction import dynamic_summary
from validation.studies.reproduction_verdicts import judge, published_rows

DESIGN = prototype()
Z = np.cumsum(DESIGN.disk_spacings_m)


def _shape(sag_m: float) -> np.ndarray:
    """Disk centres (m) of a robot sagging along -x by ``sag_m`` at the tip (parabolic)."""
    p = np.zeros((8, 3))
    p[:, 2] = Z
    p[:, 0] = -sag_m * (Z / Z[-1]) ** 2
    return p


def _offset(st: np.ndarray, pct, unc_pct=0.0) -> dict:
    """A dynamic record summary whose steady state differs from ``st`` by ``pct`` % (the paper's
    measure, per disk) along y, with an uncertainty of ``unc_pct`` % per disk."""
    pct, dist = np.broadcast_to(np.asarray(pct, float), (8,)), np.linalg.norm(st, axis=1)
    ss = st.copy()
    ss[:, 1] += pct / 100 * dist
    return {
        "success": True,
        "steady_m": ss,
        "steady_uncertainty_m": np.broadcast_to(unc_pct / 100 * dist, (8,)).copy(),
        "steady_rule": "synthetic",
    }


def _inputs(**over) -> dict:
    it = range(1, 10)
    table2 = [
        {
            "iteration": k,
            "fitted_T11_pct": 30.0 / 5**k,
            "predicted_T11_pct": 10.0 / 7**k,
            "fitted_T22_pct": 25.0 / 9**k,
            "predicted_T22_pct": 110.0 / 2**k,
        }
        for k in it
    ]
    mu_fit = [
        {"fitted_to": "T11", "mu": 1.66, "iterations_below_1pct_T11": 3, "iterations_below_1pct_T22": 5},
        {"fitted_to": "T22", "mu": 0.218, "iterations_below_1pct_T11": 2, "iterations_below_1pct_T22": 3},
    ]
    fric = SimpleNamespace(
        data=SimpleNamespace(mu={"T11": 1.66, "T22": 0.218}, mu_suite=0.218),
        tables={"table2": table2, "mu_fit": mu_fit},
    )
    zero = _shape(4.669e-3)
    raw = [{"family": "vp", "level": 1, "dofs_modes": 16}] + [
        {"family": "beam-sliding", "level": n, "h_m": 0.03 / n, "disk_positions_m": _shape(4.394e-3)} for n in (1, 2)
    ]
    conv = SimpleNamespace(
        data=SimpleNamespace(limits={"beam-sliding": {"f1_hz": 9.199, "tip_sag_mm": 4.394}}, raw=raw),
        tables={"fits": [{"family": "beam-sliding", "quantity": "f1_hz", "finest": 9.199, "limit": 9.199}]},
    )
    wf = [
        {"assumption": "published VP answer", "f1_hz": 7.81, "note": ""},
        {"assumption": "VP as the paper built it, linearised f1 on the 2.56 s FFT grid", "f1_hz": 8.203, "note": ""},
        {"assumption": "eigenvalue instead of the 2.56 s FFT", "f1_hz": 8.222, "note": ""},
    ]
    stab = SimpleNamespace(
        tables={
            "tension_sweep": [{"tension_n": 30.0, "converged": True}],
            "straight_starts": [
                {"beta0_per_m": b, "converged": True, "tip_change_mm": 0.0} for b in (0.0, 1e-12, 1e-6, -0.001)
            ],
        }
    )
    st22, st11 = _shape(-50e-3), _shape(26e-3)
    statics = {
        "zero-actuation": {"converged": True, "disk_positions_m": zero},
        "rod22-10N": {"converged": True, "disk_positions_m": st22},
        "rod11-10N": {"converged": True, "disk_positions_m": st11},
    }
    dyn = {
        "zero-actuation": {
            "success": True,
            "tip_x_p2p_m": 9.651e-3,
            "tip_x_p2p_sampling_m": 3e-6,
            "tip_x_centre_m": -4.667e-3,
            "tip_x_centre_uncertainty_m": 1e-7,
            **_offset(zero, 0.0),
        },
        "rod22-10N": _offset(st22, TABLE3),  # exactly the paper's Table 3
        "rod11-10N": _offset(st11, [0.0] * 7 + [1.0]),  # misses Sec. 6.4's 0.2939 %
    }
    kw = dict(
        fric=fric, conv=conv, disc=SimpleNamespace(tables={"waterfall": wf}), stab=stab, act=None, statics=statics
    )
    kw.update(dyn=dyn, statics_c={}, dyn_c={}, dyn_reason="")
    kw.update(over)
    return kw


def _rows(**over) -> dict:
    return {r["key"]: r for r in published_rows(DESIGN, **_inputs(**over))}


def test_the_interval_rule():
    assert judge(2.2165, 2.2165, 5e-5) == "reproduced"
    assert judge(2.21654, 2.2165, 5e-5, 0.0) == "reproduced"
    assert judge(2.2167, 2.2165, 5e-5) == "differs"
    assert judge(0.81, 2.2165, 5e-5, 0.3) == "differs"
    assert judge(2.0, 2.2165, 5e-5, 0.3) == "inconclusive"  # our own number does not decide
    assert judge(2.2165, 2.2165, 5e-5, 1e-4) == "inconclusive"


def test_published_precision_is_half_a_unit_in_the_last_printed_digit():
    assert published("table3-disk8").resolution == pytest.approx(5e-5)
    assert published("table3-mm").resolution == pytest.approx(5e-5)  # 5.3 mm: +-0.05 mm
    assert published("fig8-tip-p2p").resolution == pytest.approx(5e-6)  # 9.48 mm: +-0.005 mm
    assert published("table1-E").resolution == pytest.approx(5e7)  # printed 2.100e11
    assert published("sec66-L0").resolution == pytest.approx(5e-4)  # printed 30 mm
    assert published("table2-T22-it9").resolution == pytest.approx(5e-12)  # printed 2.20e-9
    assert printed_resolution(0.0) == 0.0 and printed_resolution(-0.001) == pytest.approx(5e-4)


def test_no_ours_moves_when_the_published_numbers_do(monkeypatch):
    """The circularity check: scale every published value (and Table 3) by 1.37; every row's
    "ours" is the same, so none is computed from a published number (the 5.3 mm row was)."""
    before = _rows()
    moved = tuple(dataclasses.replace(p, value=p.value * 1.37) for p in PUBLISHED)
    monkeypatch.setattr(rv, "PUBLISHED", moved)
    scaled = [v * 1.37 for v in TABLE3]
    monkeypatch.setattr("validation.cases.TABLE3", scaled)
    monkeypatch.setattr(rv, "TABLE3", scaled, raising=False)  # wherever a comparison might read it
    after = _rows()
    assert set(before) == set(after) == {p.key for p in PUBLISHED}
    for k, r in before.items():
        assert after[k]["ours"] == r["ours"], k
        assert after[k]["paper"] == pytest.approx(r["paper"] * 1.37), k


def test_a_row_that_misses_says_so_and_one_that_hits_is_reproduced():
    rows = _rows()
    # rod 2-2: the synthetic run gives exactly Table 3, disk by disk
    for k in range(1, 9):
        r = rows[f"table3-disk{k}"]
        assert r["verdict"] == "reproduced" and r["ours"] == pytest.approx(TABLE3[k - 1], abs=1e-9), r
        assert r["tolerance"] == pytest.approx(5e-5) and "published precision" in r["tolerance_basis"]
    # 5.3 mm is now our own distance: 2.2165 % of the synthetic disk 8's distance (not the paper's)
    d8 = float(np.linalg.norm(_shape(-50e-3)[-1]))
    assert rows["table3-mm"]["ours"] == pytest.approx(2.2165e-2 * d8 * 1e3, rel=1e-9)
    assert rows["table3-mm"]["verdict"] == ("reproduced" if abs(2.2165e-2 * d8 * 1e3 - 5.3) <= 0.05 else "differs")
    # rod 1-1: 1.0 % where the paper has 0.2939 %
    r = rows["sec64-rod11-10N"]
    assert r["ours"] == pytest.approx(1.0) and r["verdict"] == "differs" and "0.706 %" in r["reason"]
    # an uncertain steady state that overlaps the paper's value is not called reproduced
    st22 = _inputs()["statics"]["rod22-10N"]["disk_positions_m"]
    dyn = {**_inputs()["dyn"], "rod22-10N": _offset(st22, np.asarray(TABLE3) * 0.9, unc_pct=0.5)}
    r8 = _rows(dyn=dyn)["table3-disk8"]
    assert r8["verdict"] == "inconclusive" and r8["uncertainty"] == pytest.approx(0.5)
    dyn = {**_inputs()["dyn"], "rod22-10N": _offset(st22, np.asarray(TABLE3) * 0.37, unc_pct=0.3)}
    assert _rows(dyn=dyn)["table3-disk8"]["verdict"] == "differs"  # 0.82 +- 0.3 % is not 2.2165 %


def test_unconverged_solves_and_failed_runs_give_no_number():
    kw = _inputs()
    statics = {**kw["statics"], "rod22-10N": {"converged": False, "message": "Newton stopped: 50 iterations"}}
    rows = _rows(statics=statics)
    for k in [f"table3-disk{i}" for i in range(1, 9)] + ["table3-mm"]:
        assert rows[k]["ours"] is None and rows[k]["verdict"] == "not available"
        assert "did not converge" in rows[k]["reason"] and "50 iterations" in rows[k]["reason"]
    dyn = {**kw["dyn"], "rod11-10N": {"success": False, "message": "Radau: step size too small"}}
    r = _rows(dyn=dyn)["sec64-rod11-10N"]
    assert r["ours"] is None and r["verdict"] == "not available" and "step size too small" in r["reason"]
    z = {**kw["statics"], "zero-actuation": {"converged": False, "message": "diverged"}}
    r = _rows(statics=z)["sec65-vp-vs-fea"]
    assert r["ours"] is None and r["verdict"] == "not available"


def test_without_dynamics_the_dynamic_rows_have_no_number():
    rows = _rows(dyn={}, dyn_reason="skipped in --quick")
    for k in ("fig8-tip-p2p", "fig8-tip-mean", "sec64-rod11-10N", "table3-disk8", "table3-mm"):
        assert rows[k]["ours"] is None and rows[k]["verdict"] == "not available", k
        assert "skipped in --quick" in rows[k]["reason"]


def test_frequency_tolerance_is_half_a_bin_plus_the_printed_digit():
    tol = 0.5 / 2.56 + 0.01
    for f, verdict in ((7.81 + 0.99 * tol, "reproduced"), (7.81 + 1.01 * tol, "differs"), (8.222, "differs")):
        wf = [dict(r) for r in _inputs()["disc"].tables["waterfall"]]
        wf[2]["f1_hz"] = f
        r = _rows(disc=SimpleNamespace(tables={"waterfall": wf}))["sec65-f1-vp"]
        assert r["tolerance"] == pytest.approx(tol) and r["verdict"] == verdict and r["ours"] == f
    assert _rows()["sec65-f1-fea"]["verdict"] == "differs"  # 9.199 Hz against 9.76 +- 0.205 Hz


def test_other_rows_are_measured_not_copied():
    rows = _rows()
    # Table 2: the prediction with mu fitted to the other column, never this column's own fit
    assert rows["table2-T11-it2"]["ours"] == pytest.approx(10.0 / 49) and rows["table2-T11-it2"]["verdict"] == "differs"
    assert "a fit, not a reproduction" in rows["table2-T11-it2"]["reason"]
    # Sec. 6.1: this suite starts at k = 0 (the paper's -0.001 1/m is not needed): a difference
    assert rows["sec61-beta0"]["ours"] == 0.0 and rows["sec61-beta0"]["verdict"] == "differs"
    # Sec. 6.2: six iterations suffice (the most over both fits and cases: 5)
    assert rows["sec62-iterations"]["ours"] == 5 and rows["sec62-iterations"]["verdict"] == "reproduced"
    many = [dict(r, iterations_below_1pct_T22=7) for r in _inputs()["fric"].tables["mu_fit"]]
    fric = SimpleNamespace(data=_inputs()["fric"].data, tables={**_inputs()["fric"].tables, "mu_fit": many})
    assert _rows(fric=fric)["sec62-iterations"]["verdict"] == "differs"
    # Fig. 8: 9.651 mm against 9.48 +- 0.005 mm
    r = rows["fig8-tip-p2p"]
    assert r["ours"] == pytest.approx(9.651) and r["tolerance"] == pytest.approx(0.005) and r["verdict"] == "differs"
    # the design's inputs hold the paper's values within their printed precision
    for p in PUBLISHED:
        if p.kind == "input" and rows[p.key]["ours"] is not None:
            assert rows[p.key]["verdict"] == "input", p.key


# --- the steady state of a dynamic record --------------------------------------------------------


def _record(x_tip, t):
    """A record (n, 8, 3) whose disks all move like ``x_tip`` (scaled), y = 0, z constant."""
    p = np.zeros((t.size, 8, 3))
    p[:, :, 0] = np.outer(x_tip, Z / Z[-1])
    p[:, :, 2] = Z
    return p


def test_steady_state_of_an_undamped_oscillation_is_its_centre_not_the_last_half_mean():
    t = np.arange(0, 2.56, 1e-3)
    f, c, a = 8.3, -4.7e-3, 4.8e-3  # 21.2 periods: the last half holds a fraction of one
    x = c + a * np.cos(2 * np.pi * f * t)
    s = dynamic_summary(t, _record(x, t))
    assert s["tip_x_centre_m"] == pytest.approx(c, abs=2e-3 * a)
    assert abs(x[t.size // 2 :].mean() - c) > 5 * abs(s["tip_x_centre_m"] - c)  # the old rule is worse
    assert s["tip_x_centre_uncertainty_m"] < 2e-3 * a
    assert s["steady_m"][:, 1] == pytest.approx(0.0) and s["steady_m"][:, 2] == pytest.approx(Z)
    assert s["dominant_frequency_hz"] == pytest.approx(f, rel=1e-3)
    assert s["tip_x_p2p_m"] == pytest.approx(2 * a, rel=1e-4) and s["tip_x_p2p_sampling_m"] < 1e-3 * a
    assert "centre of oscillation" in s["steady_rule"] and "constant" in s["steady_rule"]


def test_steady_state_of_a_decaying_record_and_its_uncertainty():
    t = np.arange(0, 2.56, 1e-3)
    c = -50e-3
    x = c + 40e-3 * np.exp(-1.3 * t) * np.cos(2 * np.pi * 8.9 * t)  # unsettled at 2.56 s
    s = dynamic_summary(t, _record(x, t))
    assert s["steady_m"][-1, 0] == pytest.approx(c, abs=1e-5)
    assert abs(x[t.size // 2 :].mean() - c) > 10 * abs(s["steady_m"][-1, 0] - c)
    assert s["steady_uncertainty_m"][-1] < 1e-5 and "decay fit" in s["steady_rule"]
    # a record still drifting at its end: the answer moves with the record, and the
    # uncertainty says so (the whole record against its second half)
    drift = x + 4e-3 * t
    s = dynamic_summary(t, _record(drift, t))
    assert s["steady_uncertainty_m"][-1] > 1e-3
    assert math.isfinite(s["steady_m"][-1, 0])


# --- the discrepancy budget ------------------------------------------------------------------


class _BudgetCtx:
    """A quick context whose grid answers each discrepancy point with a given f1 (Hz)."""

    quick = True

    def __init__(self, f1: dict):
        self.f1 = f1
        self.design = DESIGN

    def grid(self, study, points, fn, desc=None, **kw):
        import json

        return [{"params": p, "f1_hz": self.f1.get(json.dumps(p, sort_keys=True), math.nan)} for p in points]

    def need(self, name):
        assert name == "convergence"
        return SimpleNamespace(data=SimpleNamespace(limits={"vp": {"f1_hz": 9.00}}))


def test_discrepancy_remainder_is_unexplained_and_not_counted_as_a_step():
    import json

    from validation.studies import discrepancy

    def key(**p):
        return json.dumps(p, sort_keys=True)

    f1 = {
        key(kind="vp", mass="table1", inertia="table1", wire="paper"): 8.00,
        key(kind="vp", mass="table1", inertia="geometry", wire="paper"): 8.50,
        # masses from geometry: not computed (NaN), so it explains nothing
        key(kind="beam", rods="sliding", beam="euler"): 9.05,
        key(kind="beam", rods="smeared", beam="euler"): 9.10,
        key(kind="beam", rods="smeared", beam="timoshenko"): 9.08,
    }
    res = discrepancy.run(_BudgetCtx(f1))
    rows = res.tables["waterfall"]
    assert [r["kind"] for r in rows].count("unexplained") == 1 and rows[-1]["kind"] == "unexplained"
    assert rows[-1]["explained"] is False and rows[-1]["change_hz"] == pytest.approx(9.76 - 9.08)
    missing = next(r for r in rows if r["assumption"].startswith("masses from geometry"))
    assert missing["kind"] == "not computed" and not missing["explained"] and math.isnan(missing["change_hz"])
    explained = sum(r["change_hz"] for r in rows if r["explained"])
    assert explained == pytest.approx(9.08 - 7.81)  # the measured steps, not the 1.95 Hz gap
    assert explained + rows[-1]["change_hz"] == pytest.approx(1.95)
    assert rows[1]["kind"].startswith("derived")  # quick: the eigenvalue on the FFT grid, not an FFT
    assert rows[1]["f1_hz"] == pytest.approx(7.8125)  # bin 20 of 1/2.56 s, the nearest to 8.00 Hz
    # each step's change is its own f1 minus the previous measured f1
    prev = 7.81
    for r in rows[1:-1]:
        if r["explained"]:
            assert r["change_hz"] == pytest.approx(r["f1_hz"] - prev)
            prev = r["f1_hz"]
    note = next(n for n in res.notes if "unexplained" in n)
    assert f"{explained:+.3f} Hz" in note and f"{9.76 - 9.08:+.3f} Hz" in note and "not as a step" in note
