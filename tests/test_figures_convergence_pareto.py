"""Figures of the convergence, speed and discrepancy studies (issue 26), from small hand-built
tables with the keys the studies produce (no study is run), plus the warm timing they rely on."""

import math

import numpy as np
import pytest

from conftest import assert_png  # noqa: E402
from validation import figstyle, plots
from validation.studies import StudyResult
from validation.studies.data import ConvergenceData
from validation.studies.speed import ERROR_FLOOR_PCT


def _conv():
    pts, fits, limits = [], [], {}
    table = {
        "vp": ([16, 32, 64], [9.202, 9.2071, 9.2083], 9.20875, "asymptotic", 2.01),
        "vp-paper": ([16, 32, 64], [8.8357, 8.8150, 8.8098], 8.80814, "asymptotic", 2.01),
        "beam-sliding": ([120, 384, 912], [9.198975, 9.1989724, 9.1989719], 9.1989719, "round-off", math.nan),
    }
    for fam, (dofs, f1, lim, status, order) in table.items():
        for lev, d, f in zip((1, 2, 4), dofs, f1):
            pts.append(
                {
                    "family": fam,
                    "level": lev,
                    "h_mm": 30 / lev,
                    "dofs": d,
                    "f1_hz": f,
                    "f2_hz": math.nan,
                    "f3_hz": math.nan,
                    "tip_sag_mm": 4.39,
                    "time_modes_s": 0.001 * d,
                    "time_static_s": 0.001 * d,
                    "first_call_modes_s": 0.5,
                    "first_call_static_s": 0.5,
                    "repeats": 5,
                    "machine": "test CPU, 2 logical cores, Linux",
                }
            )
        limits[fam] = {"f1_hz": lim, "tip_sag_mm": 4.39}
        fits.append(
            {
                "family": fam,
                "quantity": "f1_hz",
                "order": order,
                "limit": lim,
                "finest": f1[-1],
                "finest_error": abs(f1[-1] - lim) / lim,
                "status": status,
                "slope": math.nan,
            }
        )
        fits.append(
            {
                "family": fam,
                "quantity": "tip_sag_mm",
                "order": math.nan,
                "limit": 4.39,
                "finest": 4.39,
                "finest_error": 0.0,
                "status": "round-off",
                "slope": math.nan,
            }
        )
    r = StudyResult("convergence", "fixture")
    r.tables["points"], r.tables["fits"] = pts, fits
    r.data = ConvergenceData(limits=limits, raw=[])
    return r


def _legend_texts(fig):
    return [t.get_text() for leg in fig.legends for t in leg.get_texts()]


def test_convergence_two_panels_shared_reference_and_own_limit():
    fig, axes = plots.convergence(_conv(), "f1_hz")
    labels = figstyle.check_figure(fig)
    assert len(axes) == 2
    assert "f1_hz" not in " ".join(labels)  # quantity names, not code names
    a, b = axes
    ta, tb = (" ".join(ax.get_title(loc="left").split()) for ax in axes)
    assert "beam-sliding (converged)" in ta and "9.19897" in ta
    assert "own Richardson limit" in tb
    for ax in axes:
        assert ax.get_yscale() == "log" and ax.get_xscale() == "log"
        for line in ax.lines:
            y = np.asarray(line.get_ydata(), float)
            assert np.all(y > 0)
    # panel (a) shows the gap between the models: vp-paper ~4 % off the shared reference, vp ~0.1 %
    ya = {ln.get_label().split(":")[0]: np.asarray(ln.get_ydata()) for ln in a.lines}
    assert ya["vp-paper"].min() > 3.0 and ya["vp"].max() < 0.2
    # the beam's finest level equals its own limit (error exactly 0): named in a note, not drawn
    notes = " ".join(t.get_text() for t in b.texts) + b.get_title(loc="left")
    assert "beam-sliding 4" in notes
    assert not b.texts  # the note is under the title, not over the data (the solid fills the top right)
    names = _legend_texts(fig)
    assert len(names) == len(set(names)) == 3
    assert any("(the reference)" in n for n in names)


def _pareto_rows(conv, q="f1_hz", cost="time_modes_s"):
    ref = conv.data.limits["beam-sliding"][q]
    rows = []
    for p in conv.tables["points"]:
        err = abs(p[q] - ref) / abs(ref) * 100.0
        rows.append(
            {
                "model": p["family"],
                "level": p["level"],
                "dofs": p["dofs"],
                "wall_time_s": p[cost],
                "first_call_s": p["first_call_modes_s"],
                "repeats": p["repeats"],
                "machine": p["machine"],
                q: p[q],
                "error_pct": err,
                "error_pct_plotted": max(err, ERROR_FLOOR_PCT),
                "pareto": False,
            }
        )
    for r in rows:
        r["pareto"] = r["model"] == "beam-sliding" or r["level"] == 1
    return rows


def test_pareto_warm_times_caption_zero_error_on_axis_and_no_label_overlaps(tmp_path):
    rows = _pareto_rows(_conv())
    fig, ax = plots.pareto(rows, "f1_hz", "beam-sliding (converged)")
    figstyle.check_figure(fig)
    caption = fig._supxlabel.get_text()
    assert "warm median of up to 5" in caption and "first_call_s" in caption and "test CPU" in caption
    assert "warm solve" in ax.get_xlabel()
    # the reference's own finest level has error 0: drawn on the axis with its own entry, not at a floor
    zero = [ln for ln in ax.lines if ln.get_label().startswith("error 0")]
    assert len(zero) == 1 and len(zero[0].get_xdata()) == 1
    for ln in ax.lines:
        if ln not in zero:
            y = np.asarray(ln.get_ydata(), float)
            assert np.all(y > ERROR_FLOOR_PCT)
    names = _legend_texts(fig)
    assert len(names) == len(set(names))
    assert not figstyle.overlapping_texts(ax.texts)
    plots.save(fig, tmp_path / "pareto.png")
    assert_png(tmp_path / "pareto.png")


def test_pareto_long_labels_become_a_numbered_key():
    rows = [
        {
            "model": "vp",
            "level": f"VP variant number {i}, n=1",
            "wall_time_s": 0.001 * (i + 1),
            "error_pct": 10.0 / (i + 1),
            "pareto": True,
            "failures": int(i == 0),
            "timing": "one solve per scene",
        }
        for i in range(4)
    ]
    fig, ax = plots.pareto(rows, "actuated tip, worst case", "rods, free holes")
    figstyle.check_figure(fig)
    assert sorted(t.get_text() for t in ax.texts) == ["1", "2", "3", "4"]
    cap = fig._supxlabel.get_text()
    assert "1: vp, VP variant number 0" in cap and "one solve per scene" in cap
    assert "actuated scenes" in ax.get_title() and "warm" not in ax.get_xlabel()
    assert not figstyle.overlapping_texts(ax.texts)


def _waterfall_rows():
    steps = [("published VP answer (Sec. 6.5, FFT)", 7.81), ("VP as the paper built it", 8.20)]
    steps += [("eigenvalue instead of the FFT", 8.22), ("masses from geometry", 9.20), ("not computed step", math.nan)]
    steps += [("shear and rotary inertia (Timoshenko)", 9.19992)]
    rows, prev = [], 7.81
    for i, (a, v) in enumerate(steps):
        d = 0.0 if i == 0 else (v - prev if v == v else math.nan)
        rows.append({"step": i, "assumption": a, "f1_hz": v, "change_hz": d})
        prev = v if v == v else prev
    rows.append({"step": len(steps), "assumption": "remaining to the published COMSOL 9.76 Hz", "f1_hz": 9.76})
    rows[-1]["change_hz"] = 9.76 - prev
    return rows


def test_waterfall_colours_cut_axis_and_label_size():
    fig, ax = plots.waterfall(_waterfall_rows())
    figstyle.check_figure(fig)
    bars = ax.patches
    start, remainder = bars[0], bars[-1]
    assert start.get_facecolor() != remainder.get_facecolor()
    assert start.get_x() == 0.0  # the published VP bar is absolute, from 0 Hz
    lo, _ = ax.get_xlim()
    assert 0 < lo < 7.81
    assert f"{lo:.1f} Hz" in fig._supxlabel.get_text() and "cut" in fig._supxlabel.get_text()
    assert all(t.get_fontsize() >= 8 for t in ax.get_yticklabels())
    assert len(ax.get_yticklabels()) == len(_waterfall_rows())
    assert any("not computed" in t.get_text() for t in ax.texts)
    for p in bars:
        assert np.isfinite(p.get_width()) and np.isfinite(p.get_x())
    names = [t.get_text() for t in ax.get_legend().get_texts()]
    assert len(names) == len(set(names)) == 5


def test_warm_timed_keeps_the_first_call_out_of_the_median(monkeypatch):
    import time

    from validation.metrics import machine_description, warm_timed

    clock = [0.0]
    monkeypatch.setattr(time, "perf_counter", lambda: clock[0])
    cost = iter([5.0, 0.01, 0.02, 0.01])

    def call():
        clock[0] += next(cost)
        return clock[0]

    out, med, times, first = warm_timed(call, 3)
    assert first == pytest.approx(5.0) and med == pytest.approx(0.01) and len(times) == 3
    assert out == pytest.approx(5.04)
    assert "logical cores" in machine_description()


def test_warm_timed_makes_one_warm_up_per_key_and_process(monkeypatch):
    from validation import metrics
    from validation.studies.actuated import SPATIAL_CASES, warm_key

    monkeypatch.setattr(metrics, "_WARMED", set())
    calls = []

    def call():
        calls.append(1)
        return len(calls)

    p = {"v": 3, "kind": "vp", "case": "rod11-10N", "gravity": 9.81, "mu": 0.0, "contact": "paper", "subsegments": 1}
    _, _, times, first = metrics.warm_timed(call, 2, warm_key=warm_key(p))
    assert first is not None and len(calls) == 3 and len(times) == 2
    # another case on the same code path: no warm-up of its own
    _, _, times, first = metrics.warm_timed(call, 2, warm_key=warm_key({**p, "case": "rod22-30N"}))
    assert first is None and len(calls) == 5
    # friction, gravity, out of plane or another option: code paths of their own
    spatial = next(iter(SPATIAL_CASES))
    for q in ({**p, "mu": 0.22}, {**p, "gravity": 0.0}, {**p, "case": spatial}, {**p, "subsegments": 2}):
        n = len(calls)
        _, _, _, first = metrics.warm_timed(call, 1, warm_key=warm_key(q))
        assert first is not None and len(calls) == n + 2
    # the paper's contact out of plane runs numpy (its torsion): one warm-up for friction and gravity
    sp = {**p, "case": spatial}
    assert warm_key({**sp, "mu": 0.22, "gravity": 0.0}) == warm_key(sp) != warm_key({**sp, "contact": "coupled"})
    assert warm_key({**sp, "contact": "coupled", "mu": 0.22}) != warm_key({**sp, "contact": "coupled"})
    # no key: always a warm-up
    n = len(calls)
    assert metrics.warm_timed(call, 1)[3] is not None and len(calls) == n + 2


def test_convergence_points_are_versioned_for_the_cache():
    from validation.studies import convergence

    assert convergence.POINT_VERSION >= 2


def _actuated_table(warm=True):
    """tip_errors rows as the actuated study writes them (two scenes, three models)."""
    rows = []
    for j, case in enumerate(("rod11-30N", "rod22-10N")):
        for k, model in enumerate(("rods free (reference)", "rods tied", "VP coupled, free holes, n=1")):
            row = {
                "case": case,
                "gravity_m_s2": 9.81,
                "mu": 0.0,
                "model": model,
                "converged": True,
                "wall_time_s": 0.01 * (k + 1) * (j + 1),
                "tip_error_pct": 0.0 if k == 0 else 1.0 / k + j,
            }
            if warm:
                row.update(
                    {
                        "first_call_s": 4.0 if j == 0 else 0.02,
                        "repeats": 3,
                        "timing": "warm",
                        "machine": "test CPU, 2 logical cores, Linux",
                        "timed_in": "main process",
                    }
                )
            rows.append(row)
    return rows


def test_actuated_pareto_rows_are_warm_with_the_first_call_apart():
    from validation.studies import actuated
    from validation.studies.speed import actuated_pareto

    assert actuated.POINT_VERSION >= 2  # version-1 records (one cold solve) are not reused
    table = _actuated_table()
    note = actuated.timing_note(table)
    assert "warm median of 3 solves" in note and "first_call_s" in note and "test CPU" in note
    res = StudyResult("actuated", "t", tables={"tip_errors": table})
    rows = actuated_pareto(res)
    assert [r["level"] for r in rows] == ["rods tied", "VP coupled, free holes, n=1"]
    for r in rows:
        assert r["first_call_s"] == pytest.approx(4.0)  # the slowest warm-up, compilation included
        assert r["wall_time_s"] < r["first_call_s"]
        assert r["timing"].startswith("warm") and "first_call_s" in r["timing"]
        assert r["machine"] == "test CPU, 2 logical cores, Linux"
    fig, ax = plots.pareto(rows, "actuated tip, worst case", "rods, free holes")
    figstyle.check_figure(fig)
    caption = fig._supxlabel.get_text()
    assert "warm" in caption and "first_call_s" in caption and "test CPU" in caption
    assert "no warm-up" not in caption and "machine not recorded" not in caption
    assert "warm solve" in ax.get_xlabel()
    # records without a warm timing (a cache from before) say so, never pass as warm
    cold = actuated_pareto(StudyResult("actuated", "t", tables={"tip_errors": _actuated_table(warm=False)}))
    assert all("no warm-up" in r["timing"] for r in cold)
    assert "cold" in actuated.timing_note(_actuated_table(warm=False))


def test_solid_ladder_imports_what_it_needs():
    """The full run's solid refinement (every solid entry of the convergence and Pareto figures)
    imports ``reuse_assembly`` from ``fea_reference.solid``: a lint pass once dropped that re-export
    and every solid point failed with an ImportError, leaving the full-run figures without the solid."""
    pytest.importorskip("skfem")
    import fea_reference.solid as solid

    assert "reuse_assembly" in solid.__all__
    from fea_reference.solid import reuse_assembly  # noqa: F401  (what convergence._point imports)


def test_pareto_one_point_front_is_visible_and_title_keeps_hyphenated_names():
    """The full run's actuated Pareto chart: only one variant without failures, so the front is one
    point; it is drawn as a ring (a one-point line would be a legend entry for nothing).  The
    title is not broken inside a hyphenated model name ("beam-\\nsliding")."""
    rows = [
        {"model": "vp", "level": f"VP reg {w:g}, n=1", "wall_time_s": t, "error_pct": e, "pareto": p}
        for w, t, e, p in ((0.001, 0.001, 120.0, True), (0.0, 0.003, 4.6, False), (1e-6, 0.02, 8.7, False))
    ]
    rows[1]["failures"] = 34
    rows[2]["failures"] = 26
    fig, ax = plots.pareto(rows, "actuated tip, worst case", "beam-sliding (converged)")
    figstyle.check_figure(fig)
    front = [ln for ln in ax.lines if ln.get_label().startswith("Pareto front")]
    assert len(front) == 1 and front[0].get_label() == "Pareto front (one point)"
    assert front[0].get_marker() == "D" and front[0].get_linestyle() == "None"  # not the grey "failed" ring
    assert "beam-sliding" in ax.get_title().replace("\n", " ")
    two = _pareto_rows(_conv())
    fig2, ax2 = plots.pareto(two, "f1_hz", "beam-sliding (converged)")
    (line,) = [ln for ln in ax2.lines if ln.get_label().startswith("Pareto front")]
    assert line.get_label() == "Pareto front" and line.get_linestyle() == "-"


def test_pareto_clustered_labels_keep_a_gap():
    """The full run's beam levels sit almost on one point: their labels keep a gap, so that "4" and
    "8" side by side do not read as "48"."""
    rows = [
        {"model": "beam-smeared", "level": lev, "wall_time_s": 0.014 * (1 + 0.03 * k), "error_pct": 0.146}
        for k, lev in enumerate((1, 2, 4, 8, 16))
    ]
    rows += [{"model": "vp", "level": 1, "wall_time_s": 3e-4, "error_pct": 6.0, "pareto": True}]
    fig, ax = plots.pareto(rows, "tip_sag_mm", "solid (converged)")
    figstyle.check_figure(fig)
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    g = 1.0 * fig.dpi / 72.0
    boxes = [t.get_window_extent(r) for t in ax.texts]
    for i in range(len(boxes)):
        for j in range(i + 1, len(boxes)):
            a, b = boxes[i], boxes[j]
            near = a.x0 - g < b.x1 and b.x0 - g < a.x1 and a.y0 - g < b.y1 and b.y0 - g < a.y1
            assert not near, (ax.texts[i].get_text(), ax.texts[j].get_text())


def test_actuated_pareto_front_is_over_the_models_that_solved_every_scene():
    """A model that failed somewhere is never on the front and does not hide the others from it."""
    from types import SimpleNamespace

    from validation.studies.speed import actuated_pareto

    def row(model, t, e, ok=True):
        return {
            "model": model,
            "tip_error_pct": e,
            "wall_time_s": t,
            "converged": ok,
            "first_call_s": t,
            "repeats": 3,
            "timing": "warm",
            "machine": "m",
        }

    rows = [
        row("fast-but-failing", 0.001, 0.1),
        row("fast-but-failing", 0.001, 0.1, ok=False),
        row("mid", 0.01, 1.0),
        row("slow-exact", 0.1, 0.2),
        row("dominated", 0.2, 5.0),
    ]
    out = {r["level"].split(" (")[0]: r for r in actuated_pareto(SimpleNamespace(tables={"tip_errors": rows}))}
    assert not out["fast-but-failing"]["pareto"] and out["fast-but-failing"]["failures"] == 1
    assert out["mid"]["pareto"] and out["slow-exact"]["pareto"]  # not hidden by the failing model
    assert not out["dominated"]["pareto"]


def test_pareto_has_no_minor_tick_labels_to_collide():
    from validation import plots

    rows = [
        {"model": "vp", "level": lv, "wall_time_s": t, "error_pct": e, "error_pct_plotted": e, "pareto": True}
        for lv, t, e in ((1, 0.0025, 3.0), (2, 0.005, 1.0), (4, 0.02, 0.3))
    ]
    fig, ax = plots.pareto(rows, "f1_hz", reference="test")
    fig.canvas.draw()
    assert not [t.get_text() for t in ax.xaxis.get_minorticklabels() if t.get_text()]
