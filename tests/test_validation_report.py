"""``vpfea validate --quick`` end to end: report, valid non-blank PNGs, every published number."""

import json

import numpy as np
import pytest

from validation.cases import PUBLISHED


def _png_ok(path) -> float:
    import matplotlib.image as mpimg

    with open(path, "rb") as fh:
        assert fh.read(8) == b"\x89PNG\r\n\x1a\n", path
    img = mpimg.imread(path)
    assert img.ndim == 3 and img.shape[0] > 50 and img.shape[1] > 50
    return float(np.std(img[..., :3]))


@pytest.fixture(scope="module")
def quick_report(tmp_path_factory):
    from validation.cli import main

    out = tmp_path_factory.mktemp("report")
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(["validate", "--quick", "--out", str(out), "--json"])
    assert rc == 0
    return out, json.loads(buf.getvalue())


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


def test_reproduction_table_has_every_published_number(quick_report):
    out, _ = quick_report
    rows = json.loads((out / "tables" / "reproduction_reproduction.json").read_text())
    keys = [r["key"] for r in rows]
    assert sorted(keys) == sorted(p.key for p in PUBLISHED)
    for p in PUBLISHED:
        r = rows[keys.index(p.key)]
        assert r["verdict"] in ("reproduced", "differs", "input", "not available", "not reproducible")
        assert r["reason"]
        assert r["paper"] is not None
    md = (out / "report.md").read_text()
    for key in ("table2-T11-it1", "table3-disk8", "sec65-f1-vp", "sec65-f1-fea", "fig8-tip-p2p"):
        assert key in md
    # numbers the harness can answer without dynamics or the solid are answered
    by = {r["key"]: r for r in rows}
    for key in ("sec65-f1-vp", "sec65-f1-fea", "sec65-vp-vs-fea", "table3-mm", "sec44-coords", "table2-T22-it1"):
        assert by[key]["ours"] is not None, key
    assert round(by["table3-mm"]["ours"], 0) == 5.0


def test_quick_discrepancy_budget_adds_up(quick_report):
    out, _ = quick_report
    rows = json.loads((out / "tables" / "discrepancy_waterfall.json").read_text())
    total = sum(r["change_hz"] for r in rows if r["change_hz"] == r["change_hz"])
    assert total == pytest.approx(9.76 - 7.81, abs=1e-9)
    assert rows[0]["f1_hz"] == 7.81 and rows[-1]["f1_hz"] == 9.76


def test_stability_failures_are_reported_not_hidden(quick_report):
    out, _ = quick_report
    rows = json.loads((out / "tables" / "stability_tension_sweep.json").read_text())
    for r in rows:
        assert r["converged"] in (True, False)
        if not r["converged"]:
            assert "failed" in r["verdict"] and r["message"]


def test_report_only_draws_every_solve_is_a_cached_point(quick_report, tmp_path, monkeypatch):
    """A second quick report over the same cache computes no grid point and calls no model:
    every solve the figures need is a cached point of a study."""
    from validation import registry
    from validation.report import build_report

    def refuse(*a, **k):
        raise AssertionError("the report called a model")

    for name in ("solve_static", "solve_modes", "simulate"):
        monkeypatch.setattr(registry.ModelSpec, name, refuse)
    _, first = quick_report
    summary = build_report(tmp_path / "again", quick=True)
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
    """The coupled contact (free holes, n = 1) is within 1 % of the free-hole reference on the quick
    cases where the paper's default errs several %; its convergence map over tension and mu is
    reported point by point (failures listed, not hidden)."""
    out, _ = quick_report
    rows = json.loads((out / "tables" / "actuated_tip_errors.json").read_text())
    coupled = [r for r in rows if r["model"] == "VP coupled, free holes, n=1" and r["gravity_m_s2"] == 9.81]
    paper = {r["case"]: r for r in rows if r["model"] == "VP reg 0.001, n=1"}
    assert coupled and all(r["converged"] for r in coupled)
    for r in coupled:
        assert r["tip_error_pct"] < 1.0
        assert r["tip_error_mm"] < paper[r["case"]]["tip_error_mm"]
    cmap = json.loads((out / "tables" / "stability_coupled_contact.json").read_text())
    assert len(cmap) >= 12 and sum(r["converged"] for r in cmap) >= len(cmap) - 2
    for r in cmap:
        assert (r["tip_x_mm"] is None) == (not r["converged"])
