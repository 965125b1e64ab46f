"""Drivers of the compiled spatial residual algebra (:mod:`.spatial_algebra`).

:func:`lanes` evaluates the spatial shooting residual on the coloured complex-step lanes of
:mod:`.flow_jacobian` through the linearised flow, :func:`residual` at a real point through
the compiled flow: the same numbers as :meth:`.SpatialShooting.__call__` with the same flow,
to round-off (the numpy twin; ``tests/test_rods_spatial_algebra.py``).  The index tables
(where each unknown sits, where each residual block starts) are built once per problem
structure (:func:`plan`).
"""

from __future__ import annotations

import threading

import numpy as np

__all__ = ["COMPILED_INPUTS", "lanes", "plan", "residual"]

_PLANS: dict = {}
#: [True]: the lanes' start states and linearised flow by the compiled :mod:`.lane_inputs`;
#: [False]: by the numpy code of :func:`lanes` (its twin, the path before)
COMPILED_INPUTS = [True]


def plan(prob) -> dict:
    """Index tables of ``prob``'s unknowns and residual rows, cached per structure."""
    unk, lay = prob.unk, prob.lay
    key = (id(unk), prob.tied)
    hit = _PLANS.get(key)
    if hit is not None and hit[0] is unk:
        return hit[1]
    reach, held, su = prob.reach, prob.held, prob.span_unknown  # (nd, nr)
    nd, nr = reach.shape
    row_pos = np.full((nd, nr), -1, dtype=np.int64)
    row_slope = np.full((nd, nr), -1, dtype=np.int64)
    row_jr = np.full((nd, nr), -1, dtype=np.int64)
    row_jc = np.full(nd, -1, dtype=np.int64)
    c = 0
    for mask, rows, width in ((reach, row_pos, 3), (held, row_slope, 2)):
        for k, r in zip(*np.nonzero(mask)):
            rows[k, r] = c
            c += width
    for k, r in zip(*np.nonzero(su[1:])):
        row_jr[k + 1, r] = c
        c += 12
    for k in range(1, nd):
        row_jc[k] = c
        c += 12
    if c + 6 != unk.n:
        raise AssertionError(f"spatial algebra plan: {c + 6} residual rows for {unk.n} unknowns")

    def i64(a):
        return np.ascontiguousarray(a, dtype=np.int64)

    out = {
        "idx": (i64(unk.force), i64(unk.couple), i64(unk.ell)),
        "masks": tuple(np.ascontiguousarray(a, dtype=np.bool_) for a in (prob.holes, prob.ends, held, su)),
        "rows": (row_pos, row_slope, row_jr, row_jc, unk.n - 6),
        "term": i64(lay.term),
        "starts": (i64(unk.core_state), i64(unk.rod_state), i64(unk.core0), i64(unk.base), i64(unk.ell)),
    }
    _PLANS[key] = (unk, out)
    return out


def _geo(prob):
    lay = prob.lay
    f = np.ascontiguousarray
    geo = (f(lay.hole_local_m, dtype=float), f(lay.rod_ei, dtype=float), f(lay.disk_mass_kg, dtype=float))
    geo += (f(lay.gravity, dtype=float), plan(prob)["term"])
    scal = (float(lay.spans_m[0]), float(lay.force_scale()), float(lay.moment_scale()))
    return geo, scal + (bool(prob.tied), float(prob.mu))


def _starts(prob, xp):
    """Start states S (B, nd, nb, 12) and step lengths h (B, nd, nb) of the padded lanes xp, as
    :meth:`.SpatialShooting.__call__` builds them."""
    lay, unk = prob.lay, prob.unk
    B, nd = xp.shape[0], lay.n_disks
    S = np.concatenate([xp[:, unk.core_state][:, :, None, :], np.transpose(xp[:, unk.rod_state], (0, 2, 1, 3))], axis=2)
    S[:, 0] = 0.0
    S[:, 0, 0, 6:12] = xp[:, unk.core0]
    base = xp[:, unk.base]
    m0 = base[:, :, 2:4]
    S[:, 0, 1:, 0:3] = lay.hole_local_m
    S[:, 0, 1:, 6:8] = base[:, :, 0:2]
    S[:, 0, 1:, 8] = lay.tension - (np.sum(m0 * m0, axis=-1) / (2 * lay.rod_ei) if prob.actuator else 0.0)
    S[:, 0, 1:, 9:11] = m0
    ell = np.transpose(xp[:, unk.ell], (0, 2, 1))
    h = np.concatenate([np.broadcast_to(lay.spans_m[None, :, None], (B, nd, 1)), ell], axis=2) / prob.steps
    return np.ascontiguousarray(S), np.ascontiguousarray(h)


def _friction(prob, xp):
    """phi (B, nd, nr) complex: the axial friction force at each hole (:func:`.friction.friction_force`,
    the numpy twin's expressions); zeros without friction."""
    from .friction import friction_force

    unk = prob.unk
    if not prob.mu:
        return np.zeros((xp.shape[0],) + prob.reach.shape, dtype=complex)
    frc = np.transpose(xp[:, unk.force], (0, 2, 1, 3))
    fn = np.sqrt(frc[..., 0] ** 2 + frc[..., 1] ** 2 + 1e-300)
    phi = friction_force(prob, np.transpose(xp[:, unk.ell], (0, 2, 1)), fn)
    return np.ascontiguousarray(phi, dtype=complex)


def _algebra(prob, xp, S, h, Rs, P, R, N, M, skip: bool = False):
    """The residual rows of the lanes; ``skip``: every item without an imaginary part in a lane
    from the real point's values (one real lane first), the lanes' Jacobian columns only
    changing where their inputs do (see :func:`.spatial_algebra.lane_algebra`)."""
    from .spatial_algebra import lane_algebra

    pl = plan(prob)
    nd, nb = h.shape[1:]
    n = prob.unk.n
    geo, scal = _geo(prob)
    phi = _friction(prob, xp)
    base = tuple(np.zeros((nd, nb - 1, 3), dtype=complex) for _ in range(3))
    base += (np.zeros((nd, 3), dtype=complex), np.zeros((nd, 3), dtype=complex), np.zeros(n, dtype=complex))
    args = (pl["idx"], pl["masks"], pl["rows"], geo, scal)
    if skip:  # the real point (the lanes' common real parts) fills ``base``
        real = [np.ascontiguousarray(np.real(a[:1]), dtype=complex) for a in (xp, S, h, Rs, P, R, N, M, phi)]
        lane_algebra(*real, *args, np.zeros((1, n), dtype=complex), base, False)
    out = np.zeros((xp.shape[0], n), dtype=complex)
    lane_algebra(xp, S, h, Rs, P, R, N, M, phi, *args, out, base, skip)
    return out


def _padded(X):
    X = np.atleast_2d(X)
    xp = np.zeros((X.shape[0], X.shape[1] + 1), dtype=complex)
    xp[:, :-1] = X
    return xp


def lanes(prob, X, lin, padded: bool = False, skip: bool = True) -> np.ndarray:
    """r(X) (B, n) complex of the lanes X (B, n) through the flow linearised at the real point,
    ``lin`` = (E0, J, R0, dR) of :func:`.flow_jacobian._spatial_jacobian` (as its
    ``_linear_spatial``: E0 + i (dE/dz) Im z, the start rotations R0 + i (dR/dpsi) Im psi);
    ``padded``: X is (B, n + 1) complex with a zero last column already; ``skip``: see
    :func:`_algebra` (False: every item of every lane computed, as the numpy twin)."""
    E0, J, R0, dR = lin
    xp = X if padded else _padded(X)
    if COMPILED_INPUTS[0]:
        return _algebra(prob, xp, *_compiled_inputs(prob, xp, lin), skip=skip)
    S, h = _starts(prob, xp)
    B, nd, nb = h.shape
    psi = np.imag(S[..., 3:6]).reshape(B, nd * nb, 3).transpose(1, 0, 2)
    Rs = R0 + 1j * (psi @ dR.reshape(nd * nb, 3, 9)).transpose(1, 0, 2).reshape(B, nd, nb, 3, 3)
    z = np.concatenate([np.imag(S[..., 3:12]), np.imag(h)[..., None]], axis=-1).reshape(B, nd * nb, 10)
    im = (z.transpose(1, 0, 2) @ J.reshape(nd * nb, 10, 18)).transpose(1, 0, 2).reshape(B, nd, nb, 18)
    P = E0[0] + 1j * (np.imag(S[..., 0:3]) + im[..., 0:3])
    R = E0[1] + 1j * im[..., 3:12].reshape(B, nd, nb, 3, 3)
    N, M = E0[2] + 1j * im[..., 12:15], E0[3] + 1j * im[..., 15:18]
    c = [np.ascontiguousarray(a, dtype=complex) for a in (Rs, P, R, N, M)]
    return _algebra(prob, xp, S, h, *c, skip=skip)


def _compiled_inputs(prob, xp, lin):
    """(S, h, Rs, P, R, N, M) of the lanes by :func:`.lane_inputs.lane_inputs`."""
    from .lane_inputs import lane_inputs

    E0, J, R0, dR = lin
    lay, f = prob.lay, np.ascontiguousarray
    real = tuple(f(a, dtype=float) for a in (E0[0], E0[1], E0[2], E0[3], J, R0, dR))
    geo = (f(lay.hole_local_m, dtype=float), f(lay.tension, dtype=float), f(lay.rod_ei, dtype=float))
    B, (nd, nb) = xp.shape[0], R0.shape[:2]
    out = _buffers((B, nd, nb))
    lane_inputs(
        f(xp, dtype=complex), *plan(prob)["starts"], *geo, bool(prob.actuator),
        f(lay.spans_m, dtype=float), int(prob.steps), real, out,
    )  # fmt: skip
    return out


_LOCAL = threading.local()


def _buffers(shape):
    """(S, h, Rs, P, R, N, M) work arrays of the lanes, kept per thread and shape: each Jacobian
    overwrites them (~3 MB on the prototype; fresh pages cost more than the kernel that fills them)."""
    store = getattr(_LOCAL, "buffers", None)
    if store is None or store[0] != shape:
        B, nd, nb = shape
        dims = ((12,), (), (3, 3), (3,), (3, 3), (3,), (3,))
        store = (shape, tuple(np.empty((B, nd, nb) + d, dtype=complex) for d in dims))
        _LOCAL.buffers = store
    return store[1]


def residual(prob, x: np.ndarray):
    """(r(x) real, the span inputs {y, h, S} of this x) by the compiled flow and algebra."""
    from .flow_jacobian import _kernel_flow, compiled_expm

    xp = _padded(np.asarray(x, dtype=float)[None, :])
    S, h = _starts(prob, xp)
    S0, h0 = np.real(S), np.real(h)
    zero = np.zeros(h0.shape)
    y = (S0[..., 0:3], compiled_expm(S0[..., 3:6]), S0[..., 6:9], S0[..., 9:12], zero, zero)
    y += (np.zeros(S0[..., 0:3].shape),)
    p, R, n, m = _kernel_flow(prob, y, h0, None)[0][:4]
    c = [np.ascontiguousarray(a, dtype=complex) for a in (y[1], p, R, n, m)]
    r = _algebra(prob, xp, S, h, *c)
    return np.real(r[0]), {"y": y, "h": h0, "S": S0}
