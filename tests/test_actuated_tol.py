"""The actuated study's --tol variant: the default VP refined by its estimate, against the rods reference.

Issue 22's target on the paper's robot with gravity: every planar case within 1 % of the deflection or
0.2 mm, whichever is larger, at --tol 1%; and rod 2-1 at 30 N (out of plane) within 1 % with torsion on.
"""

import numpy as np
import pytest

from vp_model import prototype

from validation.studies import actuated as act


def _err(rec, ref, design):
    tip, rtip = np.asarray(rec["disk_positions_m"])[-1], np.asarray(ref["disk_positions_m"])[-1]
    return float(np.linalg.norm(tip - rtip)), act.tip_deflection_m(design, rtip)


@pytest.mark.parametrize("case", ["rod11-30N", "rod11-25N-rod22-15N"])
def test_tol_variant_meets_the_planar_target(case):
    d = prototype()
    scene = {"case": case, "gravity": 9.81, "mu": 0.0}
    rec = act._vp_point({**scene, **act.TOL_VARIANT}, d)
    ref = act._ref_point({**scene, "holes": "free"}, d)
    assert rec["converged"] and rec["level"] in (2, 4, 8) and rec["lumping"] == "tributary"
    e, defl = _err(rec, ref, d)
    assert e <= max(0.01 * defl, 0.2e-3), (case, e, defl)
    row = act.error_row(d, scene, act.variant_label(act.TOL_VARIANT), rec, ref)
    assert row["vp_level"] == rec["level"] and row["tip_error_mm"] == pytest.approx(e * 1e3)
    assert act.variant_label(act.TOL_VARIANT) == "VP default, --tol 1%|0.2mm"


@pytest.mark.slow
def test_tol_variant_out_of_plane_with_torsion():
    d = prototype()
    scene = {"case": "rod21-30N", "gravity": 9.81, "mu": 0.0}
    rec = act._vp_point({**scene, **act.TOL_VARIANT}, d)
    ref = act._ref_point({**scene, "holes": "free"}, d)
    assert rec["converged"] and rec["torsion"]
    e, defl = _err(rec, ref, d)
    assert e <= 0.01 * defl, (e, defl)
