"""Figure tests of the actuated, stability, shape and friction charts (:mod:`validation.plots`).

Each renders its figure from a small hand-built fixture with the keys a study produces (no
study runs), checks it against the suite's figure rules (:func:`validation.figstyle.check_figure`)
and asserts what could go wrong: panels, legend entries, failed points drawn as the failed
marker on the axes edge (never at zero), log axes with positive data only.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from conftest import assert_png  # noqa: E402
from validation import figstyle, plots  # noqa: E402
from validation.studies.actuated import variant_label, vp_variants  # noqa: E402


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def _failed_lines(ax):
    return [ln for ln in ax.lines if ln.get_marker() == "X"]


def _legend_texts(ax):
    leg = ax.get_legend()
    return [t.get_text() for t in leg.get_texts()] if leg else []


# ---------------------------------------------------------------------------- actuated errors


def _tip_rows(cases, models, failed=()):
    rows = []
    for j, c in enumerate(cases):
        for k, m in enumerate(models):
            bad = (c, m) in failed
            rows.append(
                {
                    "case": c,
                    "gravity_m_s2": 9.81,
                    "mu": 0.0,
                    "model": m,
                    "converged": not bad,
                    "tip_error_mm": None if bad else 0.5 + k,
                    "tip_error_pct": None if bad else 0.2 * (k + 1) * (1.0 + j) ** (0.5 - 0.05 * k),
                }
            )
    return rows


FULL_MODELS = ["rods free (reference)", "rods tied"] + [variant_label(v) for v in vp_variants(quick=False)]


def test_actuated_errors_full_grid_split_into_panels(tmp_path):
    """18 series of the full run (with the --tol variant): panels by VP family, at most 8 series each,
    styles unique."""
    assert len(FULL_MODELS) - 1 == 18
    cases = ["rod22-5N", "rod22-10N", "rod22-30N"]
    failed = {("rod22-30N", "VP reg 0, n=1"), ("rod22-10N", "VP reg 0, n=2")}
    fig, axs = plots.actuated_errors(_tip_rows(cases, FULL_MODELS, failed), family="rod22")
    figstyle.check_figure(fig)
    panels = [ax for ax in fig.axes]
    assert len(panels) == 4
    by_model = {}
    for ax in panels:
        n = len([ln for ln in ax.lines if ln.get_label() and not ln.get_label().startswith("_")])
        assert n <= figstyle.MAX_SERIES_PER_AXES, (ax.get_title(), n)
        assert "rods tied" in _legend_texts(ax)
        assert ax.get_yscale() == "log"
        colours = []
        for ln in ax.lines:
            y = np.asarray(ln.get_ydata(), float)
            assert np.all(y[np.isfinite(y)] > 0)  # log axis: positive data only
            lab = ln.get_label()
            if ln.get_marker() == "X" or lab.startswith("_") or lab == "rods tied":
                continue
            assert ln.get_marker() != "X"  # the failed marker is kept for failed points
            colours.append(ln.get_color())
            by_model.setdefault(lab.split(" (not converged")[0], set()).add(
                (ln.get_color(), ln.get_marker(), ln.get_linestyle())
            )
        assert len(colours) == len(set(colours)), ax.get_title()  # no colour twice in a panel
    assert all(len(v) == 1 for v in by_model.values())  # a model looks the same in every panel
    assert len(by_model) == 17
    # failed points: the failed marker at the top edge, never at zero
    fails = [(ax, ln) for ax in panels for ln in _failed_lines(ax)]
    assert fails
    for ax, ln in fails:
        assert np.allclose(ln.get_ydata(), ax.get_ylim()[1])
        assert not np.any(np.asarray(ln.get_ydata(), float) == 0)
    fig.savefig(tmp_path / "a.png")
    assert_png(tmp_path / "a.png")


def test_actuated_errors_single_tension_is_a_dot_plot():
    """One tension (the quick run's rod11-30N): one row per model, tension in the title."""
    models = ["rods tied"] + [variant_label(v) for v in vp_variants(quick=True)]
    rows = _tip_rows(["rod11-30N"], models, failed={("rod11-30N", "VP reg 0, n=1")})
    fig, axs = plots.actuated_errors(rows, family="rod11")
    figstyle.check_figure(fig)
    assert len(fig.axes) == 2  # paper contact, coupled contact
    assert "T = 30 N" in fig.get_suptitle()
    labels = [t.get_text() for ax in fig.axes for t in ax.get_yticklabels()]
    assert set(models) <= set(labels)
    for ax in fig.axes:
        assert ax.get_xscale() == "log"
        xs = np.concatenate([np.asarray(ln.get_xdata(), float) for ln in ax.lines if ln.get_marker() != "X"])
        assert np.all(xs > 0)
        # no tension axis: the x axis is the error, not a 28.5-31.5 N range
        assert "tension" not in ax.get_xlabel()
    fails = [ln for ax in fig.axes for ln in _failed_lines(ax)]
    assert len(fails) == 1
    ax = fails[0].axes
    assert np.allclose(fails[0].get_xdata(), ax.get_xlim()[1])
    _assert_tick_labels_in_every_panel(fig, "x")


def _assert_tick_labels_in_every_panel(fig, axis):
    """Shared axes must not hide a panel's tick labels: every panel shows numbers on ``axis``."""
    fig.canvas.draw()
    for ax in fig.axes:
        labels = ax.get_xticklabels() if axis == "x" else ax.get_yticklabels()
        shown = [t.get_text() for t in labels if t.get_visible() and t.get_text()]
        assert shown, (ax.get_title(), axis)


def test_actuated_errors_every_panel_shows_its_tick_labels():
    """The dot plot shares x between its panels, the tension plot y between its columns: no panel
    may lose its tick labels to the sharing."""
    models = ["rods tied"] + [variant_label(v) for v in vp_variants(quick=True)]
    fig, _ = plots.actuated_errors(_tip_rows(["rod11-30N"], models), family="rod11")
    assert len(fig.axes) == 2
    _assert_tick_labels_in_every_panel(fig, "x")
    cases = ["rod22-5N", "rod22-10N", "rod22-30N"]
    fig, _ = plots.actuated_errors(_tip_rows(cases, FULL_MODELS), family="rod22")
    assert len(fig.axes) == 4
    _assert_tick_labels_in_every_panel(fig, "x")
    _assert_tick_labels_in_every_panel(fig, "y")


# ---------------------------------------------------------------------------- actuated shapes


def _shape(tip_x, n=8, length=0.24):
    z = np.linspace(length / n, length, n)
    return np.column_stack([tip_x * (z / length) ** 2, np.zeros(n), z])


def test_actuated_shapes_no_empty_panels_distinct_styles():
    cases = ["rod11-30N", "rod22-10N", "rod22-30N", "rod11-25N-rod22-5N"]
    labels = {
        "rods, free holes": 0.0,
        "rods, tied holes": 0.002,
        "VP, paper contact (reg 1e-3)": -0.008,
        "VP coupled, tied holes": 0.0015,
        "VP coupled, free holes": 0.0004,
    }
    shapes = {c: {lab: _shape(0.08 + d) for lab, d in labels.items()} for c in cases}
    shapes["rod22-10N"]["VP coupled, free holes"] = None  # not converged: left out
    fig, axs = plots.actuated_shapes(shapes, cases, title="Actuated shapes (g = 9.81 m/s$^2$, mu = 0)")
    figstyle.check_figure(fig)
    visible = [ax for ax in fig.axes if ax.get_visible()]
    assert len(visible) == 2 * len(cases)  # a shape and a deviation panel per case, none empty
    assert all(ax.lines for ax in visible)
    # one figure legend, every label once, free and tied holes told apart by line style
    (leg,) = fig.legends
    names = [t.get_text() for t in leg.get_texts()]
    assert sorted(names) == sorted(labels)
    handles = dict(zip(names, leg.legend_handles))
    for a, b in (("rods, free holes", "rods, tied holes"), ("VP coupled, free holes", "VP coupled, tied holes")):
        ha, hb = handles[a], handles[b]
        assert (ha.get_linestyle(), ha.get_color()) != (hb.get_linestyle(), hb.get_color())
    styles = {(h.get_color(), h.get_linestyle(), h.get_marker()) for h in handles.values()}
    assert len(styles) == len(labels)
    assert "same scale" in fig.get_suptitle()
    # the deviation panel of the paper contact: 8 mm at the tip
    dev = [ax for ax in visible if ax.get_ylabel().startswith("distance")][0]
    assert max(np.max(ln.get_ydata()) for ln in dev.lines) == pytest.approx(8.0, rel=1e-6)


# ---------------------------------------------------------------------------- zero-actuation sag


def test_static_shapes_sag_visible_with_stated_magnification():
    shapes = {"VP static, zero actuation": _shape(-0.0047), "beam FE, rods sliding": _shape(-0.0044)}
    fig, ax = plots.static_shapes(shapes, title="Zero actuation, sag under gravity: VP vs FE", aspect="stretch")
    figstyle.check_figure(fig)
    assert "exaggerated" not in ax.get_title()
    y0, y1 = ax.get_ylim()
    assert y1 - y0 < 10.0  # the 4.7 mm sag fills the axes, not a flat line on a +-80 mm axis
    notes = [t.get_text() for t in ax.texts]
    assert any("magnified" in t and "relative to z" in t for t in notes)
    assert "(mm)" in ax.get_xlabel() and "(mm)" in ax.get_ylabel()
    assert any("tip x = -4.70 mm" in t for t in _legend_texts(ax))


def test_static_shapes_large_deflection_keeps_equal_axes():
    fig, ax = plots.static_shapes({"rod11-30N": _shape(0.09)})
    figstyle.check_figure(fig)
    assert ax.get_aspect() == 1.0
    assert not ax.texts


# ---------------------------------------------------------------------------- stability


TENSION_ROWS = [
    {"rod": rod, "tension_n": t, "converged": ok, "tip_x_mm": x, "span_euler_load_n": 132.2}
    for rod, t, ok, x in (
        ("1-1", 10.0, True, 26.0),
        ("1-1", 100.0, True, 149.6),
        ("1-1", 300.0, True, 90.0),
        ("2-2", 10.0, True, -50.5),
        ("2-2", 100.0, True, -157.2),
        ("2-2", 300.0, False, -163.5),  # the last iterate of a failed solve: not a tip value
    )
]


def test_tension_sweep_failed_on_edge_and_no_line_across_euler_load():
    fig, ax = plots.tension_sweep(TENSION_ROWS)
    figstyle.check_figure(fig)
    assert "VP" in ax.get_title() and "mu = 0.22" in ax.get_title()
    (bad,) = _failed_lines(ax)
    y = np.asarray(bad.get_ydata(), float)
    assert np.allclose(y, ax.get_ylim()[1]) and not np.any(y == 0) and not np.any(np.isclose(y, -163.5))
    assert list(bad.get_xdata()) == [300.0]
    for ln in ax.lines:
        x = np.asarray(ln.get_xdata(), float)
        if ln.get_linestyle() in ("-", "--") and x.size > 1 and ln.get_marker() != "X":
            # consecutive finite points never straddle the Euler load
            for a, b in zip(x[:-1], x[1:]):
                if np.isfinite(a) and np.isfinite(b):
                    assert (a > 132.2) == (b > 132.2)
    assert len(set(_legend_texts(ax))) == len(_legend_texts(ax))


REG_ROWS = [
    {
        "tension_n": 30.0,
        "gravity_m_s2": g,
        "regularization": w,
        "converged": w > 0,
        "tip_change_mm_vs_smallest_converged": (math.nan if w == 0 else (0.0 if w == 1e-3 else 1.6 + g / 10)),
        "reference_regularization": 1e-3,
    }
    for g in (9.81, 0.0)
    for w in (0.0, 1e-3, 0.1)
]


def test_regularization_no_placeholder_points():
    fig, ax = plots.regularization(REG_ROWS)
    figstyle.check_figure(fig)
    assert ax.get_xscale() == "linear" and ax.get_yscale() == "log"
    lo = ax.get_ylim()[0]
    for ln in ax.lines:
        y = np.asarray(ln.get_ydata(), float)
        if ln.get_marker() == "X":
            assert np.allclose(y, lo)  # on the bottom edge of the axes
        elif np.asarray(ln.get_xdata()).size and ln.get_linestyle() != ":":
            finite = y[np.isfinite(y)]
            assert finite.size and np.all(finite > 1e-3)  # no 1e-12 placeholders
    assert len(_failed_lines(ax)) == 2
    ticks = [t.get_text() for t in ax.get_xticklabels()]
    assert ticks == ["0", "0.001", "0.1"]
    assert any("reference weight 0.001" in t for t in _legend_texts(ax))
    assert "1e-12" not in ax.get_xlabel()


def test_straight_starts_readable_text_and_labelled_colourbar():
    rows = [
        {"case": c, "beta0_per_m": b, "solve": s, "converged": not (c == "rod22-10N" and b < 0), "newton_iterations": n}
        for c, n in (("zero-actuation", 2), ("rod11-10N", 7), ("rod22-10N", 7))
        for b in (-1e-3, 0.0, 1e-6)
        for s in ("auto", "spatial")
    ]
    fig, ax = plots.straight_starts(rows)
    figstyle.check_figure(fig)
    cbar = [a for a in fig.axes if a is not ax]
    assert cbar and "(-)" in cbar[0].get_ylabel()
    im = ax.images[0]
    for t in ax.texts:
        if t.get_text() in ("2", "7"):
            x, y = t.get_position()
            rgba = im.cmap(im.norm(im.get_array()[int(round(y)), int(round(x))]))
            lum = 0.2126 * rgba[0] + 0.7152 * rgba[1] + 0.0722 * rgba[2]
            colour = matplotlib.colors.to_rgb(t.get_color())
            assert (sum(colour) < 1.5) == (lum > 0.45)  # dark text on light cells, light on dark
    assert sum(t.get_text() == "FAIL" for t in ax.texts) == 2
    assert all(t.get_fontsize() >= figstyle.MIN_FONT_PT for t in ax.texts)


# ---------------------------------------------------------------------------- friction


def test_friction_figures_through_the_style():
    rows = [
        {
            "iteration": i,
            "paper_T11_pct": 30.0 / 4**i,
            "paper_T22_pct": 40.0 / 8**i,
            "fitted_T11_pct": 0.0 if i == 10 else 28.0 / 4**i,
            "fitted_T22_pct": 0.0 if i == 10 else 38.0 / 8**i,
            "predicted_T11_pct": 0.0 if i == 10 else 9.0 / 16**i,
            "predicted_T22_pct": 0.0 if i == 10 else 90.0 / 2**i,
        }
        for i in range(1, 11)
    ]
    res = SimpleNamespace(tables={"table2": rows}, data=SimpleNamespace(mu={"T11": 1.66, "T22": 0.218}))
    fig, ax = plots.friction_table2(res)
    figstyle.check_figure(fig)
    assert len(_legend_texts(ax)) == 6
    for ln in ax.lines:
        y = np.asarray(ln.get_ydata(), float)
        assert np.all(y[np.isfinite(y)] > 1e-13)  # no 1e-14 floor for the zero at iteration 10
    crow = [
        {"column": col, "mu": mu, "contraction_ratio": r, "verdict": v}
        for col, mu, r, v in (
            ("T11", 0.0, 0.0, "no friction: one contact solve"),
            ("T11", 0.5, 0.06, "contracting"),
            ("T11", 4.0, 0.08, "contracting"),
            ("T22", 0.5, 0.1, "contracting"),
            ("T22", 4.0, 1.0, "not contracting"),
        )
    ]
    fig, ax = plots.friction_contraction(crow)
    figstyle.check_figure(fig)
    (bad,) = _failed_lines(ax)
    assert list(bad.get_ydata()) == [1.0] and list(bad.get_xdata()) == [4.0]
    assert "VP" in ax.get_title()


def test_regularization_several_reference_weights_one_legend_entry():
    """The full run: lines whose weight-0 solve fails are measured against their smallest converged
    weight, so there are several reference weights; one legend entry names them all (not three
    identical grey entries), and the lines come first in the legend."""
    rows = []
    for t, ref in ((1.0, 0.0), (10.0, 1e-8), (30.0, 1e-4)):
        for w in (0.0, 1e-8, 1e-4, 1e-3):
            ok = w >= ref
            rows.append(
                {
                    "tension_n": t,
                    "gravity_m_s2": 9.81,
                    "regularization": w,
                    "converged": ok,
                    "tip_change_mm_vs_smallest_converged": (0.0 if w == ref else 1e-3 * (1 + w * 1e4)) if ok else None,
                    "reference_regularization": ref,
                }
            )
    fig, ax = plots.regularization(rows)
    figstyle.check_figure(fig)
    names = _legend_texts(ax)
    refs = [n for n in names if n.startswith("reference weight")]
    assert len(refs) == 1 and "0, 1e-08, 0.0001" in refs[0]
    assert len([ln for ln in ax.lines if ln.get_linestyle() == ":"]) == 3  # still a guide at each
    first_guide = min(i for i, n in enumerate(names) if n.startswith(("solve failed", "reference weight")))
    assert all(n.startswith("T = ") for n in names[:first_guide]) and first_guide == 3


def test_curvatures_split_into_panels_with_the_model_in_the_title():
    """Eight subsegments of the full run's dynamics: two panels of four (no yellow, <= 8 series an
    axes), the title names the model and the case."""
    t = np.linspace(0, 2.5, 200)
    beta = np.column_stack([np.sin(10 * t) * (8 - i) / 8 for i in range(8)])
    title = "VP dynamic simulation, rod11-10N: beta curvature of each subsegment against time (Figs. 8-10)"
    fig, axs = plots.curvatures(t, beta, title=title)
    figstyle.check_figure(fig)
    assert len(axs) == 2
    for ax in axs:
        assert len(ax.lines) == 4
        assert figstyle.PALETTE[6] not in {ln.get_color() for ln in ax.lines}
        names = _legend_texts(ax)
        assert len(names) == len(set(names)) == 4
    assert [ln.get_label() for ln in axs[1].lines] == [f"beta_{i}" for i in range(5, 9)]
    assert "VP dynamic" in fig._suptitle.get_text() and "rod11-10N" in fig._suptitle.get_text()
