"""Cost against robot size (issue 25): the exponent fit, the design scaler, the study's rows and
its chart (validation.studies.scaling, validation.report_scaling).  No timing is asserted."""

from __future__ import annotations

import json

import numpy as np
import pytest

from vp_model.design import prototype
from vp_model.results import InputError

from validation import figstyle
from validation.studies import Context
from validation.studies.scaling import (
    GRIDS,
    ExponentFit,
    ScalingData,
    ScalingRow,
    axes_of,
    compute,
    fit_exponent,
    fits_of,
    grid,
    run,
)
from validation.studies.scaling_points import SEGMENT_LENGTH_M, point, scaled_design

# --- the fit ---------------------------------------------------------------------------------------


def test_fit_recovers_a_known_exponent_exactly():
    n = np.array([10, 40, 160, 640, 2560])
    f = fit_exponent(n, 2.5e-5 * n**1.7, model="m", axis="disks")
    assert f.p == pytest.approx(1.7, abs=1e-12) and f.p_top == pytest.approx(1.7, abs=1e-12)
    assert f.c_s == pytest.approx(2.5e-5, rel=1e-10) and f.r2 == pytest.approx(1.0, abs=1e-12)
    assert (f.n_min, f.n_max, f.points) == (10, 2560, 5)


def test_fit_with_noise_and_a_fixed_overhead():
    n = np.geomspace(100, 1e5, 7)
    noise = np.array([1.03, 0.97, 1.02, 0.98, 1.01, 0.99, 1.0])  # +-3 %, deterministic
    f = fit_exponent(n, 1e-7 * n**3 * noise)
    assert abs(f.p - 3.0) < 0.02
    # a fixed cost flattens the slope below the asymptotic one, and the top pair sees it least
    t = 0.05 + 1e-6 * n
    g = fit_exponent(n, t)
    assert 0 < g.p < g.p_top < 1.0
    assert g.p_top == pytest.approx(np.log(t[-1] / t[-2]) / np.log(n[-1] / n[-2]), rel=1e-12)


@pytest.mark.parametrize(
    "n,t",
    [([10, 10], [1.0, 2.0]), ([10, 0], [1.0, 2.0]), ([10, 20], [1.0, -2.0]), ([10, 20], [1.0, np.nan])],
)
def test_fit_refuses_what_has_no_log_log_slope(n, t):
    with pytest.raises(InputError):
        fit_exponent(n, t)


# --- the scaled designs ----------------------------------------------------------------------------


@pytest.mark.parametrize("disks,segments", [(4, 2), (16, 3), (64, 1)])
def test_scaled_design_has_the_requested_disks_and_the_prototypes_mass_per_length(disks, segments):
    d = scaled_design(disks, segments)
    p = prototype()
    assert d.n_segments == segments and d.n_disks == disks * segments
    assert all(s.n_disks == disks for s in d.segments)
    assert d.length_m == pytest.approx(SEGMENT_LENGTH_M * segments, rel=1e-12)
    assert len(d.rods) == 3 * segments
    # disk thickness per length (so disk mass per length) is the prototype's
    thick = sum(s.n_disks * s.disk.thickness_m for s in d.segments) / d.length_m
    ref = sum(s.n_disks * s.disk.thickness_m for s in p.segments) / p.length_m
    assert thick == pytest.approx(ref, rel=1e-12)
    assert all(s.disk.thickness_m < s.disk_spacing_m for s in d.segments)
    if (disks, segments) == (4, 2):  # the prototype's geometry, without Table 1's printed masses
        assert np.allclose(d.disk_arc_lengths_m, p.disk_arc_lengths_m, rtol=0, atol=1e-15)
        assert all(s.published_disk_mass_kg is None for s in d.segments)


@pytest.mark.parametrize(
    "args,field", [((0, 2), "disks_per_segment"), ((4, 0), "segments"), ((4.0, 2), "disks_per_segment")]
)
def test_scaled_design_refuses_bad_sizes(args, field):
    with pytest.raises(InputError) as e:
        scaled_design(*args)
    assert e.value.field == field


def test_grid_points_are_unique_and_sized_per_model():
    pts = grid("report")
    keys = [(p["model"], p["disks_per_segment"], p["segments"], p["subsegments"]) for p in pts]
    assert len(keys) == len(set(keys))
    assert all(p["subsegments"] == 1 for p in pts if not p["model"].startswith("vp"))
    assert max(p["disks_per_segment"] for p in pts if p["model"] == "solid") == GRIDS["report"][3]
    assert axes_of(4, 2, 1, "vp-paper") == ("disks", "segments", "subsegments")
    assert axes_of(4, 2, 1, "rods") == ("disks", "segments")
    with pytest.raises(InputError):
        point("rods", 4, 2, 2)
    with pytest.raises(InputError):
        grid("huge")


# --- the study -------------------------------------------------------------------------------------


def test_study_on_the_two_smallest_sizes_rows_grow_with_size():
    timing = dict(repeats=1, budget_s=None, backend="numpy")  # the VP's numpy path: no compilation
    pts = [point(m, n, 2, 1, **timing) for m in ("vp-paper", "vp-coupled", "beam") for n in (4, 8)]
    pts += [point("vp-paper", 4, 2, 2, **timing)]
    data, errors = compute(pts)
    assert not errors, errors
    by = {(r.model, r.disks_per_segment, r.subsegments): r for r in data.rows}
    assert len(by) == len(pts)
    for m in ("vp-paper", "vp-coupled", "beam"):
        small, big = by[(m, 4, 1)], by[(m, 8, 1)]
        assert big.n > small.n and big.n_disks == 2 * small.n_disks == 16
        assert small.converged and big.converged and small.median_s > 0 and small.repeats == 1
    # planar load (rod 1-1 in the x-z plane, gravity along -x): the paper contact's n is one beta per arc
    assert by[("vp-paper", 4, 1)].n == 8 and by[("vp-paper", 8, 1)].n == 16 and by[("vp-paper", 4, 2)].n == 16
    assert by[("vp-paper", 4, 1)].path == "planar"
    # the coupled contact adds the rods' coordinates, span lengths and multipliers
    assert by[("vp-coupled", 4, 1)].n > 10 * by[("vp-paper", 4, 1)].n
    fits = {(f.model, f.axis) for f in data.fits}
    assert ("vp-paper", "disks") in fits and ("vp-paper", "subsegments") in fits and ("beam", "disks") in fits


def test_study_is_skipped_in_quick_mode(tmp_path):
    res = run(Context(quick=True, cache_dir=tmp_path))
    assert not res.tables and res.data is None
    assert any("--quick" in s for s in res.skipped)


def test_bench_json_on_one_model(tmp_path, capsys):
    from validation.bench.__main__ import main

    out = tmp_path / "s.json"
    assert main(["scaling", "--quick", "--repeat", "1", "--models", "vp-paper", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "machine:" in text and "numpy" in text and "median ms" in text
    rec = json.loads(out.read_text())
    assert {r["model"] for r in rec["rows"]} == {"vp-paper"} and rec["fits"] and not rec["errors"]
    assert {f["axis"] for f in rec["fits"]} == {"disks", "segments", "subsegments"}


# --- the chart -------------------------------------------------------------------------------------


def _row(model, n, ms, disks=4, segments=2, sub=1, converged=True):
    return ScalingRow(
        model,
        disks,
        segments,
        sub,
        disks * segments,
        n,
        ms * 1e-3,
        ms * 2e-3,
        3,
        converged,
        3,
        "planar",
        0.0,
        "test CPU",
        axes_of(disks, segments, sub, model),
    )


def test_chart_one_line_per_model_with_its_slope_and_failed_points_marked():
    from validation.report_scaling import scaling_chart

    rows = [_row("vp-paper", 8 * k, 1.0 * k**2, disks=4 * k) for k in (1, 2, 4)]
    rows += [_row("rods", 200 * k, 50.0 * k, disks=4 * k, converged=k != 4) for k in (1, 2, 4)]
    rows += [_row("vp-coupled", 130 * k, 6.0 * k**3, sub=k) for k in (1, 2)]
    data = ScalingData(tuple(rows), tuple(fits_of(rows)), "test CPU")
    fig = scaling_chart(data)
    figstyle.check_figure(fig)
    assert len(fig.axes) == 2  # disks, subsegments: the axes with two sizes or more (segments has one)
    disks_ax = fig.axes[0]
    names = [t.get_text() for t in disks_ax.get_legend().get_texts()]
    assert any(n.startswith("VP, paper contact (p = 2.00") for n in names)
    assert any(n.startswith("rods reference (p = ") for n in names) and "not converged" in names
    failed = [ln for ln in disks_ax.lines if ln.get_marker() == "X"]
    assert len(failed) == 1 and failed[0].get_xdata()[0] == 800 and failed[0].get_ydata()[0] == pytest.approx(200.0)
    sub_names = [t.get_text() for t in fig.axes[1].get_legend().get_texts()]
    assert any(n.startswith("VP, coupled contact (p = 3.00") for n in sub_names)
    assert not any(n.startswith("rods") for n in sub_names)  # the references have no subsegments
    for ax in fig.axes:
        assert ax.get_xscale() == ax.get_yscale() == "log"
        for ln in ax.lines:
            assert np.all(np.asarray(ln.get_ydata(), dtype=float) > 0)
    assert "test CPU" in fig._supxlabel.get_text()
    import matplotlib.pyplot as plt

    plt.close(fig)


def test_fit_dataclass_is_frozen():
    f = fit_exponent([1, 2], [1.0, 4.0])
    assert isinstance(f, ExponentFit) and f.p == pytest.approx(2.0)
    with pytest.raises(AttributeError):
        f.p = 3.0  # type: ignore[misc]
