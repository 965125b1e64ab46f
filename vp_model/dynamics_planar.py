"""Fast planar (gamma = 0) right-hand side of Eq. (53): M_wgt and V_wgt in few numpy calls.

The planar cases of Sec. 6.1 (the paper's dynamic cases) have 8 unknowns; at that size every
numpy call costs ~1 us of overhead whatever its work, so the right-hand side of
:class:`vp_model.dynamics.VPDynamics` is dominated by call counts, not arithmetic.  This
module evaluates the same quantities as :class:`vp_model.dynamics_kinematics.PlanarChain`
+ :func:`vp_model.contact.actuation_loads` + :func:`vp_model.loads.elastic_forces` with

* x and z stacked into 2 S-vectors, prefix sums as products with constant triangular
  matrices (cheaper than ``cumsum`` on small arrays), one ``sin`` for sin and cos;
* the series functions of the chord (sigma(h) = sin h / h and its h-derivatives) from one
  power table and one product (closed forms when |h| >= 1, never in practice);
* M_wgt = G^T diag(m) G + M_rot with G (2 S, S) the stacked linear partials, and every frame
  force (gravity, inertial bias, actuation) in one product Q = F G (Eqs. (56)-(57));
* the rod-contact least squares of Eq. (59) factorised once per evaluation, and the friction
  iteration of Sec. 4.5 reduced to its nc x nc affine map: with X the (Tikhonov) least-squares
  operator of ``contact._ls_operator``, f = -X b(T_end, f_fr) is affine in the friction
  magnitudes, f = f_T + H f_fr with f_T = X (T c_n - b_T0), H = X (c_n 1^T - c_c^T), and each
  of the ``Friction.iterations`` passes is f <- f_T + H (mu sigma |f|) (algebraically the
  lead's iteration; equal to round-off, which the tests check);
* the planar moments in closed form: r_c x f_fr,c = x_j f_fr,c and r_n x F_end = x_j T_end
  about y (the hole at x_j in the disk plane).

Everything stays analytic in (beta, beta-dot) for the complex-step Jacobian; leading batch
dimensions are accepted.  Tolerance-mode friction (``Friction.tol``) falls back to the
general routine (see :meth:`PlanarDynamics.supports`).
"""

from __future__ import annotations

from math import factorial

import numpy as np
from scipy.linalg.lapack import dgesv as _dgesv

from .contact import Friction
from .dynamics_kinematics import series_derivatives
from .lumping import Frames

__all__ = ["PlanarDynamics"]

_NT = 12
_JJ = np.arange(_NT)
_C1 = np.array([(-1.0) ** j / factorial(2 * j + 1) for j in _JJ])
#: (NT, 3): power-series coefficients in w of S = c_1, S' and S''
_MAT = np.zeros((_NT, 3))
_MAT[:, 0] = _C1
_MAT[:-1, 1] = _C1[1:] * _JJ[1:]
_MAT[:-2, 2] = _C1[2:] * _JJ[2:] * _JJ[1:-1]
_OFFS = np.array([[0.0], [np.pi / 2]])        # sin(mu + [0, pi/2]) = [sin mu, cos mu]
_FLIP = np.array([[1.0], [-1.0]])
_REG_FLOOR = 1e-12                             # as vp_model.contact


class _Rod:
    """Constant data of one tensioned rod for the planar contact solve."""

    def __init__(self, frames: Frames, j: int):
        self.j = j
        self.hx = float(frames.holes_m[j, 0])
        self.end = int(frames.rod_end_frames[j])
        self.contact = frames.contact_frames(j)
        self.nc = nc = int(self.contact.size)
        self.idx = np.concatenate([self.contact, [self.end]]).astype(int)
        L = frames.lengths_m
        S = L.size
        # sliding velocities d-dot_c = sum_{c < m <= end} L_m x_j beta-dot_m (Eq. (46))
        m = np.arange(S)
        self.SdT = ((m[None, :] > self.contact[:, None]) & (m[None, :] <= self.end)).astype(float).T \
            * (L * self.hx)[:, None]                                    # (S, nc)
        self.eye3 = np.eye(3)
        # work arrays of the single-lane path
        self.K = np.zeros((3 + nc, 3 + nc), order="F")
        self.diag_c = np.arange(3, 3 + nc)
        self.cc = np.zeros((nc, 3))
        self.rhs = np.zeros((3 + nc, 3))
        self.rhs[:3] = np.eye(3)


class PlanarDynamics:
    """M_wgt (..., S, S) and V_wgt (..., S) of a planar chain (see the module text).

    ``frames`` the VP frames, ``gravity`` (3,) m/s^2, ``friction`` the contact/friction rule.
    """

    def __init__(self, frames: Frames, gravity: np.ndarray, friction: Friction):
        self.frames = frames
        self.friction = friction
        L = np.asarray(frames.lengths_m, dtype=float)
        S = L.size
        self.S = S
        self.L = L
        self.hL2 = 0.5 * L * L
        tri = np.tril(np.ones((S, S)))
        self.triT = tri.T.copy()                                  # x @ triT = cumsum(x)
        D = np.tril(np.ones((S, S)), -1) * L[None, :] + np.diag(L / 2)   # d mu_m / d beta_k
        self.DT = D.T.copy()
        self.D2 = np.vstack([D, D])
        self.I2 = np.vstack([np.eye(S), np.eye(S)])
        C2 = np.zeros((2 * S, 2 * S))
        C2[:S, :S] = tri
        C2[S:, S:] = tri
        self.C2 = C2
        self.C2T = C2.T.copy()
        self.T = tri * L[None, :]                                  # d Theta_i / d beta_k
        m = np.asarray(frames.mass_kg, dtype=float)
        self.m2 = np.concatenate([m, m])
        self.m2col = self.m2[:, None]
        Iyy = np.asarray(frames.inertia_kg_m2, dtype=float)[:, 1]
        self.M_rot = self.T.T @ (Iyy[:, None] * self.T)
        g = np.asarray(gravity, dtype=float)
        self.g2 = np.concatenate([m * g[0], m * g[2]])            # gravity frame forces [x; z]
        self.hx = np.asarray(frames.holes_m, dtype=float)[:, 0]
        self.core_ej = np.asarray(frames.core_ej, dtype=float)
        self.rod_ej = np.asarray(frames.rod_ej, dtype=float)
        self._rods: dict[int, _Rod] = {}

    @staticmethod
    def supports(friction: Friction) -> bool:
        """The fast contact path covers the fixed-iteration friction rule (the paper's)."""
        return friction.tol is None

    def _rod(self, j: int) -> _Rod:
        r = self._rods.get(j)
        if r is None:
            r = self._rods[j] = _Rod(self.frames, j)
        return r

    # ------------------------------------------------------------------------------------------
    def terms(self, beta, beta_dot=None, tensions=None):
        """(M_wgt, V_wgt) at beta, beta-dot; ``beta_dot=None`` returns (M_wgt, None)."""
        S, L = self.S, self.L
        bshape = beta.shape[:-1]
        theta = beta * L
        Theta = theta @ self.triT
        h = 0.5 * theta
        mu = Theta - h
        w = h * h
        if (w.max() if w.dtype == np.float64 else np.abs(w).max()) < 1.0:
            ser = (w[..., None] ** _JJ) @ _MAT
            sig, s1, s2 = ser[..., 0], ser[..., 1], ser[..., 2]
        else:
            _, sig, _, _, s1, _, _, s2, _ = series_derivatives(w)
        sig_h = 2.0 * h * s1                                      # d sigma / dh
        sc = np.sin(mu[..., None, :] + _OFFS)                     # (..., 2, S): [sin mu; cos mu]
        cs = sc[..., ::-1, :] * _FLIP                             # [cos mu; -sin mu]
        Ls = L * sig
        # stacked linear partials G = [Vx; Vz] (..., 2S, S), cf. PlanarChain.evaluate
        u = (cs * Ls[..., None, :]).reshape(bshape + (2 * S,))
        dg = (sc * (self.hL2 * sig_h)[..., None, :]).reshape(bshape + (2 * S,))
        G = self.C2 @ (u[..., :, None] * self.D2 + dg[..., :, None] * self.I2)
        Gt = np.swapaxes(G, -1, -2)
        M = Gt @ (self.m2col * G) + self.M_rot
        if beta_dot is None:
            return M, None
        # bias accelerations (q-ddot = 0) of the frames, stacked [ax; az]
        sig_hh = 2.0 * s1 + 4.0 * w * s2
        hd = 0.5 * L * beta_dot
        mud = beta_dot @ self.DT
        ce = L * (sig_hh * hd * hd - sig * mud * mud)
        cp = 2.0 * L * sig_h * hd * mud
        acc = (sc * ce[..., None, :] + cs * cp[..., None, :]).reshape(bshape + (2 * S,)) @ self.C2T
        F = self.g2 - self.m2 * acc
        # elastic, Eqs. (23)-(29) as vp_model.loads.elastic_forces (planar: gamma = 0)
        eps = beta[..., :, None] * self.hx
        if np.real(eps).max() >= 1.0:
            ej = np.full(eps.shape[:-1], np.nan)
        else:
            ej = self.core_ej + (self.rod_ej / (1.0 - eps)).sum(-1)
        Q = -(L * ej) * beta
        if tensions is not None:
            nz = np.flatnonzero(tensions)
            if nz.size:
                dt = np.result_type(beta, beta_dot, float)
                F = F.astype(dt, copy=True)
                My = np.zeros(bshape + (S,), dtype=dt)
                pos = (sc * Ls[..., None, :]).reshape(bshape + (2 * S,)) @ self.C2T   # [x; z]
                act = self._actuation_1 if (F.ndim == 1 and dt == np.float64) else self._actuation
                for j in nz:
                    act(j, float(tensions[j]), Theta, pos, beta_dot, F, My)
                Q = Q + My @ self.T
        if F.ndim == 1:
            Q = Q + F @ G
        else:
            Q = Q + (F[..., None, :] @ G)[..., 0, :]
        return M, Q

    def _actuation(self, j, T, Theta, pos, beta_dot, F, My):
        """Add rod j's contact, friction and end wrenches to F [Fx; Fz] and My (in place)."""
        S = self.S
        rod = self._rod(j)
        hx, nc, idx = rod.hx, rod.nc, rod.idx
        th = Theta[..., idx]
        s, c = np.sin(th), np.cos(th)
        px, pz = pos[..., idx], pos[..., idx + S]
        # p_rod = p + r - r_loc, r = x_j (cos, 0, -sin)
        prx = px + hx * c - hx
        prz = pz - hx * s
        lever = prz * s - prx * c                     # (p_rod x z_hat)_y; z_hat = (sin, 0, cos)
        mu_f = self.friction.mu
        if nc == 0:
            Tend = T
        else:
            cC, sC = c[..., :nc], s[..., :nc]
            # A (..., 3, nc): columns [f_hat_x, f_hat_z, (p_rod x f_hat)_y], f_hat = (cos, 0, -sin)
            A = np.stack([cC, -sC, prz[..., :nc] * cC + prx[..., :nc] * sC], -2)
            cc = np.stack([sC, cC, lever[..., :nc]], -1)             # (..., nc, 3) = [z; p x z]
            cn = np.stack([s[..., nc], c[..., nc], lever[..., nc]], -1)   # (..., 3)
            # Tikhonov least-squares operator X (..., nc, 3) exactly as contact._ls_operator
            reg = max(self.friction.contact_regularization, _REG_FLOOR)
            Ar = np.real(A)
            fro = np.sqrt(np.sum(Ar * Ar, axis=(-2, -1)))[..., None, None]
            a = fro / np.sqrt(3 * nc)
            lam = (reg * fro) ** 2
            K = np.zeros(A.shape[:-2] + (3 + nc, 3 + nc), dtype=A.dtype)
            K[..., :3, :3] = a * rod.eye3
            K[..., :3, 3:] = A
            K[..., 3:, :3] = np.swapaxes(A, -1, -2)
            K[..., 3:, 3:] = -(lam / a) * np.eye(nc)
            X = np.linalg.solve(K, np.broadcast_to(rod.rhs, K.shape[:-1] + (3,)))[..., 3:, :]
            # f = -X b, b = [0, T, 0] - T_end c_n - c_c^T f_fr, T_end = T - sum f_fr
            bT = T * cn
            bT[..., 1] -= T
            gn = (X @ cn[..., None])[..., 0]
            fT = (X @ bT[..., None])[..., 0]
            f = fT
            ffr = None
            if mu_f > 0:
                sigma_arg = beta_dot @ rod.SdT
                dsat = self.friction.d_sat_m_s
                re = np.real(sigma_arg)
                sigma = np.where(np.abs(re) <= dsat, sigma_arg / dsat, np.sign(re))
                H = X @ np.swapaxes(cc, -1, -2) - gn[..., :, None]      # f = fT + H f_fr
                musig = mu_f * sigma
                real = not np.iscomplexobj(f)
                for _ in range(self.friction.iterations - 1):
                    af = np.abs(f) if real else f * np.sign(np.real(f))
                    ffr = musig * af
                    f = fT + (H @ ffr[..., None])[..., 0]
            if ffr is None:
                Tend = T
                F[..., rod.contact] += f * cC
                F[..., rod.contact + S] -= f * sC
            else:
                Tend = T - np.sum(ffr, axis=-1)
                F[..., rod.contact] += f * cC - ffr * sC
                F[..., rod.contact + S] -= f * sC + ffr * cC
                My[..., rod.contact] += hx * ffr
        n = rod.end
        F[..., n] -= Tend * s[..., nc]
        F[..., n + S] -= Tend * c[..., nc]
        My[..., n] += hx * Tend

    def _actuation_1(self, j, T, Theta, pos, beta_dot, F, My):
        """:meth:`_actuation` for one real lane (1-D arrays): the integrators' hot path."""
        S = self.S
        rod = self._rod(j)
        hx, nc, idx = rod.hx, rod.nc, rod.idx
        th = Theta[idx]
        s, c = np.sin(th), np.cos(th)
        prx = pos[idx] + hx * c - hx
        prz = pos[idx + S] - hx * s
        lever = prz * s - prx * c
        n = rod.end
        if nc == 0:
            Tend = T
        else:
            cC, sC = c[:nc], s[:nc]
            reg = max(self.friction.contact_regularization, _REG_FLOOR)
            lc = lever[:nc]
            la = prz[:nc] * cC + prx[:nc] * sC      # (p_rod x f_hat)_y
            fro = np.sqrt(nc + la @ la)            # |A|_F: each column [cos, -sin, la] has norm^2 1 + la^2
            a = fro / np.sqrt(3 * nc)
            K = rod.K
            K[0, 0] = K[1, 1] = K[2, 2] = a
            K[0, 3:] = K[3:, 0] = cC
            K[1, 3:] = K[3:, 1] = -sC
            K[2, 3:] = K[3:, 2] = la
            K[rod.diag_c, rod.diag_c] = -(reg * fro) ** 2 / a
            _, _, sol, info = _dgesv(K, rod.rhs)
            if info != 0:
                sol = np.linalg.solve(K, rod.rhs)
            X = sol[3:]                              # (nc, 3)
            cn = np.array([s[nc], c[nc], lever[nc]])
            gn = X @ cn
            fT = T * gn - T * X[:, 1]
            f = fT
            mu_f = self.friction.mu
            if mu_f > 0 and self.friction.iterations > 1:
                rod.cc[:, 0] = sC
                rod.cc[:, 1] = cC
                rod.cc[:, 2] = lc
                H = X @ rod.cc.T - gn[:, None]
                musig = mu_f * np.clip((beta_dot @ rod.SdT) / self.friction.d_sat_m_s, -1.0, 1.0)
                for _ in range(self.friction.iterations - 1):
                    ffr = musig * np.abs(f)
                    f = fT + H @ ffr
                Tend = T - ffr.sum()
                F[rod.contact] += f * cC - ffr * sC
                F[rod.contact + S] -= f * sC + ffr * cC
                My[rod.contact] += hx * ffr
            else:
                Tend = T
                F[rod.contact] += f * cC
                F[rod.contact + S] -= f * sC
        F[n] -= Tend * s[nc]
        F[n + S] -= Tend * c[nc]
        My[n] += hx * Tend
