"""The spatial monolithic step's two-step retry before the nested fallback
(:mod:`vp_model.coupled.newmark_spatial_refresh`).

The verdict on sequences whose answer is known, the compiled retry (``mode`` 2 of
:func:`vp_model.kernels.coupled_newmark_spatial.newton_steps`) against its numpy twin on a step
whose fresh-Jacobian attempt failed, and a run through such steps against the previous path
(the nested attempt) and the nested path on the same step grid.
"""

from __future__ import annotations

import numpy as np
import pytest

import vp_model.backend
from vp_model import LoadCase, VPOptions, prototype, simulate
from vp_model.coupled import newmark_spatial as NS
from vp_model.coupled import newmark_spatial_refresh as NSR

pytestmark = pytest.mark.skipif(not vp_model.backend.numba_importable()[0], reason="numba unavailable")

DESIGN = prototype()
LOAD = LoadCase(tensions_n={"2-1": 10.0}, gravity_m_s2=9.81)
#: a span whose tied run meets two steps whose fresh-Jacobian attempts fail
T_END = 0.14


def _verdicts(seq, tol):
    rate, old, old2 = 0.0, None, None
    for k, dn in enumerate(seq, 1):
        done, ok, rate = NSR.two_step_verdict(dn, old, old2, tol, rate)
        if done:
            return ok, k, rate
        old2, old = old, dn
    return None, len(seq), rate


def test_two_step_verdict():
    # alternating corrections contracting by 0.1 over two (the failed attempts' pattern): the
    # one-step rate exceeds 1 every other correction, the two-step rate is sqrt(0.1)
    seq = [1.0, 3.0, 0.1, 0.3, 0.01, 0.03, 1e-3, 3e-3, 1e-4, 3e-4, 1e-5]
    ok, k, rate = _verdicts(seq, 1e-3)
    # rate / (1 - rate) max(d_k, d_{k-1}) <= 1e-3 first holds at k = 10 (max 3e-4; at k = 9: 3e-3)
    assert ok and k == 10 and rate == pytest.approx(np.sqrt(0.1), rel=1e-12)
    assert 0.1**0.5 / (1 - 0.1**0.5) * 3e-4 <= 1e-3 < 0.1**0.5 / (1 - 0.1**0.5) * 3e-3
    ok, k, rate = _verdicts([1.0, 0.5, 1.2], 1e-9)  # |d_3| >= |d_1|: diverged
    assert ok is False and k == 3 and rate == pytest.approx(1.2)
    assert _verdicts([1e-13], 1e-9)[:2] == (True, 1)  # the first correction within 1e-3 tol
    assert _verdicts([1.0, 0.0], 1e-9)[:2] == (True, 2)  # an exact zero correction


def _opts():
    return VPOptions(contact="coupled", holes="tied", backend="numba")


def _run(t_end, fast=True, mono=True):
    keep = NS.spatial(), NSR.RETRY[0]
    NS.spatial(mono)
    NSR.set_fast(fast)
    try:
        return simulate(DESIGN, LOAD, t_end, options=_opts(), method="newmark", energy=False)
    finally:
        NS.spatial(keep[0])
        NSR.RETRY[0] = keep[1]


def test_compiled_retry_is_the_numpy_twin(monkeypatch):
    from vp_model.kernels.coupled_newmark_spatial import newton_loop

    seen = []
    original = NSR.retry

    def spy(solver, t, y, h, t_new, **kw):
        if not seen:  # the same attempt both ways from the failed step's start
            nq = solver.nq
            am, af, g, b = solver.am, solver.af, solver.gamma, solver.beta
            c = (1 - af) / (1 - am)
            ah_base = (af * solver.a - am * solver.ah) / (1 - am)
            q_base = y[:nq] + h * y[nq:] + h * h * ((0.5 - b) * solver.ah + b * ah_base)
            v_base = y[nq:] + h * ((1 - g) * solver.ah + g * ah_base)
            kq, kv, tb = c * b * h * h, c * g * h, np.ascontiguousarray(solver._tb(t_new), dtype=float)
            tol = solver.newton_tol * solver.a_scale
            args = (q_base, v_base, kq, kv, tol, solver.max_newton, tb, solver._zero_g, *solver._lu)
            pred = np.array(solver._predict(solver.a, h), dtype=float)
            out = [newton_loop(pred.copy(), solver.X.copy(), *args, *solver._kernel_args())]  # one-step verdict
            a1, X1 = pred.copy(), solver.X.copy()
            out.append((newton_loop(a1, X1, *args, *solver._kernel_args(), two_step=True), a1, X1))
            a0, X0 = pred.copy(), solver.X.copy()
            out.append((NSR.newton_two_step_python(solver, a0, X0, q_base, v_base, kq, kv, tb), a0, X0))
            seen.append(out)
        return original(solver, t, y, h, t_new, **kw)

    monkeypatch.setattr(NSR, "retry", spy)
    r = _run(T_END)
    assert r.details["integrator"]["retried_steps"] >= 1 and seen
    one, (r1, a1, X1), (r0, a0, X0) = seen[0]
    assert not one[0] and one[2] >= 1  # the one-step verdict fails there (rate >= 1) ...
    assert r1[0] and r0[0] and r1[1] == r0[1] > one[1]  # ... the two-step one converges, the same iterations
    assert np.max(np.abs(a1 - a0)) <= 1e-11 * np.max(np.abs(a0))
    assert np.max(np.abs(X1 - X0)) <= 1e-11 * np.max(np.abs(X0))


def test_retry_keeps_the_step_grid_and_the_answer():
    """0.14 s tied: the previous path takes the failed steps by the nested attempt, the retry by
    the monolithic iteration; the same steps, no halvings, the tips measured 1.2e-8 m apart
    (both converge those steps to newton_tol 1e-8 of max|a|; against the nested path both are
    7.3e-7 m off)."""
    new, old = _run(T_END), _run(T_END, fast=False)
    i_new, i_old = new.details["integrator"], old.details["integrator"]
    assert i_old.get("nested_steps", 0) >= 1 and i_old.get("retried_steps", 0) == 0
    assert i_new.get("nested_steps", 0) == 0 and i_new["retried_steps"] == i_old["nested_steps"]
    assert i_new["step_halvings"] == i_old["step_halvings"] == 0
    np.testing.assert_array_equal(new.t, old.t)
    err = float(np.max(np.abs(new.tip_path_m - old.tip_path_m)))
    assert err < 1e-7, err
    keep = NS.compiled_loop()
    NS.compiled_loop(False)  # the Python iteration retries by the numpy twin: the compiled run's steps
    try:
        py = _run(T_END)
    finally:
        NS.compiled_loop(keep)
    assert py.details["integrator"]["retried_steps"] == i_new["retried_steps"]
    assert py.details["integrator"].get("nested_steps", 0) == 0
    np.testing.assert_array_equal(py.t, new.t)
    err = float(np.max(np.abs(py.tip_path_m - new.tip_path_m)))
    assert err < 1e-10, err  # round-off (measured 5.3e-12 m; over 2.56 s 2e-11 m)
