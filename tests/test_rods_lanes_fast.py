"""The compiled inputs of the spatial Jacobian lanes (:mod:`fea_reference.rods.lane_inputs`) held to
their numpy twin (the numpy code of :func:`fea_reference.rods.spatial_lanes.lanes`): start states,
step lengths, start rotations and the linearised span flow on every coloured complex-step lane, and
the lanes' residual rows and Jacobian columns built from them."""

import threading

import numpy as np
import pytest

from fea_reference.rods import RodsOptions
from fea_reference.rods import flow_jacobian as fj
from fea_reference.rods import spatial_lanes as sl
from fea_reference.rods.solve import build_problem, initial_guess
from vp_model import LoadCase, prototype
from vp_model.backend import numba_importable
from vp_model.loadcase import bind

D = prototype()
pytestmark = pytest.mark.skipif(not numba_importable()[0], reason="numba unavailable")


def _lanes(holes, tension_at="actuator", g=9.81, mu=0.0):
    load = bind(LoadCase(tensions_n={"1-2": 25.0, "2-1": 10.0}, gravity_m_s2=g), D)
    _, prob = build_problem(D, load, RodsOptions(holes=holes, tension_at=tension_at), False)
    if mu:
        prob.mu, prob.fric_eps = mu, 1e-3
        prob.refresh_sparsity()
    x = initial_guess(prob) + 1e-3 * np.random.default_rng(5).standard_normal(prob.unk.n)  # generic, bent
    fj.residual(prob, x)
    cap = prob._memo[3]
    colors = prob.sparsity[1]
    X = np.zeros((colors.max() + 1, x.size + 1), dtype=complex)
    X[:, :-1] = x
    X[colors, np.arange(x.size)] += 1j * 1e-30
    return prob, x, X, fj._spatial_jacobian(prob, cap["S"], cap["h"])


def _numpy_inputs(prob, xp, lin):
    """The numpy code of ``lanes`` up to the algebra (its twin), literally."""
    E0, J, R0, dR = lin
    S, h = sl._starts(prob, xp)
    B, nd, nb = h.shape
    psi = np.imag(S[..., 3:6]).reshape(B, nd * nb, 3).transpose(1, 0, 2)
    Rs = R0 + 1j * (psi @ dR.reshape(nd * nb, 3, 9)).transpose(1, 0, 2).reshape(B, nd, nb, 3, 3)
    z = np.concatenate([np.imag(S[..., 3:12]), np.imag(h)[..., None]], axis=-1).reshape(B, nd * nb, 10)
    im = (z.transpose(1, 0, 2) @ J.reshape(nd * nb, 10, 18)).transpose(1, 0, 2).reshape(B, nd, nb, 18)
    P = E0[0] + 1j * (np.imag(S[..., 0:3]) + im[..., 0:3])
    R = E0[1] + 1j * im[..., 3:12].reshape(B, nd, nb, 3, 3)
    return S, h, Rs, P, R, E0[2] + 1j * im[..., 12:15], E0[3] + 1j * im[..., 15:18]


@pytest.mark.parametrize(
    "holes,tension_at,g,mu",
    [("free", "actuator", 9.81, 0.0), ("tied", "actuator", 9.81, 0.0), ("tied", "plate", 0.0, 0.3)],
)
def test_compiled_lane_inputs_equal_their_numpy_twin(holes, tension_at, g, mu):
    prob, _, X, lin = _lanes(holes, tension_at, g, mu)
    new = [a.copy() for a in sl._compiled_inputs(prob, X, lin)]
    ref = _numpy_inputs(prob, X, lin)
    names = ("S", "h", "Rs", "P", "R", "N", "M")
    for name, a, b in zip(names, new, ref):
        assert a.shape == b.shape, name
        scale = max(1.0, np.max(np.abs(np.real(b))))
        assert np.max(np.abs(np.real(a) - np.real(b))) <= 1e-15 * scale, name
        im_scale = np.max(np.abs(np.imag(b)))
        assert np.max(np.abs(np.imag(a) - np.imag(b))) <= 1e-14 * im_scale, name
        assert np.array_equal(np.imag(a) == 0.0, np.imag(b) == 0.0), name  # the same exact zeros
    assert np.count_nonzero(np.imag(new[3])) > X.shape[0]  # the lanes carry steps through the flow


@pytest.mark.parametrize("holes,mu", [("free", 0.0), ("tied", 0.0), ("tied", 0.3)])
def test_lanes_with_compiled_inputs_equal_the_numpy_inputs(holes, mu):
    """The lanes' residual rows (real) and Jacobian columns (imaginary / h) through the algebra."""
    prob, _, X, lin = _lanes(holes, mu=mu)
    new = sl.lanes(prob, X, lin, padded=True)
    sl.COMPILED_INPUTS[0] = False
    try:
        ref = sl.lanes(prob, X, lin, padded=True)
    finally:
        sl.COMPILED_INPUTS[0] = True
    assert np.max(np.abs(np.real(new) - np.real(ref))) <= 1e-15 * max(1.0, np.max(np.abs(np.real(ref))))
    Dn, Dr = np.imag(new) / 1e-30, np.imag(ref) / 1e-30
    assert np.max(np.abs(Dn - Dr) / (np.max(np.abs(Dr), axis=0) + 1e-300)) < 1e-13
    assert np.array_equal(Dn == 0.0, Dr == 0.0)


def test_lane_buffers_are_per_thread():
    """The work arrays are kept per thread: a Jacobian formed in another thread equals this one's."""
    prob, x, _, _ = _lanes("free")
    _, J0 = fj.flow_jacobian(prob, x)
    out = {}

    def other():
        prob._memo = None
        out["J"] = fj.flow_jacobian(prob, x)[1]

    t = threading.Thread(target=other)
    t.start()
    t.join()
    assert np.array_equal(J0.Jp.data, out["J"].Jp.data)
