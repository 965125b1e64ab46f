"""``vpfea validate --quick`` end to end: report, valid non-blank PNGs, every published number."""

import json

import numpy as np
import pytest

from conftest import stub_rasterisation
from validation.cases import PUBLISHED


def _png_ok(path) -> float:
    import matplotlib.image as mpimg

    with open(path, "rb") as fh:
        assert fh.read(8) == b"\x89PNG\r\n\x1a\n", path
    img = mpimg.imread(path)
    assert img.ndim == 3 and img.shape[0] > 50 and img.shape[1] > 50
    return float(np.std(img[..., :3]))


# quick_report: the session fixture of tests/conftest.py (one quick report for every module)


def test_quick_validate_writes_report_and_valid_pngs(quick_report):
    out, summary = quick_report
    assert set(summary) >= {"report", "figures"}
    md = (out / "report.md").read_text()
    html = (out / "report.html").read_text()
    assert "Reproduction table" in md and "data:image/png;base64," in html
    assert len(summary["figures"]) >= 12
    for f in summary["figures"]:
        assert _png_ok(f) > 0.0, f"blank image {f}"
    assert any("render_" in f for f in summary["figures"])
    assert (out / "tables" / "reproduction_reproduction.csv").exists()
    for s in summary["studies"].values():
        assert s["wall_time_s"] >= 0
    assert "wall time" in md and "python" in md


def _verdict_from_numbers(r: dict) -> str:
    """The interval rule, restated here: paper +- tolerance against ours +- uncertainty."""
    d, tol, u = abs(r["ours"] - r["paper"]), r["tolerance"], r["uncertainty"] or 0.0
    if d + u <= tol * (1 + 1e-12):
        return "reproduced"
    return "differs" if d > (tol + u) * (1 + 1e-12) else "inconclusive"


def test_reproduction_table_has_every_published_number(quick_report):
    from validation.studies.reproduction_verdicts import VERDICTS

    out, _ = quick_report
    rows = json.loads((out / "tables" / "reproduction_reproduction.json").read_text())
    keys = [r["key"] for r in rows]
    assert sorted(keys) == sorted(p.key for p in PUBLISHED)
    for p in PUBLISHED:
        r = rows[keys.index(p.key)]
        assert r["verdict"] in VERDICTS
        assert r["reason"]
        assert r["paper"] is not None
    md = (out / "report.md").read_text()
    for key in ("table2-T11-it1", "table3-disk8", "sec65-f1-vp", "sec65-f1-fea", "fig8-tip-p2p"):
        assert key in md
    # numbers the harness can answer without dynamics or the solid are answered
    by = {r["key"]: r for r in rows}
    for key in ("sec65-f1-vp", "sec65-f1-fea", "sec65-vp-vs-fea", "sec44-coords", "table2-T22-it1"):
        assert by[key]["ours"] is not None, key
    # the 5.3 mm of Table 3 needs a dynamic run: without one there is no number (it was the
    # paper's own 2.2165 % converted with our disk-8 distance, and marked reproduced)
    for key in ("table3-mm", "table3-disk8", "fig8-tip-p2p", "fig8-tip-mean"):
        assert by[key]["ours"] is None and by[key]["verdict"] == "not available", key
        assert "dynamics" in by[key]["reason"]


def test_reproduction_verdicts_follow_from_the_numbers(quick_report):
    """Every compared row states its tolerance and its basis, and its verdict is what the interval
    rule gives for its own numbers; input rows hold the paper's value within its printed precision;
    known differences are reported as such."""
    out, _ = quick_report
    rows = json.loads((out / "tables" / "reproduction_reproduction.json").read_text())
    by = {r["key"]: r for r in rows}
    compared = 0
    for r in rows:
        if r["verdict"] == "reproduced":
            assert r["tolerance_basis"], r["key"]
        if r["ours"] is None or r["tolerance"] is None:
            continue
        assert r["tolerance_basis"], r["key"]
        if r["verdict"] == "input":
            assert abs(r["ours"] - r["paper"]) <= r["tolerance"], r["key"]
            continue
        compared += 1
        assert r["verdict"] == _verdict_from_numbers(r), r
        if r["tolerance_basis"].startswith("published precision"):  # no +-50 % any more
            assert r["tolerance"] <= 0.05 * abs(r["paper"]) or r["key"] == "sec61-beta0", r
    assert compared >= 20
    # the VP as built is a bin above the paper's 7.81 Hz, the FE beam 0.56 Hz below 9.76 Hz
    assert by["sec65-f1-vp"]["verdict"] == "differs" and 8.1 < by["sec65-f1-vp"]["ours"] < 8.4
    assert by["sec65-f1-fea"]["verdict"] == "differs"
    assert by["sec65-f1-vp"]["tolerance"] == pytest.approx(0.5 / 2.56 + 0.01)
    # Table 2: mu fitted to the other column predicts this one (no row is its own fit)
    assert all(by[f"table2-{c}-it{k}"]["verdict"] == "differs" for c in ("T11", "T22") for k in range(1, 10))


def test_quick_discrepancy_budget_measures_each_step(quick_report):
    """Each step of the budget is measured on its own (two recomputed here from the model), its
    change is its own f1 minus the previous measured f1, and the remainder is one row labelled
    unexplained, never counted among the explained steps; the budget does not close."""
    from vp_model import prototype
    from vp_model.lumping import Lumping

    from validation.registry import get_model
    from validation.studies.convergence import bending_x

    out, _ = quick_report
    rows = json.loads((out / "tables" / "discrepancy_waterfall.json").read_text())
    assert rows[0]["f1_hz"] == 7.81 and rows[0]["kind"] == "published" and not rows[0]["explained"]
    unexplained = [r for r in rows if r["kind"] == "unexplained"]
    assert unexplained == [rows[-1]] and not rows[-1]["explained"] and "unexplained" in rows[-1]["assumption"]
    prev = 7.81
    for r in rows[1:-1]:
        if r["f1_hz"] is None:
            assert not r["explained"] and r["change_hz"] is None
            continue
        assert r["explained"] and r["change_hz"] == pytest.approx(r["f1_hz"] - prev, abs=1e-12), r
        prev = r["f1_hz"]
    assert rows[-1]["change_hz"] == pytest.approx(9.76 - prev, abs=1e-12)
    explained = sum(r["change_hz"] for r in rows if r["explained"])
    assert explained == pytest.approx(prev - 7.81, abs=1e-9)
    # measured independently: the VP as built and with geometric inertia
    d = prototype()
    for name, lump in (("eigenvalue", ("table1", "table1", "paper")), ("disk radial", ("table1", "geometry", "paper"))):
        m = get_model("vp").solve_modes(d, None, 8, contact="paper", subsegments=1, lumping=Lumping(*lump))
        row = next(r for r in rows if r["assumption"].startswith(name))
        assert row["f1_hz"] == pytest.approx(bending_x(m, 1)[0], rel=1e-9)
    # two independent models agree where they should: the converged VP (tributary wire) and the
    # FE beam with the same rod assumption, within 0.2 %
    vp_lim = next(r for r in rows if r["assumption"].startswith("subsegment refinement"))["f1_hz"]
    beam = next(r for r in rows if r["assumption"].startswith("FE beam, rods sliding"))["f1_hz"]
    assert abs(vp_lim - beam) / beam < 2e-3
    # the quick budget (no solid) leaves about a quarter of the 1.95 Hz unexplained, and says so
    assert 0.3 < rows[-1]["change_hz"] < 0.8
    md = (out / "report.md").read_text()
    assert f"left unexplained: {rows[-1]['change_hz']:+.3f} Hz" in md
    assert f"{explained:+.3f} Hz" in md


def test_stability_failures_are_reported_not_hidden(quick_report):
    """The tension sweep's flags and verdicts follow from its numbers, and the 10 N points,
    solved again here, have the same flag and tip."""
    from vp_model import prototype
    from vp_model.contact import Friction
    from vp_model.loadcase import LoadCase

    from validation.cases import PAPER_MU_ESTIMATE
    from validation.registry import get_model

    out, _ = quick_report
    rows = json.loads((out / "tables" / "stability_tension_sweep.json").read_text())
    assert {r["tension_n"] for r in rows} >= {10.0, 100.0}
    for r in rows:
        assert r["converged"] in (True, False)
        assert ("failed" in r["verdict"]) == (not r["converged"]), r
        assert ("Euler load" in r["verdict"]) == (r["tension_n"] >= r["span_euler_load_n"]), r
        if not r["converged"]:
            assert r["message"]
            continue
        assert r["tip_x_mm"] is not None and np.isfinite(r["tip_x_mm"]) and r["newton_iterations"] >= 1
        assert ("k r_h >= 0.5" in r["verdict"]) == (r["max_k_rh"] >= 0.5), r
    d = prototype()
    for r in (r for r in rows if r["tension_n"] == 10.0):
        s = get_model("vp").solve_static(
            d, LoadCase({r["rod"]: 10.0}), contact="paper", friction=Friction(mu=PAPER_MU_ESTIMATE)
        )
        assert r["converged"] is bool(s.converged) is True
        assert r["tip_x_mm"] == pytest.approx(s.disk_positions_m[-1][0] * 1e3, abs=1e-9)
    # a 10 N pull bends the robot by tens of mm (rod 1-1 ends at disk 4, rod 2-2 at the tip)
    tip = {r["rod"]: r["tip_x_mm"] for r in rows if r["tension_n"] == 10.0}
    assert 15.0 < tip["1-1"] < 40.0 and -70.0 < tip["2-2"] < -30.0


def test_report_only_draws_every_solve_is_a_cached_point(quick_report, tmp_path, monkeypatch):
    """A second quick report over the same cache computes no grid point and calls no model:
    every solve the figures need is a cached point of a study."""
    from validation import registry
    from validation.report import build_report

    def refuse(*a, **k):
        raise AssertionError("the report called a model")

    for name in ("solve_static", "solve_modes", "simulate"):
        monkeypatch.setattr(registry.ModelSpec, name, refuse)
    # figures and renders built from the studies' results as in the report, their pixels not
    # rasterised (those are the first report's, checked above): 18.6 s -> 5.6 s, side by side
    stub_rasterisation(monkeypatch)
    _, first = quick_report
    # figure_cache=False: every figure drawn again (a figure-cache hit would draw nothing)
    summary = build_report(tmp_path / "again", quick=True, figure_cache=False)
    assert all(s["points_computed"] == 0 for s in summary["studies"].values()), summary["studies"]
    assert len(summary["figures"]) == len(first["figures"])


def test_actuated_cross_validation_tables(quick_report):
    """The actuated study: the reference against itself is zero, tied-vs-free is the distance of
    the two reference tips, failures carry no numbers, and the VP default errs by several % of
    the tip deflection at 30 N (the finding the study exists to show)."""
    out, _ = quick_report
    rows = json.loads((out / "tables" / "actuated_tip_errors.json").read_text())
    by = {(r["case"], r["model"]): r for r in rows}
    cases = {r["case"] for r in rows}
    assert {"rod11-30N", "rod22-30N"} <= cases
    for c in cases:
        ref, tied = by[(c, "rods free (reference)")], by[(c, "rods tied")]
        assert ref["converged"] and ref["tip_error_mm"] == 0.0
        d = np.linalg.norm(
            [tied["tip_x_mm"] - ref["tip_x_mm"], tied["tip_y_mm"] - ref["tip_y_mm"], tied["tip_z_mm"] - ref["tip_z_mm"]]
        )
        assert tied["tip_error_mm"] == pytest.approx(d, rel=1e-9)
    for r in rows:
        if not r["converged"]:
            assert r["tip_error_mm"] is None and r["tip_x_mm"] is None and r["message"]
    default = by[("rod11-30N", "VP reg 0.001, n=1")]
    assert 3.0 < default["tip_error_pct"] < 20.0
    dec = {r["case"]: r for r in json.loads((out / "tables" / "actuated_decomposition.json").read_text())}
    assert dec["rod11-30N"]["vp_default_vs_free_mm (total)"] == pytest.approx(default["tip_error_mm"], rel=1e-12)


def test_selection_of_actuated_scenes_never_picks_the_reference_itself(quick_report):
    out, _ = quick_report
    rows = json.loads((out / "tables" / "selection_choices.json").read_text())
    act = [r for r in rows if r["case"] in ("rod11-30N", "rod22-30N")]
    assert act
    for r in act:
        assert r["model"] != "rods free (reference)" and (r["level"] or "") != "rods free (reference)"
        if r["model"] != "none":
            assert r["expected_error_pct"] <= r["tol_pct"] and "rods" in r["reference"]
        else:
            assert "only the reference itself" in r["message"]


def test_report_tables_are_standard_json(quick_report):
    """Every JSON table and the summary parse strictly: non-finite values are null."""
    out, _ = quick_report

    def refuse(token):
        raise ValueError(f"non-standard JSON token {token}")

    files = sorted((out / "tables").glob("*.json")) + [out / "summary.json"]
    assert len(files) > 10
    for f in files:
        json.loads(f.read_text(), parse_constant=refuse)


def test_coupled_contact_in_the_actuated_study_and_the_stability_maps(quick_report):
    """The coupled contact (free holes, n = 1) errs less than the paper's default on the quick cases,
    where that errs several %, and is within 1 % of the free-hole reference there with the paper's
    lumping (Table 1's masses offset the n = 1 arcs' error) and at n = 2 with the default lumping
    (which the study runs: 0.44-1.50 % at n = 1, the two-rod case the largest; 0.03-0.21 % at
    n = 2); its convergence map over tension and mu is reported point by point (failures listed,
    not hidden)."""
    from vp_model import Lumping, prototype, solve_static

    from validation.cases import STATIC_CASES

    out, _ = quick_report
    rows = json.loads((out / "tables" / "actuated_tip_errors.json").read_text())
    coupled = [r for r in rows if r["model"] == "VP coupled, free holes, n=1" and r["gravity_m_s2"] == 9.81]
    paper = {r["case"]: r for r in rows if r["model"] == "VP reg 0.001, n=1"}
    refs = {r["case"]: r for r in rows if r["model"] == "rods free (reference)" and r["gravity_m_s2"] == 9.81}
    assert coupled and all(r["converged"] for r in coupled)
    d = prototype()
    for r in coupled:
        assert r["lumping"] == "tributary" and r["tip_error_mm"] < paper[r["case"]]["tip_error_mm"]
        ref = np.array([refs[r["case"]][f"tip_{k}_mm"] for k in "xyz"]) * 1e-3
        defl = np.linalg.norm(ref - [0.0, 0.0, d.length_m])
        for n, lump in ((1, Lumping.paper()), (2, Lumping())):
            vp = solve_static(d, STATIC_CASES[r["case"]].load, subsegments=n, lumping=lump).tip_position_m
            assert np.linalg.norm(vp - ref) < 0.01 * defl, (r["case"], n, lump.name)
    cmap = json.loads((out / "tables" / "stability_coupled_contact.json").read_text())
    assert len(cmap) >= 12 and sum(r["converged"] for r in cmap) >= len(cmap) - 2
    for r in cmap:
        assert (r["tip_x_mm"] is None) == (not r["converged"])
