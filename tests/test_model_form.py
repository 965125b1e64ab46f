"""The model-form study's core (validation.studies.model_form) on one class-A design.

d0003 (one segment, 7 disks), case "distal" (rod 1-3 at 240 deg, out of the gravity plane):
the row :func:`ladder_rows` reports for the coupled VP at n = 4 must carry the error computed
directly from the two models (the sweep's measure, tip_error_pct), and that error is the
class-A miss the study explains (> 1 %: the sweep's stall), which the torsion-rigid reference
removes (< 0.5 %): the two numbers its report rests on.
"""

import numpy as np

from fea_reference.rods import RodsOptions
from fea_reference.rods import solve_static as rods_static
from vp_model import solve_static
from vp_model.lumping import Lumping

from validation.studies import model_form as mf
from validation.sweep.protocol import load_cases, tip_error_pct

KEYS = {"design", "case", "variant", "torsion", "n", "converged", "err_free_pct", "err_free_mm", "err_tied_pct"}


def _rec(r):
    return {"converged": bool(r.converged), "tip_m": np.asarray(r.tip_position_m).tolist()}


def test_class_a_ladder_row_equals_direct_error_and_torsion_rigid_reference_removes_it():
    rows = mf.ladder_rows("d0003", "distal", ns=(4,), variants=("coupled-free",), tied=False)
    assert len(rows) == 1 and KEYS <= set(rows[0])
    row = rows[0]
    assert row["converged"] and row["n"] == 4 and row["torsion"] is False

    design, tau = mf.design_of("d0003")
    load = load_cases(design, tau)["distal"]
    assert set(load.tensions_n) == {"1-3"}
    v = solve_static(
        design, load, subsegments=4, contact="coupled", holes="free", lumping=Lumping(wire="tributary"), torsion=False
    )
    ref = rods_static(design, load, RodsOptions(holes="free"))
    direct = tip_error_pct(design.length_m, _rec(v), _rec(ref))
    assert row["err_free_pct"] == direct
    assert 1.0 < direct < 2.0  # the sweep's class-A miss (1.30 %)

    rigid = mf.reference("d0003", "distal", rigid=True)
    e_rigid = tip_error_pct(design.length_m, _rec(v), _rec(rigid))
    assert e_rigid < 0.5  # measured 0.106 %: the miss is the core's torsion
