"""Planar (x-z) multiple shooting: every backbone an inextensible planar elastica, RK4.

State per backbone (arc length s from the base plate): position (x, z), tangent angle
theta (d3 = (sin theta, cos theta), a rotation about +y), internal force (n_x, n_z) and
bending moment m (about +y), plus two quadratures (bending energy m^2/(2 EI), gravity
potential).  Kirchhoff equations (Antman's signs: n is the force of the distal on the
proximal part)::

    x' = sin th,  z' = cos th,  th' = m / EI,  n' = -w,  m' = n_z sin th - n_x cos th

with w = rho A g the wire weight per length.  Every span of every backbone is integrated
from its own start state (:mod:`.unknowns`), all at once (arrays (batch, span, backbone)),
``steps`` RK4 steps of length L_k / steps (core) or l_k / steps (rod, l_k unknown).

Jump conditions at disk k, with F and C the force and couple of the disk on the rod:
rod n+ = n- - F, m+ = m- - C; F = f d1 normal to the rod (frictionless) plus, for a tied
hole (slope held while the rod slides), the configurational force along the rod
F . d3 = (m+^2 - m-^2) / (2 EI) (sliding-sleeve energy release), and with Coulomb friction
s mu |f| along d3 (s = +1 for a rod drawn toward the base there: the axial force drops by
mu |f| across the hole); the disk takes -F, -C at
the hole point and its weight, the core the disk's resultant.  At the base guide the
axial force in front of the plate is N0 = T - m0^2 / (2 EI) (``tension_at="actuator"``) or
N0 = T (``"plate"``).  At the end disk the rod is clamped (position and slope).
"""

from __future__ import annotations

import numpy as np

from .friction import friction_force
from .layout import Layout
from .unknowns import Unknowns

__all__ = ["PlanarShooting"]


class PlanarShooting:
    """Residual r(X) of the planar problem on a batch of unknown vectors X (B, n)."""

    planar = True
    #: span flow: False the numpy RK4 below (the previous path), True the compiled twin with
    #: the linearised-flow Jacobian (:mod:`.flow_jacobian`); set from ``RodsOptions.fast``
    fast = False

    def __init__(self, lay: Layout, unk: Unknowns, *, tied: bool, actuator: bool, steps: int):
        self.lay, self.unk, self.tied, self.actuator, self.steps = lay, unk, tied, actuator, steps
        self.ei = np.concatenate([[lay.core_ei], lay.rod_ei])
        rho_a = np.concatenate([[lay.core_rho_a], lay.rod_rho_a])
        self.wx, self.wz = rho_a * lay.gravity[0], rho_a * lay.gravity[2]
        self.hx = lay.hole_local_m[:, 0]
        self.holes, self.ends = lay.hole_mask().T, lay.end_mask().T  # (nd, nr)
        self.reach = self.holes | self.ends
        self.held = unk.slope_held.T
        self.span_unknown = unk.rod_span_unknown.T
        #: Coulomb friction coefficient at the holes and its regularisation length (m)
        #: (:mod:`.friction`); mu = 0: frictionless
        self.mu, self.fric_eps = 0.0, 1e-7

    def _rhs(self, y):
        x, z, th, nx, nz, m = y[:6]
        s, c = np.sin(th), np.cos(th)
        return (
            s,
            c,
            m / self.ei,
            -self.wx + 0 * x,
            -self.wz + 0 * z,
            nz * s - nx * c,
            m * m / (2 * self.ei),
            -(self.wx * x + self.wz * z),
            x,
            z,
        )

    def _rk4(self, y, h):
        k1 = self._rhs(y)
        k2 = self._rhs(tuple(a + 0.5 * h * b for a, b in zip(y, k1)))
        k3 = self._rhs(tuple(a + 0.5 * h * b for a, b in zip(y, k2)))
        k4 = self._rhs(tuple(a + h * b for a, b in zip(y, k3)))
        return tuple(a + h / 6.0 * (b1 + 2 * b2 + 2 * b3 + b4) for a, b1, b2, b3, b4 in zip(y, k1, k2, k3, k4))

    def _integrate(self, y, h, trace=None):
        """All spans of all backbones over their length ``steps * h``: ``steps`` RK4 steps, or
        (``self.ivp``, real batch of one) scipy's adaptive DOP853 at rtol 1e-13 per span.
        ``trace`` (a list) receives the positions (x, z) at every step."""
        if not getattr(self, "ivp", False):
            if trace is not None:
                trace.append(np.stack([y[0], y[1]], axis=-1))
            for _ in range(self.steps):
                y = self._rk4(y, h)
                if trace is not None:
                    trace.append(np.stack([y[0], y[1]], axis=-1))
            return y
        from scipy.integrate import solve_ivp

        y = tuple(np.array(a, dtype=float) for a in y)
        nb = y[0].shape[-1]
        out = [a.copy() for a in y]
        for k in range(y[0].shape[1]):
            L = h[0, k] * self.steps

            def f(_, v, L=L):
                d = self._rhs(tuple(v.reshape(10, nb)))
                return (np.array(d) * L).ravel()

            y0 = np.array([a[0, k] for a in y]).ravel()
            sol = solve_ivp(f, (0.0, 1.0), y0, method="DOP853", rtol=1e-13, atol=1e-15)
            yk = sol.y[:, -1].reshape(10, nb)
            for i in range(10):
                out[i][0, k] = yk[i]
        return tuple(out)

    def _flow(self, y, h, trace, S):
        """End states of every span: the compiled RK4 (``self.fast``) or :meth:`_integrate`."""
        if self.fast and not getattr(self, "ivp", False):
            from .flow_jacobian import compiled_flow

            return compiled_flow(self, y, h, trace)
        return self._integrate(y, h, trace)

    def start_states(self, xp):
        """(x, z, th, nx, nz, m) start states (B, nd, nb) from padded unknowns."""
        lay, unk = self.lay, self.unk
        B = xp.shape[0]
        S = np.concatenate(
            [xp[:, unk.core_state][:, :, None, :], np.transpose(xp[:, unk.rod_state], (0, 2, 1, 3))], axis=2
        )  # (B, nd, nb, 6)
        S = S.copy()
        S[:, 0, 0, :] = 0.0
        S[:, 0, 0, 3:6] = xp[:, unk.core0]
        base = xp[:, unk.base]
        m0 = base[:, :, 1]
        S[:, 0, 1:, :] = 0.0
        S[:, 0, 1:, 0] = self.hx
        S[:, 0, 1:, 3] = base[:, :, 0]
        S[:, 0, 1:, 4] = lay.tension - (m0 * m0 / (2 * lay.rod_ei) if self.actuator else 0.0)
        S[:, 0, 1:, 5] = m0
        return S, B

    def refresh_sparsity(self) -> None:
        """Jacobian pattern and colouring for the current friction / stick set."""
        from .solve import sparsity_of

        self.sparsity = sparsity_of(self)

    def __call__(self, X, record: bool = False, flow=None):
        """r(X) (B, n); ``flow(y, h, trace, S)`` replaces the span integration (default :meth:`_flow`)."""
        lay, unk = self.lay, self.unk
        X = np.atleast_2d(X)
        xp = np.concatenate([X, np.zeros((X.shape[0], 1), dtype=X.dtype)], axis=1)
        S, B = self.start_states(xp)
        nd = lay.n_disks
        ell = np.transpose(xp[:, unk.ell], (0, 2, 1))  # (B, nd, nr)
        frc = np.transpose(xp[:, unk.force][..., 0], (0, 2, 1))
        cpl = np.transpose(xp[:, unk.couple][..., 0], (0, 2, 1))
        h = np.concatenate([np.broadcast_to(lay.spans_m[None, :, None], (B, nd, 1)), ell], axis=2) / self.steps
        zero = 0.0 * S[..., 0]
        y = tuple(S[..., i] for i in range(6)) + (zero, zero, zero, zero)
        trace = [] if record else None
        y = (flow or self._flow)(y, h, trace, S)
        x, z, th, nx, nz, m, eb, vg, ix, iz = y
        xc, zc, tc = x[..., :1], z[..., :1], th[..., :1]  # (B, nd, 1)
        cc, sc = np.cos(tc), np.sin(tc)
        qx, qz = xc + self.hx * cc, zc - self.hx * sc  # (B, nd, nr)
        xr, zr, tr, mr = x[..., 1:], z[..., 1:], th[..., 1:], m[..., 1:]
        res = [
            np.stack([xr - qx, zr - qz], axis=-1)[:, self.reach].reshape(B, -1),
            ((tr - tc) * lay.spans_m[None, :, None])[:, self.held],
        ]
        hole, end = self.holes, self.ends
        f = np.where(hole, frc, 0.0)
        C = np.where(hole, cpl, 0.0) if self.tied else 0.0 * f
        mplus = mr - C
        ft = (mplus * mplus - mr * mr) / (2 * lay.rod_ei) if self.tied else 0.0 * f
        if self.mu:  # Coulomb friction along d3
            ft = ft + friction_force(self, ell, f * np.sign(np.real(f)))
        cr, sr = np.cos(tr), np.sin(tr)
        Fx = np.where(end, nx[..., 1:], f * cr + ft * sr)
        Fz = np.where(end, nz[..., 1:], -f * sr + ft * cr)
        C = np.where(end, mr, C)
        Fx, Fz, C = (np.where(self.reach, a, 0.0) for a in (Fx, Fz, C))
        # rod continuity into the next span (after the hole's jump)
        fs, ms, L0 = lay.force_scale(), lay.moment_scale(), lay.spans_m
        su = self.span_unknown[1:]  # (nd-1, nr)
        Sr = S[:, 1:, 1:, :]
        jump_r = np.stack([xr, zr, tr, nx[..., 1:] - Fx, nz[..., 1:] - Fz, mr - C], axis=-1)[:, :-1]
        wts = np.array([1.0, 1.0, L0[0], fs, fs, ms])
        res.append(((Sr - jump_r) * wts)[:, su].reshape(B, -1))
        # disk resultant on the core
        g, wd = lay.gravity, lay.disk_mass_kg
        Gx = -Fx.sum(axis=-1) + wd * g[0]
        Gz = -Fz.sum(axis=-1) + wd * g[2]
        ax, az = qx - xc, qz - zc
        M = (az * (-Fx) - ax * (-Fz) - C).sum(axis=-1)
        core_end = np.stack(
            [x[..., 0], z[..., 0], th[..., 0], nx[..., 0] - Gx, nz[..., 0] - Gz, m[..., 0] - M], axis=-1
        )
        res.append(((S[:, 1:, 0, :] - core_end[:, :-1]) * wts).reshape(B, -1))
        res.append(core_end[:, -1, 3:6] * np.array([fs, fs, ms]))
        r = np.concatenate(res, axis=1)
        if not record:
            return r
        vg_total = vg.sum(axis=(1, 2)) - (wd * (g[0] * xc[..., 0] + g[2] * zc[..., 0])).sum(axis=1)
        return r, {
            "disk_xz": np.stack([xc[..., 0], zc[..., 0]], axis=-1),
            "disk_theta": tc[..., 0],
            "force_on_rod_xz": np.stack([Fx, Fz], axis=-1),
            "couple_on_rod_y": C,
            "rod_end_xz": np.stack([xr, zr], axis=-1),
            "rod_theta": tr,
            "rod_moment_before": mr,
            "rod_moment_after": mplus,
            "start": S,
            "ell": ell,
            "rod_axial_before": nx[..., 1:] * sr + nz[..., 1:] * cr,
            "rod_axial_after": (nx[..., 1:] - Fx) * sr + (nz[..., 1:] - Fz) * cr,
            "normal_force": f,
            "bending_energy_j": eb.sum(axis=(1, 2)),
            "int_p_ds_xz": np.stack([ix.sum(axis=1), iz.sum(axis=1)], axis=-1),
            "gravity_potential_j": vg_total,
            "disk_force_on_core_xz": np.stack([Gx, Gz], axis=-1),
            "disk_moment_on_core_y": M,
            "trace": np.stack(trace, axis=2) if trace else None,  # (B, nd, steps+1, nb, 2)
        }
