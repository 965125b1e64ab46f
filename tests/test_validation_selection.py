"""Model selection: cheaper for a looser tolerance, never above the tolerance."""

import math

import pytest

from validation.studies import Context, StudyResult
from validation.studies.data import ConvergenceData
from validation.studies.selection import candidates, select


def _fake_convergence():
    pts = []
    # (family, level, dofs, cost, f1, sag)
    for fam, lev, dofs, cost, f1, sag in [
        ("vp", 1, 16, 0.001, 9.30, 4.50),
        ("vp", 2, 32, 0.004, 9.22, 4.40),
        ("vp", 4, 64, 0.02, 9.201, 4.395),
        ("beam-smeared", 1, 120, 0.05, 9.19900, 4.39384),
        ("beam-smeared", 2, 384, 0.1, 9.198972, 4.393836),
        ("beam-sliding", 1, 120, 0.05, 9.1989719, 4.3938359),
    ]:
        pts.append(
            {
                "family": fam,
                "level": lev,
                "dofs": dofs,
                "f1_hz": f1,
                "tip_sag_mm": sag,
                "time_modes_s": cost,
                "time_static_s": cost,
                "h_mm": 30 / lev,
                "f2_hz": math.nan,
                "f3_hz": math.nan,
            }
        )
    r = StudyResult("convergence", "fake")
    r.tables["points"] = pts
    r.data = ConvergenceData(limits={"beam-sliding": {"f1_hz": 9.1989719, "tip_sag_mm": 4.3938359}, "vp": {}}, raw=[])
    return r


@pytest.mark.parametrize("output", ["f1", "tip"])
def test_looser_tolerance_gives_cheaper_model_and_never_exceeds_tolerance(output):
    conv = _fake_convergence()
    prev_cost = math.inf
    for tol in (1e-4, 1e-2, 0.1, 1.0, 5.0):
        s = select(conv, "zero-actuation", output, tol)
        c = s["choice"]
        assert c is not None
        assert c["error_pct"] <= tol
        assert c["cost_s"] <= prev_cost
        prev_cost = c["cost_s"]
        better = [x for x in candidates(conv, "zero-actuation", output) if x["error_pct"] <= tol]
        assert c["cost_s"] == min(x["cost_s"] for x in better)
    assert (
        select(conv, "zero-actuation", output, 5.0)["choice"]["cost_s"]
        < select(conv, "zero-actuation", output, 1e-4)["choice"]["cost_s"]
    )


def test_impossible_tolerance_returns_none_and_bad_input_raises():
    conv = _fake_convergence()
    s = select(conv, "zero-actuation", "f1", 1e-12)
    assert s["choice"] is None and "no model" in s["message"]
    with pytest.raises(ValueError):
        select(conv, "zero-actuation", "f1", 0.0)
    with pytest.raises(ValueError):
        select(conv, "zero-actuation", "stress", 1.0)


def test_selection_on_real_quick_convergence(quick_report):
    """On the quick report's own grid points (the session's cache: the studies' tables are rebuilt
    from the points the report computed, not recomputed)."""
    from validation.execution.cache import default_cache_dir

    ctx = Context(quick=True, cache_dir=default_cache_dir())
    conv, act = ctx.need("convergence"), ctx.need("actuated")
    loose = select(conv, "rod22-10N", "tip", 10.0, act)["choice"]
    tight = select(conv, "rod22-10N", "tip", 1e-3, act)["choice"]
    assert loose["error_pct"] <= 10.0 and (tight is None or tight["error_pct"] <= 1e-3)
    if tight is not None:
        # true whatever the measured costs: the tight choice is one of the loose candidates, and the
        # loose choice costs at most the tie margin above the cheapest of them (the ties go to the
        # fewest dofs), so never more than (1 + COST_MARGIN) x the tight choice
        from validation.studies.selection import COST_MARGIN

        ok = [(c["model"], c["level"]) for c in candidates(conv, "rod22-10N", "tip", act) if c["error_pct"] <= 10.0]
        assert (tight["model"], tight["level"]) in ok
        assert loose["cost_s"] <= tight["cost_s"] * (1 + COST_MARGIN)


def test_never_the_reference_against_itself_and_stable_under_timing_noise():
    conv = _fake_convergence()
    for out in ("f1", "tip"):
        assert all(c["model"] != "beam-sliding" for c in candidates(conv, "zero-actuation", out))
    # two candidates 10 % apart in cost (timing noise): the one with fewer dofs wins either way
    for noise in (0.9, 1.1):
        c2 = _fake_convergence()
        for p in c2.tables["points"]:
            if p["family"] == "beam-smeared" and p["level"] == 1:
                p["time_modes_s"] = 0.02 * noise
        s = select(c2, "zero-actuation", "f1", 0.05)["choice"]
        assert (s["model"], s["level"]) == ("vp", 4)
