"""The actuated dynamics study: tables, errors against the reference row, the verdict, the figures."""

from __future__ import annotations

import math

import numpy as np
import pytest

from validation import figstyle
from validation.plots_dynamics import (
    UNSTABLE,
    dynamics_frequencies,
    dynamics_frequency_errors,
    dynamics_pareto,
    dynamics_steps,
)
from validation.studies import Context
from validation.studies import actuated_dynamics as ad
from validation.studies.actuated_dynamics_points import eigen_stability, step_rows

# --- synthetic records ---------------------------------------------------------------------------


def shape(direction: int, n_disks: int = 8) -> list:
    s = np.zeros((n_disks, 3))
    s[:, direction] = np.linspace(0.1, 1.0, n_disks) ** 2
    return s.tolist()


def modal(freqs, dirs, stable=True):
    return {
        "converged": True,
        "frequencies_hz": list(freqs),
        "labels": ["bending-x" if d == 0 else "bending-y" for d in dirs],
        "mode_shapes": [shape(d) for d in dirs],
        "stable": stable,
        "n_unstable": 0 if stable else 1,
        "max_growth_rate_per_s": 0.0 if stable else 700.0,
        "stability_source": "test",
        "wall_time_s": 0.01,
        "dofs": 16,
    }


def freq_table(paper_off_pct: float, coupled_off_pct: float = 2.0, unstable_paper_at=()):
    """Frequency rows of rod 2-2 at 0, 10, 30 N: the reference 9 and 10 Hz; the paper contact off by
    ``paper_off_pct`` at 30 N (1 % below), the coupled contact by ``coupled_off_pct`` everywhere."""
    pts, recs = [], []
    for t in (0.0, 10.0, 30.0):
        rod = "2-2" if t else "-"
        base = {"rod": rod, "tension_n": t}
        pts.append({**base, "model": "rods", "holes": "free"})
        recs.append(modal([9.0, 10.0], [0, 1]))
        pts.append({**base, "model": "rods", "holes": "tied"})
        recs.append(modal([9.1, 10.1], [0, 1]))
        e = paper_off_pct if t == 30 else 1.0
        pts.append({**base, "model": "vp", "contact": "paper", "subsegments": 1, "holes": "tied"})
        recs.append(modal([9.0 * (1 + e / 100), 10.0 * (1 + e / 100)], [0, 1], stable=t not in unstable_paper_at))
        pts.append({**base, "model": "vp", "contact": "coupled", "subsegments": 1, "holes": "free"})
        recs.append(modal([9.0 * (1 + coupled_off_pct / 100), 10.0 * (1 - coupled_off_pct / 100)], [0, 1]))
    return ad.frequency_rows(pts, recs, ("2-2",), (0.0, 10.0, 30.0))


# --- frequency rows and errors ---------------------------------------------------------------------


def test_frequency_rows_have_the_columns_and_errors_against_the_reference_row():
    rows = freq_table(18.0)
    cols = {"rod", "tension_n", "model", "f1_hz", "f2_hz", "f1_ref_hz", "f1_error_pct", "max_abs_error_pct"}
    cols |= {"f12_max_abs_error_pct", "stable", "stability_source", "wall_time_s", "max_abs_error_vs_tied_pct"}
    assert all(cols <= set(r) for r in rows)
    assert {r["model"] for r in rows} == {
        ad.REFERENCE,
        "rods, tied holes",
        "VP paper contact, n=1",
        "VP coupled contact, n=1",
    }
    ref = [r for r in rows if r["model"] == ad.REFERENCE]
    assert all(r["max_abs_error_pct"] == 0 for r in ref)
    p30 = next(r for r in rows if r["model"].startswith("VP paper") and r["tension_n"] == 30)
    assert p30["f1_error_pct"] == pytest.approx(18.0) and p30["f2_error_pct"] == pytest.approx(18.0)
    assert p30["max_abs_error_vs_tied_pct"] == pytest.approx((10.0 * 1.18 / 10.1 - 1) * 100)  # the worse mode
    c = next(r for r in rows if r["model"].startswith("VP coupled") and r["tension_n"] == 10)
    assert c["f1_error_pct"] == pytest.approx(2.0) and c["f2_error_pct"] == pytest.approx(-2.0)
    assert c["max_abs_error_pct"] == pytest.approx(2.0)


def test_modes_are_matched_by_shape_not_by_index():
    """Under tension the models order their modes differently: the VP's lower mode bends in y,
    the reference's in x; the error is taken against the mode of the same shape."""
    pts = [
        {"rod": "2-2", "tension_n": 30.0, "model": "rods", "holes": "free"},
        {"rod": "2-2", "tension_n": 30.0, "model": "vp", "contact": "coupled", "subsegments": 1, "holes": "free"},
    ]
    recs = [modal([8.3, 9.7], [0, 1]), modal([9.4, 10.1], [1, 0])]
    vp = next(r for r in ad.frequency_rows(pts, recs, ("2-2",), (30.0,)) if r["model"].startswith("VP"))
    assert vp["f1_ref_hz"] == 9.7 and vp["f2_ref_hz"] == 8.3
    assert vp["f2_error_pct"] == pytest.approx((10.1 / 8.3 - 1) * 100)
    assert vp["min_mac"] == pytest.approx(1.0)


def test_eigen_stability_flags_complex_pairs_and_negative_eigenvalues():
    ok = eigen_stability([100.0, 400.0, 900.0])
    assert ok["stable"] and ok["n_unstable"] == 0 and ok["max_growth_rate_per_s"] == 0
    lam = 4e4 + 3e4j  # omega^2 complex: flutter, growth |Im sqrt(lam)|
    fl = eigen_stability([100.0, lam, np.conj(lam)])
    assert not fl["stable"] and fl["n_complex"] == 2 and fl["n_unstable"] == 1
    assert fl["max_growth_rate_per_s"] == pytest.approx(abs(np.sqrt(lam).imag))
    neg = eigen_stability([-25.0, 100.0])
    assert not neg["stable"] and neg["n_negative"] == 1 and neg["max_growth_rate_per_s"] == pytest.approx(5.0)


# --- the verdict follows the numbers ---------------------------------------------------------------


def test_paper_contact_18_percent_off_gives_the_coupled_verdict():
    v = ad.verdict(freq_table(18.0))
    assert v["trusted_contact"] == "coupled"
    assert v["trusted_up_to_n"] == 30.0
    paper = next(r for r in v["rows"] if r["contact"] == "paper")
    assert paper["trusted_up_to_n"] == 10.0 and paper["f12_max_abs_error_pct"] == pytest.approx(18.0)
    assert "coupled contact" in v["text"] and "18" in v["text"] and "up to 10 N" in v["text"]


def test_verdict_turns_when_the_coupled_contact_is_the_one_off():
    v = ad.verdict(freq_table(paper_off_pct=1.5, coupled_off_pct=9.0))
    assert v["trusted_contact"] == "paper"
    coupled = next(r for r in v["rows"] if r["contact"] == "coupled")
    assert coupled["trusted_up_to_n"] is None
    assert "not within 5 % even at the lowest tension" in v["text"]


def test_an_unstable_linearisation_is_not_trusted_whatever_its_numbers():
    v = ad.verdict(freq_table(paper_off_pct=1.0, coupled_off_pct=3.0, unstable_paper_at=(10.0,)))
    paper = next(r for r in v["rows"] if r["contact"] == "paper")
    assert paper["trusted_up_to_n"] == 0.0 and paper["unstable_points"] == 1 and "2-2 10 N" in paper["unstable_at"]
    assert v["trusted_contact"] == "coupled"


def test_no_reference_no_verdict():
    rows = [r for r in freq_table(18.0)]
    for r in rows:
        r["max_abs_error_pct"] = r["f12_max_abs_error_pct"] = None
    v = ad.verdict(rows)
    assert v["trusted_contact"] is None and v["text"].startswith("No verdict")


# --- step rows -------------------------------------------------------------------------------------


def step_rec(fd, xf, os_pct, t_end=0.5, shift=0.0):
    t = np.arange(0, t_end + 1e-9, 1e-3)
    x = -4.7 + (xf + 4.7) * (1 - np.cos(2 * math.pi * fd * (t - shift)))
    tip = np.zeros((t.size, 3))
    tip[:, 0] = x * 1e-3
    return {
        "converged": True,
        "metrics": {
            "x_initial": -4.7,
            "final_value": xf,
            "final_value_method": "centre of oscillation (mean over 4 periods)",
            "step_size": xf + 4.7,
            "overshoot_pct": os_pct,
            "peak_time_s": 0.5 / fd,
            "dominant_frequency_hz": fd,
            "decay_rate_per_s": 0.0,
            "settling_time_s": math.inf,
            "settled": False,
            "settling_note": "undamped model: never settles",
        },
        "t_s": t.tolist(),
        "tip_m": tip.tolist(),
        "disk_x_m": tip[:, :1].tolist(),
        "t_end_s": t_end,
        "wall_time_s": 2.0,
        "runtime_per_simulated_s": 4.0,
    }


def step_fixture():
    pts = [
        {"model": "rods", "case": "rod11-10N", "mu": 0.0, "holes": "free"},
        {"model": "vp", "case": "rod11-10N", "mu": 0.0, "contact": "paper", "subsegments": 1},
        {"model": "vp", "case": "rod11-10N", "mu": 0.0, "contact": "coupled", "subsegments": 1},
        {"model": "vp", "case": "rod11-10N", "mu": 0.22, "contact": "coupled", "subsegments": 1},
    ]
    recs = [step_rec(9.0, 27.0, 100.0), step_rec(9.45, 26.0, 98.0), step_rec(9.0, 27.0, 100.0, shift=0.002), None]
    recs[3] = step_rec(9.1, 26.5, 80.0)
    recs[0]["runtime_per_simulated_s"] = 20.0
    recs[1]["runtime_per_simulated_s"] = 0.15
    return step_rows(pts, recs)


def test_step_rows_errors_against_the_reference_run():
    rows, traj = step_fixture()
    ref, paper, coupled, friction = rows
    assert ref["final_error_pct"] == 0 and ref["frequency_error_pct"] == 0 and ref["step_error_pct"] == 0
    assert paper["frequency_error_pct"] == pytest.approx(5.0)
    assert paper["final_error_pct"] == pytest.approx(-1 / 31.7 * 100)
    assert paper["overshoot_error_pp"] == pytest.approx(-2.0)
    # the coupled record is the reference 2 ms late: an RMS difference of sqrt(2) sin(pi f 2 ms) of the
    # step over whole periods (7.99 %); over the first period's samples 7.96 %, the 0.5 s record 7.98 %
    shifted = math.sqrt(2) * math.sin(math.pi * 9.0 * 0.002) * 100
    assert coupled["step_error_pct"] == pytest.approx(shifted, rel=1e-2)
    assert coupled["trajectory_rms_error_pct"] == pytest.approx(shifted, rel=3e-3)
    assert coupled["frequency_error_pct"] == 0 and coupled["final_error_pct"] == 0
    assert coupled["step_error_pct"] < paper["trajectory_rms_error_pct"]
    # the run with friction has no reference (the rods transient is frictionless): no errors, not zeros
    assert friction["final_error_pct"] is None and friction["frequency_error_pct"] is None
    assert set(traj) == {f"{r['model']}|rod11-10N|{r['mu']}" for r in rows}


def test_verdict_reports_the_step_errors_of_its_variant():
    rows, _ = step_fixture()
    v = ad.verdict(freq_table(18.0), rows)
    paper = next(r for r in v["rows"] if r["contact"] == "paper")
    assert paper["step_max_abs_frequency_error_pct"] == pytest.approx(5.0)
    assert "step responses" in v["text"]


# --- figures from fixtures -------------------------------------------------------------------------


def test_frequency_figures_mark_unstable_points_and_pass_the_style_check():
    rows = freq_table(18.0, unstable_paper_at=(30.0,))
    fig, axs = dynamics_frequencies(rows)
    figstyle.check_figure(fig)
    assert len(axs) == 1
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert ad.REFERENCE in legend and UNSTABLE in legend and "VP paper contact, n=1" in legend
    xs = [x for ln in axs[0].lines if ln.get_marker() == "X" for x in ln.get_xdata()]
    assert xs == [30.0, 30.0]  # both modes of the unstable point, drawn as failed markers at 30 N
    fig, axs = dynamics_frequency_errors(rows, tol_pct=5.0)
    figstyle.check_figure(fig)
    ax = axs[0]
    assert ax.get_yscale() == "log"
    ys = np.concatenate([ln.get_ydata() for ln in ax.lines if ln.get_label() != "5 % (verdict threshold)"])
    assert np.all(ys > 0)
    paper = next(ln for ln in ax.lines if ln.get_label() == "VP paper contact, n=1")
    assert list(paper.get_xdata()) == [0.0, 10.0]  # the unstable 30 N point is not drawn as data


def test_step_and_pareto_figures():
    rows, traj = step_fixture()
    fig, axs = dynamics_steps(rows, traj)
    figstyle.check_figure(fig)
    assert len(axs) == 2  # (rod11-10N, mu 0) and (rod11-10N, mu 0.22)
    assert len(axs[0].lines) == 3 and len(axs[1].lines) == 1
    fig, axs = dynamics_pareto([r for r in rows if r["mu"] == 0])
    figstyle.check_figure(fig)
    assert axs[0].get_xscale() == "log" and axs[0].get_yscale() == "log"
    ref = [ln for ln in axs[0].lines if ln.get_label().startswith(ad.REFERENCE)]
    assert len(ref) == 1 and ref[0].get_xdata()[0] == 20.0
    pts = [ln for ln in axs[0].lines if ln.get_label() == "VP paper contact, n=1"]
    assert list(pts[0].get_xdata()) == [0.15] and pts[0].get_ydata()[0] == pytest.approx(5.0)


# --- the study on a tiny grid ----------------------------------------------------------------------


def tiny(monkeypatch, rods: bool):
    monkeypatch.setattr(ad, "QUICK_RODS", ("1-1",))
    monkeypatch.setattr(ad, "QUICK_TENSIONS_N", (0.0, 10.0))
    monkeypatch.setattr(ad, "QUICK_STEP_T_END_S", 0.12)
    monkeypatch.setattr(ad, "QUICK_RODS_ELEMENTS", 2)
    monkeypatch.setattr(ad, "QUICK_STEP_RODS_ELEMENTS", 2)
    if not rods:
        monkeypatch.setattr(ad, "_rods_can", lambda capability: False)


@pytest.fixture(scope="module")
def tiny_cache(tmp_path_factory):
    """One point cache for the two tiny studies: their VP points (same parameters) are computed
    once and read back from their JSON records by the other (each test alone computes them)."""
    return tmp_path_factory.mktemp("actuated_dynamics_cache")


def test_study_vp_only_without_the_rods_reference(monkeypatch, tiny_cache):
    tiny(monkeypatch, rods=False)
    res = ad.run(Context(quick=True, cache_dir=tiny_cache))
    freq = res.tables["frequencies"]
    assert {r["model"] for r in freq} == {"VP paper contact, n=1", "VP coupled contact, n=1", "beam (straight pose)"}
    assert all(r["converged"] for r in freq)
    assert all(r["max_abs_error_pct"] is None for r in freq)  # no reference, no error
    vp0 = [r for r in freq if r["model"].startswith("VP") and r["tension_n"] == 0]
    # the default lumping (tributary, geometry masses): 9.20 Hz, the beam's 9.20 Hz (8.84 Hz with Table 1's)
    assert all(9.1 < r["f1_hz"] < 9.3 and r["stable"] and r["lumping"] == "tributary" for r in vp0)
    assert "verdict" not in res.tables and res.notes[0].startswith("No verdict")
    assert any("cannot compute modes" in s for s in res.skipped)
    steps = res.tables["step_responses"]
    assert [r["model"] for r in steps] == ["VP paper contact, n=1", "VP coupled contact, n=1"]
    assert all(r["converged"] and r["final_error_pct"] is None for r in steps)


def test_study_with_the_rods_reference_at_a_coarse_discretisation(monkeypatch, tiny_cache):
    tiny(monkeypatch, rods=True)
    res = ad.run(Context(quick=True, cache_dir=tiny_cache))
    freq = res.tables["frequencies"]
    ref = [r for r in freq if r["model"] == ad.REFERENCE]
    assert len(ref) == 2 and all(r["converged"] and r["max_abs_error_pct"] == 0 for r in ref)
    for r in freq:
        if r["model"].startswith("VP"):
            f_ref = next(x for x in ref if x["tension_n"] == r["tension_n"])
            assert r["f1_ref_hz"] in (f_ref["f1_hz"], f_ref["f2_hz"])
            assert r["f1_error_pct"] == pytest.approx((r["f1_hz"] / r["f1_ref_hz"] - 1) * 100)
    # at 0 N the reference is the beam model's 9.2 Hz to well within 1 %
    beam = next(r for r in freq if r["model"].startswith("beam"))
    assert abs(beam["f1_error_pct"]) < 1.0
    v = res.data.verdict
    assert v["trusted_contact"] in ("paper", "coupled") and res.notes[0] == v["text"]
    steps = {r["model"]: r for r in res.tables["step_responses"]}
    assert steps[ad.REFERENCE]["converged"] and steps[ad.REFERENCE]["frequency_error_pct"] == 0
    assert all(r["frequency_error_pct"] is not None for r in steps.values())


def test_a_friction_step_run_skips_the_energies_a_frictionless_one_keeps():
    """With friction no energy control applies, so the study's VP step run computes no energies
    (the coupled rods' energies cost 5-10x the integration); frictionless, they set the step."""
    from vp_model.design import prototype

    from validation.studies.actuated_dynamics_points import step_point

    base = {"kind": "step", "t_end": 0.05, "model": "vp", "case": "rod11-10N", "contact": "coupled"}
    recs = {mu: step_point({**base, "mu": mu, "holes": "tied", "subsegments": 1}, prototype()) for mu in (0.0, 0.22)}
    assert all(r["converged"] for r in recs.values())
    assert "energies off" in recs[0.22]["timing"] and "energy_balance_max_j" not in recs[0.22]
    assert "energies off" not in recs[0.0]["timing"] and recs[0.0]["energy_balance_max_j"] >= 0.0
