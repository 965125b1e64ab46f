"""Spatial shooting: every backbone an inextensible, unshearable Kirchhoff rod with torsion.

State per backbone: position p, rotation R = [d1 d2 d3] (d3 the tangent), internal force
n and moment m (base frame), bending+torsion energy and gravity potential quadratures::

    p' = d3,  R' = R [u]x,  u = K^-1 R^T m  (K = diag(EI, EI, GJ)),  n' = -w,  m' = -d3 x n

integrated span by span in lock-step by the Runge-Kutta-Munthe-Kaas method of order 4
(RKMK4: stages on the Lie algebra, R_i = R exp([psi_i]x), k_i = h dexp^-1_{psi_i}(u_i) with
dexp^-1(psi, u) = u - psi x u / 2 + psi x (psi x u) / 12), so R stays a rotation to
round-off.  In a planar motion all psi and u are parallel and RKMK4 is the classical RK4
of :mod:`.shooting_planar` on theta: the two paths give the same numbers to round-off.

Jump conditions as the planar path (see there), with the contact force normal to the rod,
F = f1 d1 + f2 d2, the tied hole's couple C = c1 d1 + c2 d2 (no component about the rod:
the hole does not hold its spin), the configurational force of a tied hole
F . d3 = (|m+_b|^2 - |m-_b|^2) / (2 EI) (bending parts), and at the guide
N0 = T - |m0|^2 / (2 EI) for ``tension_at="actuator"``.  The rods' torsional moment is zero
everywhere (zero at the guide and conserved along an isotropic rod under point forces).
"""

from __future__ import annotations

import numpy as np

from .friction import friction_force
from .layout import Layout
from .unknowns import Unknowns

__all__ = ["SpatialShooting", "expm_so3"]

_A = [(-1) ** k / float(np.prod(np.arange(1, 2 * k + 2))) for k in range(15)]  # sin t / t
_B = [(-1) ** k / float(np.prod(np.arange(1, 2 * k + 3))) for k in range(15)]  # (1 - cos t) / t^2


def _series(c, t2):
    out = c[-1] + 0 * t2
    for a in reversed(c[:-1]):
        out = out * t2 + a
    return out


def _cross(a, b):
    return np.stack(
        [
            a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
            a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
            a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0],
        ],
        axis=-1,
    )


def _dot(a, b):
    if a.shape[-1] != 3:
        return np.sum(a * b, axis=-1)
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def expm_so3(psi):
    """exp([psi]x) for |psi| < ~3 (Taylor series in |psi|^2: analytic for complex steps)."""
    t2 = _dot(psi, psi)
    A, Bc = _series(_A, t2), _series(_B, t2)
    E = (1 - Bc * t2)[..., None, None] * np.eye(3) + Bc[..., None, None] * psi[..., :, None] * psi[..., None, :]
    E[..., 0, 1] -= A * psi[..., 2]
    E[..., 0, 2] += A * psi[..., 1]
    E[..., 1, 0] += A * psi[..., 2]
    E[..., 1, 2] -= A * psi[..., 0]
    E[..., 2, 0] -= A * psi[..., 1]
    E[..., 2, 1] += A * psi[..., 0]
    return E


class SpatialShooting:
    """Residual r(X) of the spatial shooting problem on a batch X (B, n)."""

    planar = False
    #: span flow: False the numpy RKMK4 below (the previous path), True the compiled twin with
    #: the linearised-flow Jacobian (:mod:`.flow_jacobian`); set from ``RodsOptions.fast``
    fast = False

    def __init__(self, lay: Layout, unk: Unknowns, *, tied: bool, actuator: bool, steps: int):
        self.lay, self.unk, self.tied, self.actuator, self.steps = lay, unk, tied, actuator, steps
        self.nr = lay.n_rods
        ei = np.concatenate([[lay.core_ei], lay.rod_ei])
        gj = np.concatenate([[lay.core_gj], lay.rod_gj])
        self.kinv = np.stack([1 / ei, 1 / ei, 1 / gj], axis=1)  # (nb, 3)
        rho_a = np.concatenate([[lay.core_rho_a], lay.rod_rho_a])
        self.w = rho_a[:, None] * lay.gravity[None, :]  # (nb, 3)
        self.holes, self.ends = lay.hole_mask().T, lay.end_mask().T  # (nd, nr)
        self.reach = self.holes | self.ends
        self.held = unk.slope_held.T
        self.span_unknown = unk.rod_span_unknown.T
        #: Coulomb friction coefficient at the holes and its regularisation length (m)
        #: (:mod:`.friction`); mu = 0: frictionless
        self.mu, self.fric_eps = 0.0, 1e-7

    def _rhs(self, p, R, n, m):
        d3 = R[..., :, 2]
        mb = np.einsum("...ji,...j->...i", R, m)  # R^T m
        u = self.kinv * mb
        return d3, u, -self.w + 0 * n, -_cross(d3, n), 0.5 * _dot(u, mb), -_dot(self.w, p), p

    def _step(self, y, h):
        p, R, n, m, eb, vg, ip = y
        hh = h[..., None]
        k = []
        psi = None
        for stage in range(4):
            if stage == 0:
                Ri, pi, ni, mi = R, p, n, m
            else:
                c = 0.5 if stage < 3 else 1.0
                kp, kpsi, kn, km = k[-1][:4]
                psi = c * kpsi
                Ri = R @ expm_so3(psi)
                pi, ni, mi = p + c * kp, n + c * kn, m + c * km
            dp, u, dn, dm, de, dv, dip = self._rhs(pi, Ri, ni, mi)
            if psi is not None:
                pxu = _cross(psi, u)
                u = u - 0.5 * pxu + _cross(psi, pxu) / 12.0
            k.append((hh * dp, hh * u, hh * dn, hh * dm, h * de, h * dv, hh * dip))
        w6 = (1 / 6, 1 / 3, 1 / 3, 1 / 6)
        inc = [sum(wi * ki[j] for wi, ki in zip(w6, k)) for j in range(7)]
        return (p + inc[0], R @ expm_so3(inc[1]), n + inc[2], m + inc[3], eb + inc[4], vg + inc[5], ip + inc[6])

    def _integrate(self, y, h, trace=None):
        """``steps`` RKMK4 steps of every span (numpy); ``trace`` (a list) receives the positions."""
        for _ in range(self.steps):
            y = self._step(y, h)
            if trace is not None:
                trace.append(y[0])
        return y

    def _rotations(self, psi):
        """exp([psi]x) of the start states: :func:`expm_so3`, compiled with ``self.fast``."""
        if self.fast:
            from .flow_jacobian import compiled_expm

            return compiled_expm(psi)
        return expm_so3(psi)

    def _flow(self, y, h, trace, S):
        """End states of every span: DOP853 (``self.ivp``), the compiled RKMK4 (``self.fast``)
        or :meth:`_integrate`."""
        if getattr(self, "ivp", False):
            return self._integrate_ivp(y, h * self.steps)
        if self.fast:
            from .flow_jacobian import compiled_flow

            return compiled_flow(self, y, h, trace)
        return self._integrate(y, h, trace)

    def refresh_sparsity(self) -> None:
        """Jacobian pattern and colouring for the current friction / stick set."""
        from .solve import sparsity_of

        self.sparsity = sparsity_of(self)

    def _integrate_ivp(self, y, L):
        """The cross-check integrator: every span of every backbone (real batch of one) by scipy's
        adaptive DOP853 (rtol 1e-13) on the rotation-matrix form R' = R [u]x (9 components, no
        Lie-group structure), R re-orthonormalised (polar factor) at the span end."""
        from scipy.integrate import solve_ivp

        p, R, n, m, eb, vg, ip = (np.real(a[0]) for a in y)
        shp = p.shape[:-1]  # (nd, nb)
        Ls = np.real(L[0])[..., None]

        def pack(p, R, n, m, eb, vg, ip):
            return np.concatenate([p, R.reshape(shp + (9,)), n, m, eb[..., None], vg[..., None], ip], axis=-1).ravel()

        def f(_, v):
            v = v.reshape(shp + (23,))
            p, R, n, m = v[..., 0:3], v[..., 3:12].reshape(shp + (3, 3)), v[..., 12:15], v[..., 15:18]
            d3, u, dn, dm, de, dv, dip = self._rhs(p, R, n, m)
            uh = np.zeros(shp + (3, 3))
            uh[..., 0, 1], uh[..., 0, 2], uh[..., 1, 2] = -u[..., 2], u[..., 1], -u[..., 0]
            uh[..., 1, 0], uh[..., 2, 0], uh[..., 2, 1] = u[..., 2], -u[..., 1], u[..., 0]
            out = np.concatenate([d3, (R @ uh).reshape(shp + (9,)), dn, dm, de[..., None], dv[..., None], dip], axis=-1)
            return (out * Ls).ravel()

        sol = solve_ivp(f, (0.0, 1.0), pack(p, R, n, m, eb, vg, ip), method="DOP853", rtol=1e-13, atol=1e-15)
        v = sol.y[:, -1].reshape(shp + (23,))
        U, _, Vt = np.linalg.svd(v[..., 3:12].reshape(shp + (3, 3)))
        Rn = U @ Vt
        out = (v[..., 0:3], Rn, v[..., 12:15], v[..., 15:18], v[..., 18], v[..., 19], v[..., 20:23])
        return tuple(a[None] for a in out)

    def __call__(self, X, record: bool = False, flow=None):
        """r(X) (B, n); ``flow(y, h, trace, S)`` replaces the span integration (default :meth:`_flow`)
        and its ``rotations(psi)``, if any, the start rotations (default :meth:`_rotations`)."""
        lay, unk = self.lay, self.unk
        X = np.atleast_2d(X)
        B, nd = X.shape[0], lay.n_disks
        xp = np.concatenate([X, np.zeros((B, 1), dtype=X.dtype)], axis=1)
        S = np.concatenate(
            [xp[:, unk.core_state][:, :, None, :], np.transpose(xp[:, unk.rod_state], (0, 2, 1, 3))], axis=2
        )  # (B, nd, nb, 12), a new array
        S[:, 0] = 0.0
        S[:, 0, 0, 6:12] = xp[:, unk.core0]
        base = xp[:, unk.base]
        m0 = base[:, :, 2:4]
        S[:, 0, 1:, 0:3] = lay.hole_local_m
        S[:, 0, 1:, 6:8] = base[:, :, 0:2]
        S[:, 0, 1:, 8] = lay.tension - (_dot(m0, m0) / (2 * lay.rod_ei) if self.actuator else 0.0)
        S[:, 0, 1:, 9:11] = m0
        ell = np.transpose(xp[:, unk.ell], (0, 2, 1))  # (B, nd, nr)
        frc = np.transpose(xp[:, unk.force], (0, 2, 1, 3))  # (B, nd, nr, 2)
        cpl = np.transpose(xp[:, unk.couple], (0, 2, 1, 3))
        h = np.concatenate([np.broadcast_to(lay.spans_m[None, :, None], (B, nd, 1)), ell], axis=2) / self.steps
        Rs = getattr(flow, "rotations", self._rotations)(S[..., 3:6])
        zero = 0.0 * S[..., 0]
        y = (S[..., 0:3], Rs, S[..., 6:9], S[..., 9:12], zero, zero, 0.0 * S[..., 0:3])
        trace = [y[0]] if record else None
        y = (flow or self._flow)(y, h, trace, S)
        p, R, n, m, eb, vg, ip = y
        pc, Rc = p[:, :, 0], R[:, :, 0]  # (B, nd, 3), (B, nd, 3, 3)
        q = pc[:, :, None, :] + np.swapaxes(Rc @ lay.hole_local_m.T, -1, -2)
        pr, Rr, mr = p[:, :, 1:], R[:, :, 1:], m[:, :, 1:]
        d1, d2, d3 = Rr[..., :, 0], Rr[..., :, 1], Rr[..., :, 2]
        L0 = lay.spans_m[0]
        tloc = (d3 @ Rc)[..., :2]  # d3 in the disk frame
        res = [(pr - q)[:, self.reach].reshape(B, -1), (tloc[:, self.held] * L0).reshape(B, -1)]
        hm, em, rm = self.holes[..., None], self.ends[..., None], self.reach[..., None]
        F = np.where(hm, frc[..., 0:1] * d1 + frc[..., 1:2] * d2, 0.0)
        if self.tied:
            C = np.where(hm, cpl[..., 0:1] * d1 + cpl[..., 1:2] * d2, 0.0)
            mplus = mr - C
            b2p = _dot(mplus, mplus) - _dot(mplus, d3) ** 2
            b2m = _dot(mr, mr) - _dot(mr, d3) ** 2
            F = F + ((b2p - b2m) / (2 * lay.rod_ei))[..., None] * d3
        else:
            C = 0.0 * F
        if self.mu:  # Coulomb friction along d3
            fn = np.sqrt(frc[..., 0] ** 2 + frc[..., 1] ** 2 + 1e-300)
            F = F + np.where(hm, friction_force(self, ell, fn)[..., None] * d3, 0.0)
        mplus = mr - C
        F = np.where(rm, np.where(em, n[:, :, 1:], F), 0.0)
        C = np.where(rm, np.where(em, mr, C), 0.0)
        fs, ms = lay.force_scale(), lay.moment_scale()
        wts = np.array([1.0] * 3 + [L0] * 3 + [fs] * 3 + [ms] * 3)
        # rod continuity into the next span
        Sr = S[:, 1:, 1:]
        Rsr = Rs[:, 1:, 1:]
        rot_r = _vee_mismatch(Rr[:, :-1], Rsr)
        jump_r = (
            np.concatenate(
                [
                    Sr[..., 0:3] - pr[:, :-1],
                    rot_r,
                    Sr[..., 6:9] - (n[:, :-1, 1:] - F[:, :-1]),
                    Sr[..., 9:12] - (mr[:, :-1] - C[:, :-1]),
                ],
                axis=-1,
            )
            * wts
        )
        res.append(jump_r[:, self.span_unknown[1:]].reshape(B, -1))
        g, wd = lay.gravity, lay.disk_mass_kg
        G = -F.sum(axis=2) + wd[:, None] * g
        M = (_cross(q - pc[:, :, None, :], -F) - C).sum(axis=2)
        nce, mce = n[:, :, 0] - G, m[:, :, 0] - M
        Sc = S[:, 1:, 0]
        jump_c = (
            np.concatenate(
                [
                    Sc[..., 0:3] - pc[:, :-1],
                    _vee_mismatch(Rc[:, :-1], Rs[:, 1:, 0]),
                    Sc[..., 6:9] - nce[:, :-1],
                    Sc[..., 9:12] - mce[:, :-1],
                ],
                axis=-1,
            )
            * wts
        )
        res.append(jump_c.reshape(B, -1))
        res.append(np.concatenate([nce[:, -1] * fs, mce[:, -1] * ms], axis=1))
        r = np.concatenate(res, axis=1)
        if not record:
            return r
        vg_total = vg.sum(axis=(1, 2)) - (wd * (pc @ g)).sum(axis=1)
        return r, {
            "disk_p": pc,
            "disk_R": Rc,
            "force_on_rod": F,
            "couple_on_rod": C,
            "rod_end_p": pr,
            "rod_R": Rr,
            "rod_moment_before": mr,
            "rod_moment_after": mplus,
            "start": S,
            "ell": ell,
            "rod_axial_before": _dot(n[:, :, 1:], d3),
            "rod_axial_after": _dot(n[:, :, 1:] - F, d3),
            "normal_force": np.sqrt(frc[..., 0] ** 2 + frc[..., 1] ** 2),
            "bending_energy_j": eb.sum(axis=(1, 2)),
            "int_p_ds": ip.sum(axis=1),
            "gravity_potential_j": vg_total,
            "disk_force_on_core": G,
            "disk_moment_on_core": M,
            "trace": np.stack(trace, axis=2),  # (B, nd, steps+1, nb, 3)
        }


def _vee_mismatch(Ra, Rb):
    """vee((Ra^T Rb - Rb^T Ra) / 2): zero iff Ra = Rb (near identity mismatch = rotation vector)."""

    def D(i, k):  # (Ra^T Rb)_ik = column i of Ra . column k of Rb
        return _dot(Ra[..., :, i], Rb[..., :, k])

    return 0.5 * np.stack([D(2, 1) - D(1, 2), D(0, 2) - D(2, 0), D(1, 0) - D(0, 1)], axis=-1)
