"""The coupled statics' cheaper pieces (issue 25) against their references.

* :func:`vp_model.kernels.coupled_fast.core_frames` (only the two series it needs) against
  :func:`~vp_model.kernels.coupled_fast.core_frames_reference` (all six of
  :func:`vp_model.kinematics.series_functions`): the same to round-off, below and above the
  series limit and mixed;
* the block steps eliminating each rod's block only up to its last unknown (the padding
  trails) against dense solves, for every rod length of the prototype: the planar step with
  and without the blocks' inverses (the dynamics' chord iterations read them: identity on the
  padding), and the spatial one;
* the Newton loop's result buffers: ``PlanarCoupledFast.last`` is the residual at the answer.
"""

from __future__ import annotations

import numpy as np
import pytest

import vp_model.backend
from vp_model import Lumping, VPOptions, prototype
from vp_model.coupled import statics as cst

pytestmark = pytest.mark.skipif(not vp_model.backend.numba_importable()[0], reason="numba unavailable")

DESIGN = prototype()
LUMP = Lumping(mass="geometry", inertia="geometry", wire="tributary")


def _opts(holes):
    return VPOptions(contact="coupled", holes=holes, lumping=LUMP, backend="numba")


@pytest.mark.parametrize("scale", [0.0, 1.0, 20.0, 80.0, "mixed"])
def test_core_frames_equal_reference(scale):
    from vp_model.kernels.coupled_fast import core_frames, core_frames_reference

    rng = np.random.default_rng(11)
    L = np.full(12, 0.012)
    if scale == "mixed":  # some arcs below the series limit (|w| < 0.1), some above
        b = np.where(np.arange(12) % 2 == 0, 1.0, 60.0) * rng.normal(size=12)
    else:
        b = rng.normal(size=12) * scale
    got, ref = core_frames(b, L), core_frames_reference(b, L)
    for u, v in zip(got, ref):
        assert np.max(np.abs(u - v)) <= 1e-15 * max(1.0, float(np.max(np.abs(v))))


@pytest.mark.parametrize("holes", ["tied", "free"])
def test_planar_block_step_with_and_without_inverses(holes):
    from vp_model.kernels.coupled_fast import fast_for

    s = cst.coupled_system(DESIGN, _opts(holes), True)
    assert np.any(s.blk_pad), "the prototype has rods of two lengths: padded blocks"
    k = fast_for(s)
    rng = np.random.default_rng(12)
    T = rng.uniform(0, 30, s.R)
    x = cst.initial_guess(s, rng.normal(size=(s.S, 2)) * [3, 0], T, np.zeros(3))
    r, J = k.residual_and_jacobian(x, T, np.array([0.0, 0.0, -9.81]))
    ref = np.linalg.solve(J, -r)
    dx, Kinv = k.step(J, r, kinv=True)
    dx0, _ = k.step(J, r)
    scale = np.max(np.abs(ref))
    assert np.max(np.abs(dx - ref)) <= 1e-9 * scale and np.max(np.abs(dx0 - ref)) <= 1e-9 * scale
    assert np.max(np.abs(k.kkt_step(J, r) - ref)) <= 1e-9 * scale
    for j in range(s.R):  # K_yy^-1 on the rod's unknowns, the identity on its padding
        b = s.blk[j]
        live = ~s.blk_pad[j]
        K = J[np.ix_(b[live], b[live])]
        inv = Kinv[j][np.ix_(live, live)]
        assert np.max(np.abs(inv @ K - np.eye(live.sum()))) <= 1e-8
        pad = s.blk_pad[j]
        assert np.array_equal(Kinv[j][np.ix_(pad, pad)], np.eye(pad.sum()))


@pytest.mark.parametrize("holes", ["tied", "free"])
@pytest.mark.parametrize("square", [False, True])
def test_spatial_block_step_matches_dense_solve(holes, square):
    s = cst.coupled_system(DESIGN, _opts(holes), False)
    assert np.any(s.blk_pad)
    k = s.kernel()
    rng = np.random.default_rng(13)
    T = rng.uniform(0, 20, s.R)
    x = cst.initial_guess(s, rng.normal(size=(s.S, 2)) * 3, T, np.zeros(3))
    r, J = k.residual_and_jacobian(x, T, np.array([0.0, 0.0, -9.81]))
    ref = np.linalg.solve(J, -r)
    assert np.max(np.abs(k.newton_step(J, r, square=square) - ref)) <= 1e-9 * np.max(np.abs(ref))


def test_planar_newton_last_is_the_answer_residual():
    from vp_model.kernels.coupled_fast import fast_for

    s = cst.coupled_system(DESIGN, _opts("free"), True)
    k = fast_for(s)
    g = np.array([0.0, 0.0, -9.81])
    T6 = np.array([30.0, 0, 0, 0, 0, 0])  # rod 1-1 30 N
    T = s.backbone_tensions(T6)
    x0 = cst.initial_guess(s, cst.tendon_start(s.frames, T6, True), T, g)
    x0_copy = x0.copy()
    x, ok, it, res, _ = k.newton(x0, T, g, tol=1e-9, max_iterations=30)
    assert ok and it == 3 and res <= 1e-9
    assert np.array_equal(k.last[0], k.residual(x, T, g))  # the residual of the returned x
    assert np.array_equal(x0, x0_copy)  # the start is not moved in place
