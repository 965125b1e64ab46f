"""The spatial monolithic step's cheaper refresh (:mod:`vp_model.coupled.newmark_spatial_refresh`).

The iteration matrix's core pieces by one-sided differences
(:func:`vp_model.kernels.coupled_newmark_spatial_core.core_matrix_pieces`) against their numpy
twin and the central differences; the tied holes' square rod blocks inverted by their halves
against ``np.linalg.inv``; runs on the new refresh against the previous one (the same
iterations, the tips at round-off).
"""

from __future__ import annotations

import numpy as np
import pytest

import vp_model.backend
from vp_model import simulate
from vp_model.coupled import newmark_spatial_refresh as NSR

pytestmark = pytest.mark.skipif(not vp_model.backend.numba_importable()[0], reason="numba unavailable")

# the prototype, rod 2-1 10 N under gravity, and a few steps of its compiled spatial solver
from test_coupled_newmark_spatial_compiled import DESIGN, LOAD, _opts, _solver  # noqa: E402


def test_one_sided_core_pieces():
    from vp_model.kernels.coupled_newmark_spatial_core import core_matrix_pieces_numpy

    sv = _solver("free")
    nk = sv._nk
    q, v, a = sv.y[:nk], sv.y[nk:], sv.a
    assert np.max(np.abs(v)) > 1e-3 and np.max(np.abs(a)) > 1  # moving: every piece nonzero
    keep = NSR.ONE_SIDED[0]
    try:
        NSR.ONE_SIDED[0] = False
        M0, W0, Vv0 = NSR.core_pieces(sv, q, v, a)  # central differences (the previous pieces)
        NSR.ONE_SIDED[0] = True
        M1, W1, Vv1 = NSR.core_pieces(sv, q, v, a)
    finally:
        NSR.ONE_SIDED[0] = keep
    M2, V2, W2, Vv2 = core_matrix_pieces_numpy(sv._core, q, v, a)
    assert np.array_equal(M1, M0) and np.array_equal(M1, M2)  # the terms themselves unchanged
    for one, twin, central in ((W1, W2, W0), (Vv1, Vv2, Vv0)):
        scale = np.max(np.abs(central))
        assert np.max(np.abs(one - twin)) <= 1e-13 * scale  # compiled and numpy: round-off
        # one-sided against central: the step's first-order error (measured 3.4e-7 and 1.2e-8)
        assert np.max(np.abs(one - central)) <= 2e-6 * scale


def test_square_blocks_by_halves():
    rng = np.random.default_rng(3)
    h = 7
    D = rng.standard_normal((3, 2 * h, 2 * h))
    D[:, h:, h:] = 0.0
    D[:, :h, :h] += np.swapaxes(D[:, :h, :h], 1, 2)
    ref = np.linalg.inv(D)
    got = NSR.block_inverses(D, h)
    assert np.max(np.abs(got - ref)) <= 1e-11 * np.max(np.abs(ref))
    assert np.array_equal(got[:, :h, :h], np.zeros((3, h, h)))  # the exact zero of the halves
    E = D.copy()
    E[:, -1, -1] = 1.0  # not a zero lower right: the general inverse
    assert np.array_equal(NSR.block_inverses(E, h), np.linalg.inv(E))
    # the tied holes' own blocks (rods of 20 and 40 primal unknowns)
    sv = _solver("tied", 2)
    s, Kyy = sv.system.rods.sysm, sv._joint[4]
    for j in (0, 3):
        ij = s.blk[j][~s.blk_pad[j]] - sv._nk
        Dj = Kyy[np.ix_(ij, ij)][None]
        p = len(s.rod_cols[j])
        assert 2 * p == ij.size and not np.any(Dj[:, p:, p:])
        ref = np.linalg.inv(Dj)
        assert np.max(np.abs(NSR.block_inverses(Dj, p) - ref)) <= 1e-10 * np.max(np.abs(ref))


def _run(holes, t_end, fast):
    keep = NSR.RETRY[0], NSR.ONE_SIDED[0], NSR.HALVES[0]
    NSR.set_fast(fast)
    try:
        return simulate(DESIGN, LOAD, t_end, options=_opts(holes), method="newmark", energy=False)
    finally:
        NSR.RETRY[0], NSR.ONE_SIDED[0], NSR.HALVES[0] = keep


@pytest.mark.parametrize("holes", ["free", "tied"])
def test_new_refresh_is_the_previous(holes):
    """0.03 s on the same grid: the same iterations and refreshes, the tips measured 6.4e-15 m
    (free) and 2.2e-14 m (tied) apart (over 2.56 s, free: ~5e-12 m; tied differs by the retry,
    test_coupled_newmark_spatial_retry)."""
    new, old = _run(holes, 0.03, True), _run(holes, 0.03, False)
    np.testing.assert_array_equal(new.t, old.t)
    for key in ("newton_iterations", "jacobian_refreshes", "step_halvings"):
        assert new.details["integrator"][key] == old.details["integrator"][key]
    err = float(np.max(np.abs(new.tip_path_m - old.tip_path_m)))
    assert err < 1e-11, err
