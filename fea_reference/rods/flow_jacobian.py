"""The fast path of the shooting solver: compiled span flows and a linearised-flow Jacobian.

The residual of multiple shooting is r(X) = A(X, E(S(X), h(X))): start states S and step
lengths h from the unknowns, every span's end state E by the integrator (:mod:`.flow_kernels`
compiled, or the numpy RK4 / RKMK4 of the shooting classes), and the jump / hole / balance
algebra A.  The previous path differentiates all of it by complex steps, one lane per colour
of the Jacobian's columns (29 planar, 84-96 spatial lanes on the prototype), each lane
integrating every span.  But a span's end state depends on its own inputs only: planar
theta, n_x, n_z, m and h (x and z enter as a translation), spatial psi (R = exp[psi]x),
n, m and h (p a translation) -- 5 / 10 directions.  So:

1. one complex-step integration of every span with 5 / 10 lanes at the real point gives the
   span-flow Jacobians dE/dz (exact to round-off, as the previous path's lanes);
2. the coloured lanes run through A with the flow replaced by its linearisation
   E0 + i (dE/dz) Im z (for a complex step of size 1e-30 this *is* the complex-step value
   of the flow, to round-off), so no lane integrates anything;
3. the Jacobian is assembled straight into compressed sparse columns from the cached
   pattern (no dense n x n array), in disk order for SuperLU (:mod:`.disk_order`);
4. spatial, numba in use: the algebra A on the lanes (and at real points) is compiled, a
   lane's items without an imaginary part taken from the real point
   (:mod:`.spatial_algebra`, driven by :mod:`.spatial_lanes`; numpy on the lanes had been
   ~3/4 of a spatial Newton iteration), the start rotations and their complex steps in one
   compiled call, the lanes' derivatives gathered into the CSC data by a cached index, and
   SuperLU reuses the pattern's COLAMD column order
   (:meth:`.disk_order.DiskOrderedJacobian.factor`);
5. the lanes' start states and linearised flow (the ~3 MB of complex inputs of the spatial
   algebra per Jacobian) by the compiled :mod:`.lane_inputs` into work arrays kept per thread
   (numpy had been ~half of the Jacobian's time; :func:`issue26_fast_path` is the path before).

Same Newton, same residual, same pattern: the iterates agree with the previous path to
round-off (``tests/test_rods_fast.py``).  The quadratures (energies, int p ds) enter only the
recorded results, not r, so the linearised lanes carry their real values.
"""

from __future__ import annotations

import contextlib

import numpy as np

__all__ = [
    "compiled_expm",
    "compiled_flow",
    "dense_jacobian",
    "directional_derivatives",
    "flow_jacobian",
    "issue26_fast_path",
    "lane_derivatives",
    "previous_fast_path",
    "residual",
    "uses_numba",
]

_H = 1e-30
#: [True]: the spatial residual's algebra on the lanes and at real points by the compiled
#: :mod:`.spatial_algebra` (where numba is used); [False]: the previous fast path (numpy)
COMPILED_ALGEBRA = [True]
_NUMBA: list = []
_COEF: list = []


def uses_numba() -> bool:
    """True when the span flows run compiled (the suite's backend rule, :mod:`vp_model.backend`)."""
    if not _NUMBA:
        from vp_model.backend import resolve

        _NUMBA.append(resolve("auto") == "numba")
    return _NUMBA[0]


def _series_coefficients():
    if not _COEF:
        from .shooting_spatial import _A, _B

        _COEF.extend([np.array(_A), np.array(_B)])
    return _COEF[0], _COEF[1]


def compiled_expm(psi):
    """exp([psi]x) (..., 3, 3) as :func:`.shooting_spatial.expm_so3`, by :mod:`.flow_kernels`."""
    from .shooting_spatial import expm_so3

    if not uses_numba():
        return expm_so3(psi)
    from .flow_kernels import expm_batch

    cplx = np.iscomplexobj(psi)
    flat = np.ascontiguousarray(psi, dtype=complex).reshape(-1, 3)
    out = expm_batch(flat, *_series_coefficients()).reshape(psi.shape + (3,))
    return out if cplx else np.real(out)


def _active(prob):
    """(nd, nb): spans some residual reads (the core's, a rod's up to its end disk)."""
    nd = prob.lay.n_disks
    return np.concatenate([np.ones((nd, 1), dtype=bool), prob.reach], axis=1)


def _kernel_flow(prob, y, h, trace, tangents=None):
    """The compiled flow (real): end states as ``prob._integrate`` and, with ``tangents``
    (planar (dy0, dh), spatial (dR0, dn0, dm0, dh)), the end tangents."""
    from .flow_kernels import planar_tangent_flow

    h = np.ascontiguousarray(h, dtype=float)
    B, nd, nb = h.shape
    ns = prob.steps + 1
    if prob.planar:
        Y0 = np.ascontiguousarray(np.stack(np.broadcast_arrays(*y)), dtype=float)
        dy0, dh = tangents if tangents is not None else (np.zeros((B, nd, nb, 0, 6)), np.zeros((B, nd, nb, 0)))
        tr = np.empty((B, nd, ns, nb, 2) if trace is not None else (0,) * 5)
        out, dout = planar_tangent_flow(Y0, h, dy0, dh, prob.ei, prob.wx, prob.wz, prob.steps, tr)
        out, dout = tuple(out), (dout,)
    else:
        from .spatial_kernel import spatial_tangent_flow

        if tangents is None:
            tangents = (np.zeros((B, nd, nb, 0, 3, 3)), np.zeros((B, nd, nb, 0, 3)), np.zeros((B, nd, nb, 0, 3)))
            tangents += (np.zeros((B, nd, nb, 0)),)
        p, R, n, m = (np.ascontiguousarray(a, dtype=float) for a in y[:4])
        tr = np.empty((B, nd, ns, nb, 3) if trace is not None else (0,) * 5)
        res = spatial_tangent_flow(
            p, R, n, m, h, *tangents, prob.kinv, np.ascontiguousarray(prob.w), prob.steps,
            *_series_coefficients(), _active(prob), tr,
        )  # fmt: skip
        out, dout = res[:7], res[7:]
    if trace is not None:
        trace[:] = [tr[:, :, i] for i in range(ns)]
    return out, dout


def compiled_flow(prob, y, h, trace):
    """Span end states as ``prob._integrate`` (same tuple), by the compiled kernels for real
    inputs; the numpy integrator for complex ones or where numba is not used."""
    if not uses_numba() or np.iscomplexobj(h) or any(np.iscomplexobj(a) for a in y):
        return prob._integrate(y, h, trace)
    return _kernel_flow(prob, y, h, trace)[0]


def _planar_jacobian(prob, y0, h0):
    """(E0, J): end states (10, nd, nb) and their derivatives (6 outputs, 5 directions, nd, nb)
    in theta, n_x, n_z, m, h: tangent kernel, or complex steps through the numpy RK4."""
    nd, nb = h0.shape[1:]
    y0 = [np.real(np.broadcast_to(a, h0.shape)) for a in y0]
    h0 = np.real(h0)
    if uses_numba():
        dy0, dh = np.zeros((1, nd, nb, 5, 6)), np.zeros((1, nd, nb, 5))
        dy0[..., [0, 1, 2, 3], [2, 3, 4, 5]] = 1.0
        dh[..., 4] = 1.0
        out, (dout,) = _kernel_flow(prob, y0, h0, None, (dy0, dh))
        return [a[0] for a in out], dout[0].transpose(3, 2, 0, 1)
    Y = np.empty((10, 5, nd, nb), dtype=complex)
    Y[:] = np.stack(y0)
    hl = np.repeat(h0, 5, axis=0).astype(complex)
    Y[[2, 3, 4, 5], [0, 1, 2, 3]] += 1j * _H
    hl[4] += 1j * _H
    out = prob._integrate(tuple(Y), hl, None)
    return [np.real(a[0]) for a in out], np.stack([np.imag(out[c]) / _H for c in range(6)])


def _linear_planar(prob, y0, h0):
    """flow(y, h, trace, S) for complex lanes: the planar flow linearised at (y0, h0)."""
    E0, J = _planar_jacobian(prob, y0, h0)

    def flow(y, h, trace, S):
        z = np.stack([np.imag(y[2]), np.imag(y[3]), np.imag(y[4]), np.imag(y[5]), np.imag(h)])  # (5, B, nd, nb)
        im = np.einsum("cdkj,dbkj->cbkj", J, z)
        im[0] += np.imag(y[0])
        im[1] += np.imag(y[1])
        B = h.shape[0]
        return tuple(E0[c] + 1j * im[c] for c in range(6)) + tuple(
            np.broadcast_to(E0[c], (B,) + E0[c].shape) for c in range(6, 10)
        )

    return flow


def _spatial_jacobian(prob, S0, h0):
    """(E0, J, R0, dR0): end states (p, R, n, m, ...), J (nd, nb, 10 directions, 18 outputs
    p, R, n, m) in psi, n, m, h (tangent kernel, or complex steps through the numpy RKMK4),
    the start rotations and their derivatives (nd, nb, 3, 3, 3) in psi."""
    from .shooting_spatial import expm_so3

    S0, h0 = np.real(S0), np.real(h0)
    nd, nb = h0.shape[1:]
    if _compiled_algebra(prob):  # start rotations and their complex steps in one compiled call
        lanes = np.repeat(S0[..., 3:6], 4, axis=0).astype(complex)  # (4, nd, nb, 3)
        lanes[[1, 2, 3], :, :, [0, 1, 2]] += 1j * _H
        Rl = compiled_expm(lanes)
        R0, dRpsi = np.real(Rl[0]), np.moveaxis(np.imag(Rl[1:]) / _H, 0, 2)
        dR0, dn0, dm0, dh = _seeds(nd, nb)
        dR0[0, :, :, :3] = dRpsi
        y0 = (S0[..., 0:3], R0[None], S0[..., 6:9], S0[..., 9:12])
        out, dout = _kernel_flow(prob, y0, h0, None, (dR0, dn0, dm0, dh))
        J = np.concatenate([a[0].reshape(nd, nb, 10, -1) for a in dout], axis=-1)
        return [a[0] for a in out], J, R0, dRpsi
    psi = np.repeat(S0[..., 3:6], 3, axis=0).astype(complex)  # (3, nd, nb, 3)
    psi[[0, 1, 2], :, :, [0, 1, 2]] += 1j * _H
    Rl = expm_so3(psi)
    dRpsi = np.moveaxis(np.imag(Rl) / _H, 0, 2)  # (nd, nb, 3 directions, 3, 3)
    R0 = prob._rotations(S0[0, ..., 3:6])
    if uses_numba():
        dR0 = np.zeros((1, nd, nb, 10, 3, 3))
        dR0[0, :, :, :3] = dRpsi
        dn0, dm0, dh = np.zeros((1, nd, nb, 10, 3)), np.zeros((1, nd, nb, 10, 3)), np.zeros((1, nd, nb, 10))
        dn0[..., [3, 4, 5], [0, 1, 2]] = 1.0
        dm0[..., [6, 7, 8], [0, 1, 2]] = 1.0
        dh[..., 9] = 1.0
        y0 = (S0[..., 0:3], compiled_expm(S0[..., 3:6]), S0[..., 6:9], S0[..., 9:12])
        out, dout = _kernel_flow(prob, y0, h0, None, (dR0, dn0, dm0, dh))
        J = np.concatenate([a[0].reshape(nd, nb, 10, -1) for a in dout], axis=-1)
        return [a[0] for a in out], J, R0, dRpsi
    S = np.repeat(S0, 10, axis=0).astype(complex)  # (10, nd, nb, 12)
    hl = np.repeat(h0, 10, axis=0).astype(complex)
    for d in range(9):
        S[d, :, :, 3 + d] += 1j * _H
    hl[9] += 1j * _H
    yl = (S[..., 0:3], expm_so3(S[..., 3:6]), S[..., 6:9], S[..., 9:12])
    out = prob._integrate(yl + (0.0 * hl, 0.0 * hl, 0.0 * S[..., 0:3]), hl, None)
    J = np.concatenate([np.imag(a).reshape(10, nd, nb, -1) for a in out[:4]], axis=-1) / _H
    return [np.real(a[0]) for a in out], np.moveaxis(J, 0, 2), R0, dRpsi


_SEEDS: dict = {}


def _seeds(nd, nb):
    """The input tangents of the spatial span flow: dR0 (rows 0-2 the caller's dR/dpsi), the unit
    directions in n (3-5), m (6-8) and h (9); cached per shape (dR0's psi rows overwritten)."""
    if (nd, nb) not in _SEEDS:
        dR0 = np.zeros((1, nd, nb, 10, 3, 3))
        dn0, dm0, dh = np.zeros((1, nd, nb, 10, 3)), np.zeros((1, nd, nb, 10, 3)), np.zeros((1, nd, nb, 10))
        dn0[..., [3, 4, 5], [0, 1, 2]] = 1.0
        dm0[..., [6, 7, 8], [0, 1, 2]] = 1.0
        dh[..., 9] = 1.0
        _SEEDS[nd, nb] = (dR0, dn0, dm0, dh)
    return _SEEDS[nd, nb]


def _linear_spatial(prob, S0, h0):
    """flow(y, h, trace, S) for complex lanes: the spatial flow linearised at the real point."""
    E0, J, R0, dR = _spatial_jacobian(prob, S0, h0)
    nd, nb = h0.shape[1:]
    J = np.ascontiguousarray(J.reshape(nd * nb, 10, 18))  # one batched matmul per lane call
    dR = np.ascontiguousarray(dR.reshape(nd * nb, 3, 9))

    def rotations(psi):  # exp([psi]x) of the lanes, linearised as the flow
        B = psi.shape[0]
        im = (np.imag(psi).reshape(B, nd * nb, 3).transpose(1, 0, 2) @ dR).transpose(1, 0, 2)
        return R0 + 1j * im.reshape(B, nd, nb, 3, 3)

    def flow(y, h, trace, Sl):
        B = h.shape[0]
        z = np.concatenate([np.imag(Sl[..., 3:12]), np.imag(h)[..., None]], axis=-1)  # (B, nd, nb, 10)
        im = (z.reshape(B, nd * nb, 10).transpose(1, 0, 2) @ J).transpose(1, 0, 2).reshape(B, nd, nb, 18)
        p = E0[0] + 1j * (np.imag(y[0]) + im[..., 0:3])
        R = E0[1] + 1j * im[..., 3:12].reshape(B, nd, nb, 3, 3)
        n = E0[2] + 1j * im[..., 12:15]
        m = E0[3] + 1j * im[..., 15:18]
        return (p, R, n, m) + tuple(np.broadcast_to(E0[c], (B,) + E0[c].shape) for c in range(4, 7))

    flow.rotations = rotations
    return flow


def residual(prob, x: np.ndarray) -> np.ndarray:
    """r(x) (real) of a shooting problem; remembers the span inputs of this x for the
    Jacobian that Newton asks for next at an accepted step."""
    x = np.array(x, dtype=float)
    if _compiled_algebra(prob):
        from .spatial_lanes import residual as compiled_residual

        r, cap = compiled_residual(prob, x)
        prob._memo = (_state(prob), x, r, cap)
        return r
    cap = {}

    def base(y, h, trace, S):
        cap.update(y=y, h=h, S=S)
        return compiled_flow(prob, y, h, trace)

    r = prob(x[None, :], flow=base)[0]
    prob._memo = (_state(prob), x, r, cap)
    return r


@contextlib.contextmanager
def previous_fast_path():
    """Within: the fast path as it was before the compiled algebra (issue 26), for the benchmark
    and the tests: the spatial algebra in numpy (:data:`COMPILED_ALGEBRA`), COLAMD at every
    factorisation (:attr:`.disk_order.DiskOrderedJacobian.fixed_order`) and a Jacobian at every
    iterate (:data:`.newton.LAZY_JACOBIAN`).  (The planar start is ``RodsOptions.planar_start``.)"""
    from .disk_order import DiskOrderedJacobian
    from .newton import LAZY_JACOBIAN

    saved = (COMPILED_ALGEBRA[0], DiskOrderedJacobian.fixed_order, LAZY_JACOBIAN[0])
    COMPILED_ALGEBRA[0], DiskOrderedJacobian.fixed_order, LAZY_JACOBIAN[0] = False, False, False
    try:
        yield
    finally:
        COMPILED_ALGEBRA[0], DiskOrderedJacobian.fixed_order, LAZY_JACOBIAN[0] = saved


@contextlib.contextmanager
def issue26_fast_path():
    """Within: the fast path as it was after issue 26, for the benchmark and the tests: the
    Jacobian lanes' start states and linearised flow in numpy
    (:data:`.spatial_lanes.COMPILED_INPUTS`) and out-of-plane loads, the planar path and the
    planar solve of in-plane spatial loads from the straight guess with plain Newton
    (:data:`.rotated_start.TURNED_START`, :data:`.arc_start.ARC_START`)."""
    from .arc_start import ARC_START
    from .rotated_start import TURNED_START
    from .spatial_lanes import COMPILED_INPUTS

    saved = (COMPILED_INPUTS[0], TURNED_START[0], ARC_START[0])
    COMPILED_INPUTS[0], TURNED_START[0], ARC_START[0] = False, False, False
    try:
        yield
    finally:
        COMPILED_INPUTS[0], TURNED_START[0], ARC_START[0] = saved


def _compiled_algebra(prob) -> bool:
    """The spatial residual algebra compiled (:mod:`.spatial_algebra`): numba in use and
    :data:`COMPILED_ALGEBRA` on (off: the previous fast path, numpy algebra on the lanes)."""
    return COMPILED_ALGEBRA[0] and not prob.planar and uses_numba()


def _state(prob):
    """What r depends on beside x: the problem object, its layout (tensions), friction."""
    return (id(prob), id(prob.lay), prob.lay.tension.tobytes(), prob.mu, prob.fric_eps)


def flow_jacobian(prob, x: np.ndarray):
    """r(x) (real) and J = dr/dx (:class:`.disk_order.DiskOrderedJacobian`: sparse, in disk
    order for the LU) of a shooting problem by the linearised flow."""
    from .disk_order import DiskOrderedJacobian

    pattern, colors = prob.sparsity
    r, D = lane_derivatives(prob, x, colors)
    if _compiled_algebra(prob):
        return r, DiskOrderedJacobian.from_lanes(prob, pattern, colors, D)
    return r, DiskOrderedJacobian.from_values(prob, pattern, lambda rows, cols: D[colors[cols], rows])


def directional_derivatives(prob, x: np.ndarray, seeds: np.ndarray, chunk: int = 128) -> np.ndarray:
    """J s for every row s of ``seeds`` (L, n): (L, rows), ``chunk`` lanes per residual call
    through the linearised flow (bounded memory on large designs)."""
    x = np.asarray(x, dtype=float)
    lane_derivatives(prob, x, np.zeros(x.size, dtype=int))  # fills the memo
    cap = prob._memo[3]
    lin = _linear_planar(prob, cap["y"], cap["h"]) if prob.planar else _linear_spatial(prob, cap["S"], cap["h"])
    out = []
    for a in range(0, seeds.shape[0], chunk):
        X = x[None, :] + 1j * _H * seeds[a : a + chunk]
        out.append(np.imag(prob(X, flow=lin)) / _H)
    return np.concatenate(out, axis=0)


def dense_jacobian(prob, x: np.ndarray) -> np.ndarray:
    """The dense J (rows, n), one lane per column."""
    return directional_derivatives(prob, x, np.eye(np.asarray(x).size)).T


def lane_derivatives(prob, x: np.ndarray, colors: np.ndarray):
    """r(x) and D (colours, rows): D[c] = Im r(x + i h sum_{colors[j] = c} e_j) / h, the
    coloured complex-step lanes through the linearised flow."""
    x = np.asarray(x, dtype=float)
    memo = getattr(prob, "_memo", None)
    if memo is None or memo[0] != _state(prob) or not np.array_equal(memo[1], x):
        residual(prob, x)
        memo = prob._memo
    _, _, r, cap = memo
    nc = int(colors.max()) + 1
    if _compiled_algebra(prob):
        from .spatial_lanes import lanes

        X = np.zeros((nc, x.size + 1), dtype=complex)  # padded for the kernels
        X[:, :-1] = x
        X[colors, np.arange(x.size)] += 1j * _H
        return r, np.imag(lanes(prob, X, _spatial_jacobian(prob, cap["S"], cap["h"]), padded=True)) / _H
    X = np.repeat(x[None, :].astype(complex), nc, axis=0)
    X[colors, np.arange(x.size)] += 1j * _H
    if prob.planar:
        lin = _linear_planar(prob, cap["y"], cap["h"])
    else:
        lin = _linear_spatial(prob, cap["S"], cap["h"])
    return r, np.imag(prob(X, flow=lin)) / _H
