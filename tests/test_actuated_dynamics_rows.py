"""A VP mode that is unstable (NaN frequency) gives empty error columns, never a crash
(validation.studies.actuated_dynamics_points.frequency_rows)."""

from __future__ import annotations

import math


def _rec(f, stable=True):
    return {"converged": True, "frequencies_hz": f, "labels": ["bending-x"] * len(f), "stable": stable}


def test_nan_vp_frequency_leaves_the_error_columns_empty():
    from validation.studies.actuated_dynamics_points import frequency_rows

    base = {"rod": "1-1", "tension_n": 10.0}
    pts = [
        {**base, "model": "rods", "holes": "free"},
        {**base, "model": "rods", "holes": "tied"},
        {**base, "model": "vp", "contact": "paper", "holes": "tied", "subsegments": 1},
        {**base, "model": "vp", "contact": "coupled", "holes": "free", "subsegments": 1},
    ]
    recs = [_rec([4.0, 20.0]), _rec([4.2, 21.0]), _rec([math.nan, 20.5], stable=False), _rec([4.4, 22.0])]
    rows = {r["model"]: r for r in frequency_rows(pts, recs, ("1-1",), (10.0,))}
    bad = rows["VP paper contact, n=1"]
    assert bad["f1_error_pct"] is None and bad["max_abs_error_pct"] is None
    assert bad["max_abs_error_vs_tied_pct"] is None and bad["f12_max_abs_error_pct"] is None
    assert math.isclose(bad["f2_error_pct"], 2.5)
    good = rows["VP coupled contact, n=1"]
    assert math.isclose(good["max_abs_error_pct"], 10.0)  # 4.4 / 4.0 and 22 / 20: both 10 %
    assert math.isclose(good["max_abs_error_vs_tied_pct"], (22.0 / 21.0 - 1) * 100)
