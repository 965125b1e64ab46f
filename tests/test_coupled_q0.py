"""The coupled contact takes the q0 start it is given (it was silently ignored before)."""

import numpy as np

from vp_model import LoadCase, VPOptions, prototype, solve_static


def test_coupled_contact_starts_from_q0_and_finds_the_same_equilibrium():
    d = prototype()
    load = LoadCase(tensions_n={"1-1": 20.0})
    opts = VPOptions(subsegments=1, backend="numpy")
    r = solve_static(d, load, opts)
    # a start off the solution (curvatures scaled by 0.7): Newton from there, the same answer
    r2 = solve_static(d, load, opts, q0=0.7 * np.asarray(r.curvatures_per_m))
    steps = r2.details["steps"] if "steps" in r2.details else r2.details["attempts"]
    assert steps[0]["step"] == "coupled KKT from the given start (q0)" and steps[0]["converged"]
    # both within the Newton tolerance (1e-9 1/m: about tol L^2 / 2 = 3e-11 m of tip)
    assert np.max(np.abs(r2.tip_position_m - r.tip_position_m)) < 3e-11
