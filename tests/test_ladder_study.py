"""The model ladder study (issue 23): the table logic on synthetic rows (error measures, summary,
Pareto front, the selection rule), the chart, and the quick report's ladder tables and figure."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from validation.studies.ladder_cases import BENCHMARK_CASES, Rung, tendon_rungs
from validation.studies.ladder_table import ERROR_FLOOR_PCT, ladder_row, select_rung, summarize, tip_errors

REF = Rung("cosserat-subsegment", "ref", reference=True)
L_M = 0.4


def _rec(tip, t=0.01, dofs=10, converged=True, status=""):
    out = {"converged": converged, "tip_m": list(tip), "wall_time_s": t, "dofs": dofs}
    if status:
        out["status"] = status
    return out


def _ladder(specs, ref_tips, tip_cases=()):
    """Rows of one robot: ``specs`` = [(Rung, {case: record}), ...] against the reference tips."""
    rows = []
    for case, ref_tip in ref_tips.items():
        ref = _rec(ref_tip, t=1.0)
        rows.append(ladder_row("r", REF, case, ref, ref, L_M, case in tip_cases))
        for rung, recs in specs:
            rows.append(ladder_row("r", rung, case, recs[case], ref, L_M, case in tip_cases))
    return rows


def test_tip_errors_are_the_three_measures_of_a_known_offset():
    """A reference tip (0, 0.3, 0.4) m on a 0.5 m robot: 0.5 m from the base, sqrt(0.1) m from the
    straight tip; a tip 1 mm off along x is 1 mm, 0.2 % of the distance and 1e-3 / sqrt(0.1) of the
    deflection, whatever the direction of the offset."""
    ref = np.array([0.0, 0.3, 0.4])
    for d in (np.array([1e-3, 0, 0]), np.array([0, -6e-4, 8e-4])):
        e = tip_errors(ref + d, ref, 0.5)
        assert e["tip_error_mm"] == pytest.approx(1.0, rel=1e-12)
        assert e["tip_error_pct_distance"] == pytest.approx(0.2, rel=1e-12)
        assert e["tip_error_pct_deflection"] == pytest.approx(0.1 / math.sqrt(0.1), rel=1e-12)
    assert tip_errors(ref, ref, 0.5)["tip_error_mm"] == 0.0


def test_rows_keep_what_could_not_be_measured_out_of_the_error_columns():
    ref = _rec((0, 0.1, 0.38))
    rung = Rung("cc", "cc")
    na = ladder_row("r", rung, "tip", {"status": "not applicable: no tip load", "converged": False}, ref, L_M, True)
    bad = ladder_row("r", rung, "c", _rec((0, 0.2, 0.3), converged=False), ref, L_M, False)
    lost = ladder_row("r", rung, "c", _rec((0, 0.2, 0.3)), {"converged": False}, L_M, False)
    own = ladder_row("r", REF, "c", ref, ref, L_M, False)
    assert na["status"].startswith("not applicable") and na["tip_error_mm"] is None and na["wall_time_s"] is None
    assert bad["status"] == "not converged" and bad["tip_error_mm"] is None and bad["tip_x_mm"] is None
    assert lost["status"].startswith("ok (no reference") and lost["tip_error_mm"] is None
    assert lost["tip_y_mm"] == pytest.approx(200.0)
    assert own["status"] == "reference" and own["tip_error_mm"] == 0.0 and own["reference"]


def _three_rungs():
    """fast (1 ms, 1 % off), mid (10 ms, 0.1 % off), slow (100 ms, 2 % off: dominated), on two cases."""
    refs = {"a": (0.0, 0.1, 0.38), "b": (0.1, 0.0, 0.38)}
    defl = {c: float(np.linalg.norm(np.array(t) - [0, 0, L_M])) for c, t in refs.items()}

    def off(case, pct, scale=1.0):  # a tip pct % of the deflection off the reference, along z
        return tuple(np.array(refs[case]) + [0, 0, pct / 100 * defl[case] * scale])

    fast, mid, slow = Rung("cc", "fast"), Rung("vp", "mid", {"subsegments": 2}), Rung("prb", "slow")
    specs = [
        (fast, {"a": _rec(off("a", 1.0), t=1e-3), "b": _rec(off("b", 0.5), t=1e-3)}),
        (mid, {"a": _rec(off("a", 0.1), t=1e-2, dofs=80), "b": _rec(off("b", 0.05), t=1e-2, dofs=80)}),
        (slow, {"a": _rec(off("a", 2.0), t=1e-1), "b": _rec(off("b", 1.0), t=1e-1)}),
    ]
    return _ladder(specs, refs)


def test_summary_gives_the_median_and_worst_error_and_the_pareto_front():
    s = {r["rung"]: r for r in summarize(_three_rungs())}
    assert s["fast"]["max_error_pct_deflection"] == pytest.approx(1.0, rel=1e-9)
    assert s["fast"]["median_error_pct_deflection"] == pytest.approx(0.75, rel=1e-9)
    assert s["mid"]["median_time_s"] == pytest.approx(1e-2)
    assert s["fast"]["pareto"] and s["mid"]["pareto"] and not s["slow"]["pareto"]
    assert not s["ref"]["pareto"] and s["ref"]["max_error_pct_deflection"] == 0.0
    assert s["ref"]["error_pct_plotted"] == ERROR_FLOOR_PCT


def test_a_failed_solve_keeps_a_rung_off_the_front_and_out_of_the_selection():
    rows = _three_rungs()
    for r in rows:  # the fast rung fails case b
        if r["rung"] == "fast" and r["case"] == "b":
            r.update(converged=False, status="not converged", tip_error_mm=None, tip_error_pct_deflection=None)
    s = {r["rung"]: r for r in summarize(rows)}
    assert s["fast"]["failed"] == 1 and not s["fast"]["pareto"] and s["mid"]["pareto"]
    assert select_rung(rows, 5.0)["choice"]["level"] == "mid"
    assert select_rung(rows, 5.0, scope="a")["choice"]["level"] == "fast"


def test_selection_takes_the_cheapest_rung_within_the_tolerance_never_the_reference():
    rows = _three_rungs()
    assert select_rung(rows, 1.5)["choice"]["level"] == "fast"  # worst 1 %
    assert select_rung(rows, 0.6)["choice"]["level"] == "mid"  # fast is 1 % on case a
    assert select_rung(rows, 0.6, scope="b")["choice"]["level"] == "fast"  # 0.5 % on b alone
    none = select_rung(rows, 0.01)
    assert none["choice"] is None and "only the reference" in none["message"]
    assert all(c["level"] != "ref" for c in none["candidates"])
    with pytest.raises(ValueError, match="tol"):
        select_rung(rows, 0.0)
    with pytest.raises(ValueError, match="unknown ladder case"):
        select_rung(rows, 1.0, scope="nope")


def test_selection_ties_go_to_the_fewest_dofs_and_a_refused_load_is_no_candidate():
    refs = {"t": (0.0, 0.1, 0.38), "tip": (0.1, 0.0, 0.38)}
    cc, vp = Rung("cc", "cc"), Rung("vp", "vp", {"subsegments": 1})
    na = {"status": "not applicable: no tip load", "converged": False}
    specs = [
        (cc, {"t": _rec(refs["t"], t=1.1e-3, dofs=4), "tip": na}),
        (vp, {"t": _rec(refs["t"], t=1.0e-3, dofs=40), "tip": _rec(refs["tip"], t=1.0e-3, dofs=40)}),
    ]
    rows = _ladder(specs, refs, tip_cases=("tip",))
    tendons = select_rung(rows, 1.0, scope="tendons")
    assert tendons["cases"] == ["t"]
    assert tendons["choice"]["level"] == "cc"  # 10 % dearer: a tie, and the fewer dofs
    every = select_rung(rows, 1.0, scope="all")
    assert every["choice"]["level"] == "vp"
    assert next(c for c in every["candidates"] if c["level"] == "cc")["why_not"].startswith("tip: not applicable")
    front = {r["rung"]: r["pareto"] for r in summarize(rows)}
    assert front == {"ref": False, "cc": False, "vp": True}  # cc answers 1 of 2 cases: off the front
    dear = [dict(r, wall_time_s=2e-3) if r["rung"] == "cc" else r for r in rows]
    assert select_rung(dear, 1.0, scope="tendons")["choice"]["level"] == "vp"  # 2x dearer: no tie


def test_rungs_and_cases_are_the_benchmarks():
    tens = {c.name: dict(c.tensions_n) for c in BENCHMARK_CASES.values()}
    assert [tens[f"t11-{t}N"]["1-1"] for t in (2, 4, 6, 8)] == [2.0, 4.0, 6.0, 8.0]
    tip = BENCHMARK_CASES["tip-0.5N"]
    assert tip.has_tip_load and np.linalg.norm(tip.tip_force_n) == pytest.approx(0.5) and not tip.tensions_n
    assert all(c.load().gravity_m_s2 == 0.0 for c in BENCHMARK_CASES.values())
    quick = tendon_rungs(quick=True)
    assert [r.label for r in quick if r.reference] == ["cosserat subsegment (reference)"]
    assert {r.label for r in quick} < {r.label for r in tendon_rungs()}
    assert "vp n=1 (PCC)" in {r.label for r in quick}


def test_the_chart_draws_every_rung_with_one_style_per_model():
    pytest.importorskip("matplotlib")
    from validation import figstyle
    from validation.plots_ladder import ladder_chart

    summary = summarize(_three_rungs())
    fig = ladder_chart(summary, {"r": {"cases": 2}})
    figstyle.check_figure(fig)
    ax = fig.axes[0]
    big = [ln for ln in ax.lines if ln.get_label() in ("cc", "vp", "prb")]
    assert len({ln.get_marker() for ln in big}) == 3
    front = next(ln for ln in ax.lines if ln.get_label() == "Pareto front")
    assert list(front.get_xdata()) == [1e-3, 1e-2]
    texts = [t.get_text() for t in ax.texts]
    assert {"fast", "mid", "slow"} <= set(texts)
    assert not figstyle.overlapping_texts(ax.texts)
    import matplotlib.pyplot as plt

    plt.close(fig)


def _table(out, name):
    return json.loads((out / "tables" / f"ladder_{name}.json").read_text())


def test_the_quick_report_has_the_ladder_tables_and_chart(quick_report):
    from conftest import assert_png
    from validation.registry import availability

    out, printed = quick_report
    rao, proto, summary = _table(out, "ladder_rao2021"), _table(out, "ladder_prototype"), _table(out, "ladder_summary")
    assert [c for c in dict.fromkeys(r["case"] for r in rao)] == list(BENCHMARK_CASES)
    assert {r["rung"] for r in summary} == {r["rung"] for r in rao} | {r["rung"] for r in proto}
    vp1 = [r for r in rao if r["rung"] == "vp n=1 (PCC)"]
    assert len(vp1) == len(BENCHMARK_CASES) and all(r["converged"] for r in vp1)
    assert {r["case"] for r in proto} and all(r["status"] == "reference" for r in proto if r["reference"])
    # 1-1 with 2-2 and 1-2 with 2-3 are the same load turned by 120 degrees about z (tendons at 90, -30,
    # 210 degrees): every rung's tip is the turned tip, its error the same
    turn = np.array([[-0.5, math.sqrt(3) / 2, 0.0], [-math.sqrt(3) / 2, -0.5, 0.0], [0.0, 0.0, 1.0]])
    for rung in {r["rung"] for r in rao}:
        a, b = (
            next(r for r in rao if r["rung"] == rung and r["case"] == c) for c in ("t11-4N-t22-2N", "t12-4N-t23-2N")
        )
        if a["converged"] and b["converged"]:
            tip_a, tip_b = (np.array([r["tip_x_mm"], r["tip_y_mm"], r["tip_z_mm"]]) for r in (a, b))
            assert np.allclose(turn @ tip_a, tip_b, atol=1e-6), rung
            if a["tip_error_mm"] is not None:
                assert a["tip_error_mm"] == pytest.approx(b["tip_error_mm"], rel=1e-6, abs=1e-9), rung
    if availability().get("cosserat-subsegment", "").startswith("available"):
        # the VP with tendons and the rods reference with tendons agree (issue 23's target): well
        # within 1 % of the tip deflection on every benchmark case, and the chart has its rungs
        assert all(r["tip_error_pct_deflection"] < 1.0 for r in vp1)
        assert all(r["tip_error_mm"] == 0.0 for r in rao if r["reference"])
    assert_png(out / "figures" / "ladder_chart.png")
    info = json.loads((out / "summary.json").read_text())["figure_info"]
    chart = next(f for f in info if f["name"] == "ladder_chart.png")
    assert chart["caption"] and "Pareto" in chart["caption"]
    assert "ladder" in printed["studies"]


def test_select_answers_a_tendon_robot_from_the_ladder_table(quick_report, cli_json):
    """vpfea select --robot rao2021 --tol 1: the rule of select_rung on the report's own table (the
    same cached points), the reference never chosen."""
    from validation.registry import availability

    if not availability().get("cosserat-subsegment", "").startswith("available"):
        pytest.skip("the ladder's reference (cosserat-subsegment) is not registered")
    out, _ = quick_report
    code, data = cli_json("select", "--robot", "rao2021", "--tol", "1", expect=None)
    want = select_rung(_table(out, "ladder_rao2021"), 1.0)["choice"]
    assert (code == 0) == (want is not None)
    if want is not None:
        assert data["choice"]["level"] == want["level"] and data["choice"]["error_pct"] <= 1.0
        assert "reference" not in data["choice"]["level"]
    _, tendons = cli_json("select", "--robot", "rao2021", "--tol", "1", "--case", "tendons", expect=None)
    assert tendons["scope"] == "tendons" and "tip-0.5N" not in tendons["cases"]


def test_ladder_points_share_one_warm_up_per_rung_and_kind_of_load(monkeypatch):
    from validation import metrics
    from validation.studies.ladder_cases import benchmark_load
    from validation.studies.ladder_points import timed, warm_key

    monkeypatch.setattr(metrics, "_WARMED", set())
    tendon = [c for c, b in BENCHMARK_CASES.items() if b.tensions_n and not b.has_tip_load]
    tip = [c for c, b in BENCHMARK_CASES.items() if b.has_tip_load]
    assert len(tendon) >= 2 and tip
    p = {"v": 1, "kind": "tendon", "model": "cc", "options": {}, "timing": "warm"}
    keys = {c: warm_key({**p, "case": c}, benchmark_load(c)) for c in (*tendon, *tip)}
    assert keys[tendon[0]] == keys[tendon[1]] != keys[tip[0]]
    assert warm_key({**p, "options": {"x": 1}}, benchmark_load(tendon[0])) != keys[tendon[0]]
    calls = []
    firsts = [timed(lambda: calls.append(1), "warm", 1, keys[c])[1] for c in (tendon[0], tendon[1], tip[0])]
    assert [f["warm_up"] for f in firsts] == ["own", "earlier point", "own"]
    assert firsts[1]["first_call_s"] is None and firsts[0]["first_call_s"] >= 0 and len(calls) == 5
