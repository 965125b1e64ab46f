"""The planar monolithic Newmark step's faster paths held to their previous twins.

:mod:`vp_model.coupled.newmark_refresh` (the refresh's block-arrow factors and friction's
d phi/dy compiled), the lean iteration (:mod:`vp_model.kernels.coupled_newmark_real`: the
residual and core terms in real arithmetic, the block solve over the unpadded positions), the
Python steps' attempts as one-step chunks and the nested attempt's levels
(:mod:`vp_model.coupled.newmark_steps`).  Each against the numpy / complex-lane / Python
twin it replaces: round-off (the same sums in another order), the same steps, iterations and
refreshes, and for the runs the states to the Newton tolerance's scale.
"""

from __future__ import annotations

import types

import numpy as np
import pytest

import vp_model.backend
from vp_model import LoadCase, VPOptions, prototype, simulate
from vp_model.coupled import newmark as NM
from vp_model.coupled import newmark_refresh as NR
from vp_model.coupled import newmark_steps as NS
from vp_model.friction_law import Friction

pytestmark = pytest.mark.skipif(not vp_model.backend.numba_importable()[0], reason="numba unavailable")

DESIGN = prototype()
LOAD = LoadCase(tensions_n={"1-1": 10.0}, gravity_m_s2=9.81)


def _opts(holes, mu):
    return VPOptions(contact="coupled", holes=holes, backend="numba", friction=Friction(mu=mu))


def _solver(holes, mu, steps=25):
    """A monolithic solver ``steps`` grid steps into the 10 N rod 1-1 step (the rods loaded, the core moving)."""
    from vp_model.coupled.dynamics import coupled_dynamics
    from vp_model.model import cached_model

    o = _opts(holes, mu)
    model = cached_model(DESIGN, o.subsegments, o.lumping)
    T = np.array([10.0 if r.name == "1-1" else 0.0 for r in DESIGN.rods])
    sysd = coupled_dynamics(DESIGN, o, model, T, LOAD.gravity_vector_m_s2, True)
    opts = dict(sysd.newmark_options)
    opts.pop("solver_class")
    sv = NM.solver_for(sysd)(sysd.rhs, 0.0, np.zeros(2 * sysd.n), 0.05, jac=sysd.jac, **opts)
    for _ in range(steps):
        sv.step()
    while sv._buf is not None:  # the chunk handed out: the solver's state is its own
        sv.step()
    return sv


def _run(holes, mu, t_end, fast, skip=None):
    try:
        NR.set_fast(fast)
        if skip is not None:
            NS.NESTED_SKIP[0] = skip
        return simulate(DESIGN, LOAD, t_end, options=_opts(holes, mu), method="newmark", energy=False)
    finally:
        NR.set_fast(True)


@pytest.mark.parametrize("holes,mu", [("tied", 0.0), ("free", 0.22), ("tied", 0.22)])
def test_compiled_refresh_is_the_numpy_twin(holes, mu):
    """The factors (K_yy^-1 blocks, K_cy's columns, Z, the Schur inverse) and d phi/dy of both paths
    at the same Jacobian: round-off of each factor's largest entry (measured 1e-13 .. 1e-11: the
    blocks' inverses reach 1e6 and more against entries near 1)."""
    sv = _solver(holes, mu)
    nk = sv._nk
    out = {}
    for on in (False, True):
        NR.COMPILED[0] = on
        try:
            sv._refresh(sv.t, sv.y)
            sv._factor(sv.h)
            dphi = sv._dphi_dy(sv.X, sv.y[nk:]) if mu else None
        finally:
            NR.COMPILED[0] = True
        out[on] = (sv._lu, dphi)
    for a, b in zip(out[False][0][:4], out[True][0][:4], strict=True):
        assert a.shape == b.shape
        assert np.max(np.abs(a - b)) <= 1e-9 * np.max(np.abs(a))
    np.testing.assert_array_equal(out[False][0][4], out[True][0][4])
    if mu:
        d0, d1 = out[False][1], out[True][1]
        assert np.max(np.abs(d0)) > 0.1 * mu  # the rows are there (|d f_n / d mu| ~ 1 times mu)
        assert np.max(np.abs(d1 - d0)) <= 1e-12 * np.max(np.abs(d0))


def test_square_blocks_are_the_general_elimination():
    """Tied holes: each rod block [[H, C], [G, 0]] inverted by its two square blocks
    (``_square_inverse``) against the whole block's elimination (``npr`` 0: no square route)."""
    from vp_model.kernels.coupled_newmark_factor import arrow_blocks

    sv = _solver("tied", 0.22)
    w = NR._work(sv)
    Aq, Av, Acy, Kyc, Kyy, Kyv = (np.ascontiguousarray(x) for x in sv._joint)  # (as newmark_refresh.factor)
    R, nb = w["blk"].shape
    nk = sv._nk
    res = []
    for npr in (w["npr"], np.zeros_like(w["npr"])):
        arrs = [np.empty((R, nb, nb)), np.empty((R, nb, nk)), np.empty((R, nb, nk)), np.empty((R, nb, nk))]
        assert arrow_blocks(Kyy, Acy, Kyc, Kyv, True, w["blk"], w["pad"], nk, npr, *arrs, w["A"], w["B"], w["W5"])
        res.append(arrs)
    assert np.all(2 * w["npr"] == (~w["pad"]).sum(1))  # every rod square here
    for a, b in zip(*res, strict=True):
        assert np.max(np.abs(a - b)) <= 1e-9 * np.max(np.abs(b))


def test_real_residual_and_core_terms_are_the_complex_lanes():
    """The lean iteration's real residuals (the stages', and with the chains' trigonometry by
    recurrence) and M_wgt, V_wgt against the complex lanes' real parts."""
    from vp_model.kernels.chain_planar import CHAIN_ROWS
    from vp_model.kernels.coupled_newmark_real import TRIG_ROWS, core_real, residual_real, residual_recurrent
    from vp_model.kernels.coupled_stages import CORE_ROWS, ROD_ROWS

    sv = _solver("free", 0.22)
    nk, n = sv._nk, sv._n
    X, v = sv.X.copy(), sv.y[nk:].copy()
    tb = sv._tb(sv.t)
    phi = sv._phi(X, v)[0]
    ref = sv._fast.residual(X, tb, sv._zero_g, phi)
    lay = sv._fast.args[:13]
    S, A = lay[0].size, max(lay[8].shape[1], 1)
    o = np.zeros(n)
    residual_real(
        X, o, tb, sv._zero_g, np.ascontiguousarray(phi), True, *lay, np.empty((CORE_ROWS, S)), np.empty((3, S)),
        np.empty((ROD_ROWS, A)), np.empty((3, A)), np.empty((3, max(S, A))),
    )  # fmt: skip
    assert np.max(np.abs(phi)) > 0  # friction on
    np.testing.assert_allclose(o, ref, rtol=0, atol=1e-13 * np.max(np.abs(ref)))
    # the default iteration's: the chains' cosines and sines by recurrence (round-off of the angle
    # additions over ~50 arcs: measured 4e-15 absolute, the residual's terms are ~1e-3 .. 10)
    o2 = np.zeros(n)
    residual_recurrent(
        X, o2, tb, sv._zero_g, np.ascontiguousarray(phi), True, *lay, np.empty((TRIG_ROWS, S)), np.empty((3, S)),
        np.empty((TRIG_ROWS, A)), np.empty((3, A)), np.empty((3, max(S, A))),
    )  # fmt: skip
    np.testing.assert_allclose(o2, ref, rtol=0, atol=1e-12)
    M0, V0 = sv.system.core_kernel.terms(X[:nk], v)
    M, V = np.empty((nk, nk)), np.empty(nk)
    work = (np.empty((CHAIN_ROWS, nk)), np.empty((2 * nk, nk)), np.empty(2 * nk), np.empty(nk), np.zeros(nk))
    core_real(X[:nk].copy(), v, *sv.system.core_kernel.args, M, V, *work)
    np.testing.assert_allclose(M, M0, rtol=0, atol=1e-14 * np.max(np.abs(M0)))
    np.testing.assert_allclose(V, V0, rtol=0, atol=1e-13 * np.max(np.abs(V0)))


@pytest.mark.parametrize("holes,mu", [("tied", 0.0), ("free", 0.22)])
def test_fast_runs_take_the_previous_paths_steps(holes, mu):
    """0.03 s of the step: the default (the nested attempts all tried, as before) and the previous
    path (:func:`~vp_model.coupled.newmark_refresh.set_fast` ``(False)``) take the same steps,
    Newton iterations and refreshes, and end within round-off of each other (the same iteration;
    the lean residual equals the complex lane's real part to round-off)."""
    new, old = _run(holes, mu, 0.03, True, skip=False), _run(holes, mu, 0.03, False)
    i, j = new.details["integrator"], old.details["integrator"]
    assert new.steps == old.steps and i["step_halvings"] == j["step_halvings"]
    assert i["newton_iterations"] == j["newton_iterations"]
    assert i["jacobian_refreshes"] == j["jacobian_refreshes"]
    np.testing.assert_allclose(new.q, old.q, rtol=0, atol=1e-10 * np.max(np.abs(old.q)))
    assert float(np.max(np.abs(new.q[-1] - new.q[0]))) > 1.0  # it moved (curvatures, 1/m)


def test_one_step_attempts_are_the_numpy_twins():
    """Friction's tension step takes Python steps (retries, the nested attempts): as one-step
    chunks they take the twin's steps and iterations (a failed attempt counted alike)."""
    runs = []
    for on in (True, False):
        NS.ATTEMPTS_IN_CHUNKS[0] = on
        try:
            runs.append(simulate(DESIGN, LOAD, 0.02, options=_opts("tied", 0.22), method="newmark", energy=False))
        finally:
            NS.ATTEMPTS_IN_CHUNKS[0] = True
    a, b = runs
    assert a.steps == b.steps
    assert a.details["integrator"].get("nested_steps", 0) > 0  # the Python steps were taken
    for k in ("newton_iterations", "jacobian_refreshes", "step_halvings"):
        assert a.details["integrator"][k] == b.details["integrator"][k], k
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=1e-9 * np.max(np.abs(b.q)))


def test_skipped_nested_attempts_would_have_failed():
    """Free holes, mu 0.22, 0.02 s: the nested attempts skipped after one failed from the same step
    start take nothing from the run: the same steps and halvings, the states to round-off; fewer
    nested attempts and Newton iterations."""
    on, off = _run("free", 0.22, 0.02, True), _run("free", 0.22, 0.02, True, skip=False)
    i, j = on.details["integrator"], off.details["integrator"]
    assert on.steps == off.steps and i["step_halvings"] == j["step_halvings"] > 0
    assert i["nested_steps"] < j["nested_steps"] and i["newton_iterations"] < j["newton_iterations"]
    np.testing.assert_allclose(on.q, off.q, rtol=0, atol=1e-9 * np.max(np.abs(off.q)))


def test_nested_attempt_rule():
    """Skipped only after a nested attempt failed from the same start, never at the last level."""
    calls = []

    def nested(t, y, h, t_new):
        calls.append(h)
        return (False, 8, 0.5, 1.0, None)

    s = types.SimpleNamespace(_level=1, max_halvings=3, _nested_attempt=nested, _fast=object())
    failed = (False, 8, np.nan, np.nan, None)
    assert NS.nested_attempt(s, 0.1, None, 1e-3, 0.101, failed)[3] == 1.0  # tried
    assert NS.nested_attempt(s, 0.1, None, 5e-4, 0.1005, failed) is failed  # skipped: failed from t = 0.1
    s._level = 3
    assert NS.nested_attempt(s, 0.1, None, 2.5e-4, 0.10025, failed)[3] == 1.0  # the last level: tried
    s._level = 1
    assert NS.nested_attempt(s, 0.2, None, 1e-3, 0.201, failed)[3] == 1.0  # another start: tried
    keep = NS.NESTED_SKIP[0]
    try:
        NS.NESTED_SKIP[0] = False  # the previous path: always
        assert NS.nested_attempt(s, 0.2, None, 5e-4, 0.2005, failed)[3] == 1.0
    finally:
        NS.NESTED_SKIP[0] = keep
    assert keep is True and calls == [1e-3, 2.5e-4, 1e-3, 5e-4]
