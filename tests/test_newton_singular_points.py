"""vp_model.newton.newton_solve where the residual cannot be evaluated (np.linalg.LinAlgError: a
singular contact system at a trial point): the line search backs off, a start there is reported."""

from __future__ import annotations

import numpy as np

from vp_model.newton import newton_solve


def _lanes_raising_beyond(limit: float):
    """r(x) = x^3 - 8 (root 2) per component; raises LinAlgError where any |Re x| > limit."""

    def fun(X):
        if np.any(np.abs(X.real) > limit):
            raise np.linalg.LinAlgError("Singular matrix")
        return X**3 - 8.0

    return fun


def test_a_trial_point_that_raises_is_backtracked_from():
    # from x0 = 0.5 the first Newton step (capped at max_step 5) lands at 5.5, beyond the limit 3:
    # the search halves back into the region and Newton converges to the root
    rep = newton_solve(_lanes_raising_beyond(3.0), np.array([0.5, 0.6]), scale=1.0, tol=1e-12, max_iterations=60)
    assert rep.converged, rep.message
    assert np.allclose(rep.x, 2.0, rtol=0, atol=1e-12)


def test_a_start_that_raises_is_not_converged_with_the_residual_in_the_message():
    rep = newton_solve(_lanes_raising_beyond(3.0), np.array([4.0, 0.5]), scale=1.0, tol=1e-12, max_iterations=10)
    assert not rep.converged
    assert "residual" in rep.message and not np.isfinite(rep.residual)
