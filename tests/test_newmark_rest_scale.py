"""The Newmark solver's Newton tolerance at rest: its scale has the floor omega_1^2 max|q0|."""

from __future__ import annotations

import sys

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from vp_model.dynamics.integrators import GeneralizedAlpha

K = np.array([[2.0, -1.0], [-1.0, 2.0]]) * 400.0  # two masses, three springs (N/m), unit masses
F = np.array([3.0, -1.0]) * 1e4  # constant forces (N): their round-off (1e-12 of |a|) is the "motion" at rest
K3 = 2e6  # hardening cubic springs to ground (N/m^3): Newton iterates, its residual at rest is round-off


def _fun(t, y):
    q, v = y[:2], y[2:]
    return np.concatenate([v, F - K @ q - K3 * q**3])


def _jac(t, y):
    J = np.zeros((4, 4))
    J[:2, 2:] = np.eye(2)
    J[2:, :2] = -K - np.diag(3 * K3 * y[:2] ** 2)
    return J


def _equilibrium():
    q = np.linalg.solve(K, F)
    for _ in range(50):  # Newton on K q + K3 q^3 = F
        q = q - np.linalg.solve(K + np.diag(3 * K3 * q**2), K @ q + K3 * q**3 - F)
    return q


def _run(q0, t_end=0.2):
    mon: list = []
    y0 = np.concatenate([q0, np.zeros(2)])
    sol = solve_ivp(_fun, (0.0, t_end), y0, method=GeneralizedAlpha, jac=_jac, monitor=mon)
    return sol, mon[0]


def test_a_start_at_rest_takes_the_planned_steps_and_stays_there():
    q_eq = _equilibrium()
    sol, sv = _run(q_eq)
    w1 = np.sqrt(np.linalg.eigvalsh(K + np.diag(3 * K3 * q_eq**2))[0])
    assert sv.info["newton_scale_floor"] == pytest.approx(w1**2 * np.max(np.abs(q_eq)), rel=1e-9)
    # without the floor (scale |a0| ~ 4e-12): 766 steps, 5 halvings, 2631 Newton iterations
    assert sv.halvings == 0 and sol.success and sol.t.size - 1 == sv.info["steps_planned"]
    assert sv.newton_iterations == sv.info["steps_planned"]  # one correction per step, below 1e-3 tol
    assert np.max(np.abs(sol.y[:2] - q_eq[:, None])) < 1e-12


def test_a_moving_start_keeps_its_accelerations_as_the_scale(monkeypatch):
    # released from q = 0 (not at rest) under forces 1e4 times smaller (a mild swing): |a0| = |F|
    # is the scale (the floor is 0 at q0 = 0), and the run is the one before the floor
    monkeypatch.setattr(sys.modules[__name__], "F", F * 1e-4)
    sol, sv = _run(np.zeros(2))
    f = np.array([3.0, -1.0])
    assert sv.info["newton_scale_floor"] == 0.0 and sv.a_scale >= np.max(np.abs(f))
    assert sol.success and sv.halvings == 0
    # the trapezoidal rule conserves this undamped system's energy to O(h^2), without drift
    q, v = sol.y[:2], sol.y[2:]
    E = 0.5 * np.sum(v * v, 0) + 0.5 * np.einsum("it,ij,jt->t", q, K, q) + 0.25 * K3 * np.sum(q**4, 0) - f @ q
    assert np.ptp(E) < 1e-2 * np.max(np.abs(f @ q))
