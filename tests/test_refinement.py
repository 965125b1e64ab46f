"""A-posteriori tip error estimate and refinement to a tolerance (vp_model.refinement, vpfea static --tol)."""

import argparse
import json
import math

import numpy as np
import pytest

from vp_model import InputError, LoadCase, VPOptions, solve_static
from vp_model.refinement import (
    MAX_ORDER,
    ErrorEstimate,
    Tolerance,
    estimate_from_levels,
    solve_static_refined,
    warm_start,
)
from vp_model.results import to_strict_json

ROD = LoadCase(tensions_n={"1-1": 10.0})  # with gravity (the LoadCase default)
STRAIGHT = np.array([0.0, 0.0, 0.24])


# --- tolerances --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "text, pct, abs_m",
    [
        ("0.5%", 0.5, None),
        ("0.2mm", None, 2e-4),
        ("2e-4m", None, 2e-4),
        ("1%|0.2mm", 1.0, 2e-4),
        (" 0.2 mm | 1 % ", 1.0, 2e-4),
    ],
)
def test_tolerance_parse(text, pct, abs_m):
    t = Tolerance.parse(text)
    assert t.pct == pct and (t.abs_m is None if abs_m is None else t.abs_m == pytest.approx(abs_m, rel=1e-15))
    assert Tolerance.parse(t) is t


def test_tolerance_whichever_is_larger():
    t = Tolerance.parse("1%|0.2mm")
    assert t.allowed_m(0.010) == pytest.approx(2e-4)  # 1 % of 10 mm = 0.1 mm < 0.2 mm
    assert t.allowed_m(0.050) == pytest.approx(5e-4)  # 1 % of 50 mm = 0.5 mm > 0.2 mm
    assert Tolerance.parse("0.5%").allowed_m(-0.02) == pytest.approx(1e-4)
    assert Tolerance.parse("0.2mm").allowed_m(123.0) == pytest.approx(2e-4)
    assert "whichever is larger" in t.describe()


@pytest.mark.parametrize("bad", ["1", "abc", "-1%", "0%", "0mm", "1%|2%", "1mm|2m", "", "1e999%", "1 %%", 5, None])
def test_tolerance_refused_with_the_allowed_forms(bad):
    with pytest.raises(InputError) as e:
        Tolerance.parse(bad)
    assert e.value.field == "tol" and "'0.5%'" in str(e.value) and "'1%|0.2mm'" in str(e.value)


# --- Richardson on synthetic sequences ---------------------------------------------------------


def _sequence(p, levels=(1, 2, 4), C=(3e-3, -1e-3, 2e-3)):
    x_star = np.array([0.02, 0.001, 0.23])
    return x_star, np.array([x_star + np.asarray(C) * n**-p for n in levels])


def test_richardson_recovers_the_error_and_order_two_exactly():
    x_star, tips = _sequence(2.0)
    e = estimate_from_levels(tips, (1, 2, 4), STRAIGHT)
    assert isinstance(e, ErrorEstimate) and e.level == 4 and e.order_source == "fitted"
    assert e.order == pytest.approx(2.0, abs=1e-9) and e.order_fitted == pytest.approx(2.0, abs=1e-9)
    assert e.estimate_m == pytest.approx(np.linalg.norm(tips[-1] - x_star), rel=1e-9)
    assert e.estimate_pct == pytest.approx(e.estimate_m / np.linalg.norm(tips[-1] - STRAIGHT) * 100, rel=1e-12)
    two = estimate_from_levels(tips[:2], (1, 2), STRAIGHT)  # two levels: the nominal 2, exact here too
    assert two.order_source == "nominal" and two.estimate_m == pytest.approx(np.linalg.norm(tips[1] - x_star))


def test_a_slower_order_is_fitted_and_a_faster_one_capped():
    x_star, tips = _sequence(1.5)
    e = estimate_from_levels(tips, (1, 2, 4), STRAIGHT)
    assert e.order_source == "fitted" and e.order == pytest.approx(1.5, abs=1e-9)
    assert e.estimate_m == pytest.approx(np.linalg.norm(tips[-1] - x_star), rel=1e-9)
    x_star, tips = _sequence(3.0)
    capped = estimate_from_levels(tips, (1, 2, 4), STRAIGHT)  # capped at 2: larger than the true error
    true = np.linalg.norm(tips[-1] - x_star)
    assert capped.order == 2.0 and capped.order_fitted == pytest.approx(3.0) and "capped" in capped.note
    assert capped.estimate_m == pytest.approx(true * 7 / 3, rel=1e-9)  # (2^3 - 1) / (2^2 - 1)
    free = estimate_from_levels(tips, (1, 2, 4), STRAIGHT, max_order=MAX_ORDER)
    assert free.order_source == "fitted" and free.estimate_m == pytest.approx(true, rel=1e-9)


def test_out_of_range_order_and_round_off_fall_back_to_nominal():
    _, tips = _sequence(6.0)
    e = estimate_from_levels(tips, (2, 4, 8), STRAIGHT)
    assert e.order == 2.0 and e.order_source == "nominal" and "outside [1, 4]" in e.note
    flat = np.array([[0.01, 0.0, 0.2]] * 3) + np.array([[0, 0, 0], [1e-16, 0, 0], [0, 2e-16, 0]])
    e = estimate_from_levels(flat, (1, 2, 4), STRAIGHT)
    assert e.order_source == "nominal" and "round-off" in e.note and e.estimate_m < 1e-15


def test_estimate_from_levels_input_checks():
    _, tips = _sequence(2.0)
    for levels in ((1, 2), (1, 1, 2), (4, 2, 1), (1, 2.0, 4)):
        with pytest.raises(InputError):
            estimate_from_levels(tips if len(levels) == 3 else tips[:1], levels, STRAIGHT)
    with pytest.raises(InputError):
        estimate_from_levels(tips[:1], (1,), STRAIGHT)


# --- refinement on the prototype ---------------------------------------------------------------


def test_estimate_brackets_the_true_error_coupled(prototype):
    """Default (coupled) contact, gravity + rod 1-1 10 N.  Measured: level 2 is returned at 1 %
    (0.30 % estimated), the estimate 1.93x its distance from the n = 16 solve, 2.01x from the
    n = 8 solve (n = 8 is 16x closer to the limit than n = 2; the numpy n = 16 coupled solve
    takes ~2 s, so n = 8 here).  The n = 1 level is pre-asymptotic, so the nominal order
    overestimates: conservative."""
    opts = VPOptions(backend="numpy")
    r = solve_static_refined(prototype, ROD, opts, "1%")
    fine = solve_static(prototype, ROD, opts, subsegments=8).tip_position_m
    true = float(np.linalg.norm(r.result.tip_position_m - fine))
    assert r.met and r.estimate.level == 2 and r.estimate.levels == (1, 2)
    assert 1.0 * true <= r.estimate.estimate_m <= 2.5 * true
    assert r.estimate.estimate_pct < 1.0 and r.estimate.order_source == "nominal"
    # the returned result is that level's solve, carrying the estimate
    direct = solve_static(prototype, ROD, opts, subsegments=2)
    np.testing.assert_allclose(r.result.tip_position_m, direct.tip_position_m, rtol=0, atol=1e-12)
    rec = r.result.details["error_estimate"]
    assert rec["level"] == 2 and rec["met"] is True and rec["starts"] == ["cold", "cold"]
    json.dumps(to_strict_json(r.to_dict()))  # a plain JSON payload


def test_paper_contact_warm_start_and_three_level_estimate(prototype):
    """Paper contact (warm started): rods 1-1 25 N + 2-2 15 N at 0.5 % needs n = 4 (the order
    fitted from n = 1, 2, 4 is 2.1, capped at the nominal 2); measured estimate 1.09x the
    distance from the n = 16 solve."""
    load = LoadCase(tensions_n={"1-1": 25.0, "2-2": 15.0})
    opts = VPOptions(contact="paper", backend="numpy")
    r = solve_static_refined(prototype, load, opts, "0.5%")
    assert r.met and r.estimate.levels == (1, 2, 4) and r.estimate.estimate_pct < 0.5
    assert r.estimate.order == 2.0 and 1.9 < r.estimate.order_fitted < 2.3
    assert r.result.details["error_estimate"]["starts"] == ["cold", "warm", "warm"]
    cold = solve_static(prototype, load, opts, subsegments=4)  # the warm start finds the same equilibrium
    np.testing.assert_allclose(r.result.tip_position_m, cold.tip_position_m, rtol=0, atol=1e-10)
    assert r.result.iterations < cold.iterations
    fine = solve_static(prototype, load, opts, subsegments=16).tip_position_m
    true = float(np.linalg.norm(r.result.tip_position_m - fine))
    assert 1.0 * true <= r.estimate.estimate_m <= 1.5 * true


def test_paper_contact_estimate_against_n16(prototype):
    """Paper contact, gravity + rod 1-1 10 N: level 2 at 1 %, measured estimate 1.05x the
    distance from the n = 16 solve (this contact is in the asymptotic range from n = 1)."""
    opts = VPOptions(contact="paper", backend="numpy")
    r = solve_static_refined(prototype, ROD, opts, "1%")
    fine = solve_static(prototype, ROD, opts, subsegments=16).tip_position_m
    true = float(np.linalg.norm(r.result.tip_position_m - fine))
    assert r.met and r.estimate.level == 2
    assert 1.0 * true <= r.estimate.estimate_m <= 1.3 * true


def test_warm_start_repeats_each_arc():
    q = np.array([[1.0, 2.0], [3.0, 4.0]])
    np.testing.assert_array_equal(warm_start(q, 2), [[1, 2], [1, 2], [3, 4], [3, 4]])


def test_unmet_tolerance_says_so(prototype):
    r = solve_static_refined(prototype, ROD, VPOptions(contact="paper", backend="numpy"), "0.001%", max_subsegments=2)
    assert not r.met and r.estimate.level == 2 and r.estimate.estimate_pct > 0.001
    assert "NOT met" in r.message and "level 2" in r.message and "0.001 %" in r.message
    assert r.result.details["error_estimate"]["met"] is False


def test_absolute_tolerance_can_stop_earlier(prototype):
    """'1%|0.2mm': the larger part decides; 0.2 mm on a ~26 mm deflection is looser than 0.1 %."""
    opts = VPOptions(contact="paper", backend="numpy")
    r = solve_static_refined(prototype, ROD, opts, "0.001%|0.2mm")
    assert r.met and r.estimate.level == 2 and r.allowed_m == pytest.approx(2e-4)


@pytest.mark.parametrize(
    "kw, field",
    [
        ({"max_subsegments": 0}, "max_subsegments"),
        ({"max_subsegments": 4.0}, "max_subsegments"),
        ({"max_subsegments": True}, "max_subsegments"),
        ({"max_subsegments": 1}, "max_subsegments"),  # no second level
        ({"start": 4, "max_subsegments": 4}, "max_subsegments"),
        ({"start": 0}, "start"),
        ({"refine": "adaptive"}, "refine"),
        ({"tol": "1"}, "tol"),
    ],
)
def test_inputs_refused_before_any_solve(prototype, monkeypatch, kw, field):
    import vp_model.statics.solve as solve_mod

    monkeypatch.setattr(solve_mod, "solve_static", lambda *a, **k: pytest.fail("solved before the input check"))
    with pytest.raises(InputError) as e:
        solve_static_refined(prototype, ROD, VPOptions(backend="numpy"), **kw)
    assert e.value.field == field


# --- command line ----------------------------------------------------------------------------


def test_cli_static_tol(capsys):
    from conftest import run_cli_json
    from validation.cli import main

    code, d = run_cli_json(capsys, "static", "--tension", "1-1=10", "--tol", "1%", "--backend", "numpy")
    ee = d["error_estimate"]
    assert code == 0 and ee["level"] == 2 and ee["met"] and ee["levels"] == [1, 2]
    assert ee["estimate_pct"] < 1.0 and ee["tolerance"]["pct"] == 1.0 and ee["wall_time_s"] > 0
    assert d["dofs"] > 0 and "subsegments" in d["defaults"] and "--tol" in d["defaults"]["subsegments"]["reason"]
    assert main(["static", "--tension", "1-1=10", "--tol", "1%|0.2mm", "--backend", "numpy"]) == 0
    out = capsys.readouterr().out
    assert "error estimate (--tol 1%|0.2mm): level 2" in out and ": met; total time" in out
    # unmet: exit 1 with the level, the estimate and the tolerance
    rc = main(["static", "--tol", "0.001%", "--max-subsegments", "2", "--contact-model", "paper", "--backend", "numpy"])
    assert rc == 1 and "NOT MET" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv, words",
    [
        (["--tol", "1"], ("--tol", "'0.5%'")),
        (["--model", "beam", "--tol", "1%"], ("--tol", "--model vp only")),
        (["--max-subsegments", "4"], ("--max-subsegments", "with --tol")),
        (["--tol", "1%", "--subsegments", "4", "--max-subsegments", "4"], ("--max-subsegments", ">= 2 x")),
    ],
)
def test_cli_static_tol_refused(capsys, argv, words):
    from validation.cli import main

    with pytest.raises(SystemExit) as e:
        main(["static", *argv])
    err = capsys.readouterr().err
    assert e.value.code == 2 and all(w in err for w in words)


def test_cli_without_tol_is_unchanged(capsys):
    from conftest import run_cli_json

    _, d = run_cli_json(capsys, "static", "--tension", "1-1=10", "--backend", "numpy")
    assert "error_estimate" not in d and d["dofs"] == solve_static_dofs()


def solve_static_dofs():
    from vp_model import prototype

    return solve_static(prototype(), ROD, VPOptions(backend="numpy")).dofs


def test_select_reports_the_vp_estimate_beside_the_choice(prototype, monkeypatch):
    """vpfea select --tol: the VP level its own estimate asks for, labelled as an estimate."""
    from validation.cli.select import _vp_estimate

    monkeypatch.setenv("VPFEA_BACKEND", "numpy")
    s: dict = {}
    line = _vp_estimate(argparse.Namespace(output="tip", case="rod11-10N", tol=1.0), prototype, s)
    v = s["vp_estimate"]
    assert v["level"] == 2 and v["met"] and v["estimate_pct"] < 1.0 and "not measured" in v["kind"]
    assert "level 2" in line and "not against a reference" in line
    assert _vp_estimate(argparse.Namespace(output="f1", case="zero-actuation", tol=1.0), prototype, {}) == ""
    assert math.isfinite(v["wall_time_s"])
