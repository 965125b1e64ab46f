"""Each stage of the compiled coupled residual (vp_model.kernels.coupled) equals its numpy twin.

Same inputs, equal to round-off (1e-12 of the largest magnitude), on real lanes and on
complex-step lanes (both parts); the stages are run in the order of
:func:`vp_model.kernels.coupled.planar_residual`, each on the outputs of the stages before
it (which their own tests hold to their twins).
"""

from __future__ import annotations

import numpy as np
import pytest

import vp_model.backend
from vp_model import VPOptions, prototype
from vp_model.coupled import coupled_system
from vp_model.coupled.chain import PlanarChain, cross, planar_chain, planar_chain_forces
from vp_model.kinematics import chain_kinematics_planar, series_functions

pytestmark = pytest.mark.skipif(not vp_model.backend.numba_importable()[0], reason="numba unavailable")

DESIGN = prototype()
CASES = [("tied", None, False), ("free", None, True), ("free", 3, False), ("tied", 3, True)]
G = np.array([-1.0, 0.0, -9.81])


def _close(got, ref, rel=1e-12):
    got, ref = np.asarray(got), np.asarray(ref)
    for part in (np.real, np.imag):
        scale = max(float(np.max(np.abs(part(ref)))), 1e-300)
        assert np.max(np.abs(part(got) - part(ref))) <= rel * scale


class _Case:
    """A compiled and a numpy system, a random state (one lane) and the stages' work arrays."""

    def __init__(self, holes, m, friction, complex_lane):
        from vp_model.kernels import coupled as kc

        self.kc = kc
        opts = dict(contact="coupled", holes=holes, rod_subsegments=m)
        self.s = coupled_system(DESIGN, VPOptions(backend="numba", **opts), True)
        self.s_np = coupled_system(DESIGN, VPOptions(backend="numpy", **opts), True)
        s = self.s
        rng = np.random.default_rng(11)
        X = rng.normal(size=(1, s.n)) * 0.5
        ell = s.len_idx[s.len_idx >= 0]
        X[:, ell] = 0.03 + 0.01 * rng.random(size=(1, ell.size))
        if complex_lane:
            X = X + 1j * 1e-20 * rng.normal(size=X.shape)
        self.X, self.x = X, X[0]
        self.T = 30 * rng.random(s.R)
        self.phi = rng.random((s.R, s.e_max)) if friction else None
        (
            self.Lc,
            self.mass,
            self.kstiff,
            self.df,
            self.rx,
            self.ei,
            self.end,
            self.m,
            self.curv,
            self.lenx,
            self.ptx,
            self.ptz,
            self.tan0,
            self.M,
            self.limit,
        ) = s.kernel().args
        dt = X.dtype
        A = self.curv.shape[1]
        S = self.Lc.size
        self.core = np.empty((kc.CORE_ROWS, S), dt)
        self.rod = np.zeros((s.R, kc.ROD_ROWS, A), dt)
        self.rw = np.zeros((s.R, 3, A), dt)
        self.cw = np.empty((3, S), dt)
        self.sw = np.empty((3, max(S, A)), dt)
        self.o = np.zeros(s.n, dt)

    def chains(self):
        self.kc.core_chain(self.x, self.Lc, self.M, self.limit, self.core)
        for j in range(self.s.R):
            self.kc.rod_chain(
                self.x,
                j,
                self.rx[j],
                self.curv,
                self.lenx,
                self.m,
                self.end[j] * self.m,
                self.M,
                self.limit,
                self.rod[j],
            )

    def wrenches(self):
        self.chains()
        self.cw[0] = self.mass * G[0]
        self.cw[1] = self.mass * G[2]
        self.cw[2] = 0.0
        for j in range(self.s.R):
            self.kc.multiplier_wrenches(
                self.x,
                j,
                self.end[j],
                self.m,
                self.df,
                self.rx[j],
                self.core,
                self.rod[j],
                self.ptx,
                self.ptz,
                self.tan0,
                self.rw[j],
                self.cw,
            )

    def numpy_residual(self, record=False):
        return self.s_np.residual(self.X, self.T, G, self.phi, record=record)


@pytest.fixture(
    params=[c + (cl,) for c in CASES for cl in (False, True)],
    ids=lambda p: f"{p[0]}-m{p[1]}-{'fric' if p[2] else 'nofric'}-{'complex' if p[3] else 'real'}",
)
def case(request):
    return _Case(*request.param)


@pytest.mark.parametrize("complex_lane", [False, True])
def test_arc_series_equals_series_functions(complex_lane):
    from vp_model.kernels.coupled import arc_series
    from vp_model.kinematics import _SERIES, _SERIES_LIMIT

    w = np.concatenate([np.linspace(-0.09, 0.3, 40), [1e-12, 0.0999999, 0.1000001, 1.0, 4.0, 9.0]])
    if complex_lane:
        w = w + 1j * 1e-20
    ref = series_functions(w)
    for i, wi in enumerate(w):
        got = arc_series(wi, _SERIES, _SERIES_LIMIT)
        _close(np.array(got), np.array([ref[0][i], ref[1][i], ref[2][i], ref[4][i], ref[5][i]]))


def test_core_chain_equals_chain_kinematics_planar(case):
    case.chains()
    S = case.Lc.size
    q = np.zeros((1, S, 2), dtype=case.X.dtype)
    q[..., 0] = case.x[:S]
    kin = chain_kinematics_planar(q, case.Lc)
    _close(case.core[0], kin.p[0, :, 0])
    _close(case.core[1], kin.p[0, :, 2])
    _close(case.core[2], np.cumsum(case.x[:S] * case.Lc))
    _close(np.cos(case.core[2]), kin.R[0, :, 0, 0])
    _close(np.sin(case.core[2]), kin.R[0, :, 0, 2])
    _close(case.core[3], kin.P[0, :, 0, 0])
    _close(case.core[4], kin.P[0, :, 0, 2])


def test_rod_chain_equals_planar_chain(case):
    case.chains()
    s = case.s_np
    _, beta, _, ell, _, _ = s.unpack(case.X)
    ch = planar_chain(beta, ell[..., s.arc_span] / s.m, s.p0[:, 0])
    for j in range(s.R):
        na = s.end_disk[j] * s.m
        rod = case.rod[j][:, :na]
        for row, ref in enumerate(
            (ch.x, ch.z, ch.th, ch.Pb[..., 0], ch.Pb[..., 1], ch.Ph[..., 0], ch.Ph[..., 1], ch.b, ch.h)
        ):
            _close(rod[row], ref[0, j, :na])


def test_hole_compatibility_equals_constraint_rows(case):
    case.chains()
    for j in range(case.s.R):
        case.kc.hole_compatibility(
            case.o, j, case.end[j], case.m, case.df, case.rx[j], case.core, case.rod[j], case.ptx, case.ptz, case.tan0
        )
    ref = case.numpy_residual()[0]
    rows = np.concatenate([case.ptx[case.ptx >= 0], case.ptz[case.ptz >= 0], case.tan0[case.tan0 >= 0]])
    _close(case.o[rows], ref[rows])


def test_multiplier_wrenches_equal_numpy_wrenches(case):
    case.wrenches()
    s = case.s_np
    _, rec = case.numpy_residual(record=True)
    # on the rods: (Fx, Fz, My) at the span ends, zero between them
    F, Mt = rec["F_on_rod"][0], rec["couple"][0]  # (R, e, 3)
    for j in range(s.R):
        e = s.end_disk[j]
        a_end = s.a_end[:e]
        ref = np.zeros((3, e * s.m), dtype=case.X.dtype)
        ref[0, a_end], ref[1, a_end], ref[2, a_end] = F[j, :e, 0], F[j, :e, 2], Mt[j, :e, 1]
        _close(case.rw[j][:, : e * s.m], ref)
    # on the core: gravity of the frames and the disks' reactions (as CoupledSystem.residual)
    df = s.frames.disk_frames[: s.e_max]
    kin = rec["kin"]
    r_w = rec["p_hole"] - kin.p[:, df][:, None]
    valid = (s.pt_idx[..., 0] >= 0)[None, :, :, None]
    Fd = np.where(valid, F[None], 0.0)
    Fc = s.mass[None, :, None] * G[None, None, :] + 0j * case.x[0]
    Mc = np.zeros_like(Fc)
    Fc[:, df] -= Fd.sum(1)
    Mc[:, df] -= (cross(r_w, Fd) + np.where(valid, Mt[None], 0.0)).sum(1)
    _close(case.cw[0], Fc[0, :, 0])
    _close(case.cw[1], Fc[0, :, 2])
    _close(case.cw[2], Mc[0, :, 1])


@pytest.mark.parametrize("complex_lane", [False, True])
def test_suffix_wrench_equals_planar_chain_forces(complex_lane):
    from vp_model.kernels.coupled import suffix_wrench

    rng = np.random.default_rng(5)
    n = 13
    dt = complex if complex_lane else float

    def r(*shape):
        v = rng.normal(size=shape)
        return v + 1j * 1e-20 * rng.normal(size=shape) if complex_lane else v

    px, pz, w = r(n), r(n), r(3, n)
    ch = PlanarChain(x=px, z=pz, th=r(n), Pb=r(n, 2), Ph=r(n, 2), h=r(n), b=r(n))
    sw = np.empty((3, n + 2), dt)
    suffix_wrench(px, pz, w, n, sw)
    Qb, Qh = planar_chain_forces(ch, w[0], w[1], w[2])
    _close(ch.h * sw[2, :n] + ch.Pb[:, 0] * sw[0, :n] + ch.Pb[:, 1] * sw[1, :n], Qb)
    _close(ch.b * sw[2, :n] + ch.Ph[:, 0] * sw[0, :n] + ch.Ph[:, 1] * sw[1, :n], Qh)
    _close(sw[0, :n], np.cumsum(w[0][::-1])[::-1])


def test_rod_forces_equal_rod_rows(case):
    case.wrenches()
    has = case.phi is not None
    phi = case.phi if has else np.zeros((case.s.R, max(case.s.e_max, 1)))
    for j in range(case.s.R):
        case.kc.rod_forces(
            case.o,
            j,
            case.end[j],
            case.m,
            case.T[j],
            phi,
            has,
            case.ei[j],
            case.curv,
            case.lenx,
            case.rod[j],
            case.rw[j],
            case.sw,
        )
    ref = case.numpy_residual()[0]
    for rows in (case.curv[case.curv >= 0], case.lenx[case.lenx >= 0]):
        _close(case.o[rows], ref[rows])


def test_core_forces_equal_core_rows(case):
    case.wrenches()
    case.kc.core_forces(case.x, case.o, case.Lc, case.kstiff, case.core, case.cw, case.sw)
    ref = case.numpy_residual()[0]
    S = case.Lc.size
    _close(case.o[:S], ref[:S])


def test_planar_residual_is_its_stages(case):
    """The whole kernel is the stages in order: equal to the numpy residual in every row."""
    got = case.s.kernel().residual(case.X, case.T, G, case.phi)
    _close(got, case.numpy_residual())
