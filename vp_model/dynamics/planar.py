"""Fast planar (gamma = 0) right-hand side of Eq. (53): M_wgt and V_wgt in few numpy calls.

The planar cases of Sec. 6.1 (the paper's dynamic cases) have 8 unknowns; at that size every
numpy call costs ~1 us of overhead whatever its work, so the right-hand side of
:class:`vp_model.dynamics.system.VPDynamics` is dominated by call counts, not arithmetic.  This
module is the planar chain of the dynamics (the chord form of :mod:`vp_model.dynamics.kinematics`)
and evaluates what the general path computes with :func:`vp_model.kinematics.chain_kinematics`
+ :func:`vp_model.contact.actuation_loads` + :func:`vp_model.loads.elastic_forces`, with

* x and z stacked into 2 S-vectors, prefix sums as products with constant triangular
  matrices (cheaper than ``cumsum`` on small arrays), one ``sin`` for sin and cos;
* the series functions of the chord (sigma(h) = sin h / h and its h-derivatives) from one
  power table and one product (closed forms when |h| >= 1, never in practice);
* M_wgt = G^T diag(m) G + M_rot with G (2 S, S) the stacked linear partials, and every frame
  force (gravity, inertial bias, actuation) in one product Q = F G (Eqs. (56)-(57));
* the rod-contact least squares of Eq. (59) factorised once per evaluation
  (:func:`vp_model.contact.ls_operator`), and the friction iteration of Sec. 4.5 run by the
  contact kernel of :mod:`vp_model.contact` (:func:`~vp_model.contact.affine_contact_map`,
  :func:`~vp_model.contact.friction_fixed_point`: f <- f_T + H (mu sigma |f|)); only A, c_n
  and c_c are assembled here, in planar closed form.  For one real lane (the integrators'
  hot path) the operator is assembled and factorised by LAPACK directly
  (:meth:`PlanarDynamics._operator_1`, tested equal to the kernel's);
* the planar moments in closed form: r_c x f_fr,c = x_j f_fr,c and r_n x F_end = x_j T_end
  about y (the hole at x_j in the disk plane).

Everything stays analytic in (beta, beta-dot) for the complex-step Jacobian; leading batch
dimensions are accepted.  Rods the closed form does not cover -- tolerance-mode friction
(``Friction.tol``, whose stopping test couples the lanes of a batch) or a hole off the x-z
plane -- go through :func:`vp_model.contact.actuation_loads` on the same planar chain
(:meth:`PlanarDynamics.supports`).
"""

from __future__ import annotations

import numpy as np
from scipy.linalg.lapack import dgesv as _dgesv

from ..contact import Friction, actuation_loads, affine_contact_map, friction_fixed_point, ls_operator, sat
from ..lumping import Frames
from ..series import TERMS, taylor, taylor_matrix
from .kinematics import FramePose, series_derivatives

__all__ = ["PlanarDynamics"]

#: (TERMS, 3): power-series coefficients in w of S = c_1, S' and S'' (vp_model.series)
_MAT = taylor_matrix([(1, 0), (1, 1), (1, 2)], TERMS)
_OFFS = np.array([[0.0], [np.pi / 2]])  # sin(mu + [0, pi/2]) = [sin mu, cos mu]
_FLIP = np.array([[1.0], [-1.0]])
_REG_FLOOR = 1e-12  # as vp_model.contact
_B_T0 = np.array([0.0, 1.0, 0.0])  # b_T0 / T in the planar rows (f_x, f_z, m_y)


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
        self.SdT = ((m[None, :] > self.contact[:, None]) & (m[None, :] <= self.end)).astype(float).T * (L * self.hx)[
            :, None
        ]  # (S, nc)
        #: can the closed-form planar contact take this rod (hole in the x-z plane)?
        scale = max(np.abs(frames.holes_m).max(initial=0), 1e-30)
        self.in_plane = bool(abs(frames.holes_m[j, 1]) <= 1e-12 * scale)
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
        self.triT = tri.T.copy()  # x @ triT = cumsum(x)
        D = np.tril(np.ones((S, S)), -1) * L[None, :] + np.diag(L / 2)  # d mu_m / d beta_k
        self.DT = D.T.copy()
        self.D2 = np.vstack([D, D])
        self.I2 = np.vstack([np.eye(S), np.eye(S)])
        C2 = np.zeros((2 * S, 2 * S))
        C2[:S, :S] = tri
        C2[S:, S:] = tri
        self.C2 = C2
        self.C2T = C2.T.copy()
        self.T = tri * L[None, :]  # d Theta_i / d beta_k
        m = np.asarray(frames.mass_kg, dtype=float)
        self.m2 = np.concatenate([m, m])
        self.m2col = self.m2[:, None]
        Iyy = np.asarray(frames.inertia_kg_m2, dtype=float)[:, 1]
        self.M_rot = self.T.T @ (Iyy[:, None] * self.T)
        g = np.asarray(gravity, dtype=float)
        self.g2 = np.concatenate([m * g[0], m * g[2]])  # gravity frame forces [x; z]
        self.hx = np.asarray(frames.holes_m, dtype=float)[:, 0]
        self.core_ej = np.asarray(frames.core_ej, dtype=float)
        self.rod_ej = np.asarray(frames.rod_ej, dtype=float)
        self._rods: dict[int, _Rod] = {}

    @staticmethod
    def supports(friction: Friction) -> bool:
        """The closed-form contact path covers the fixed-iteration friction rule (the paper's)."""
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
            ser = taylor(w, _MAT)
            sig, s1, s2 = ser[..., 0], ser[..., 1], ser[..., 2]
        else:
            _, sig, _, _, s1, _, _, s2, _ = series_derivatives(w)
        sig_h = 2.0 * h * s1  # d sigma / dh
        sc = np.sin(mu[..., None, :] + _OFFS)  # (..., 2, S): [sin mu; cos mu]
        cs = sc[..., ::-1, :] * _FLIP  # [cos mu; -sin mu]
        Ls = L * sig
        # stacked linear partials G = [Vx; Vz] (..., 2S, S)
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
                pos = (sc * Ls[..., None, :]).reshape(bshape + (2 * S,)) @ self.C2T  # [x; z]
                single = F.ndim == 1 and dt == np.float64
                closed = self.supports(self.friction)
                general = []
                for j in nz:
                    if closed and self._rod(j).in_plane:
                        self._actuation(j, float(tensions[j]), Theta, pos, beta_dot, F, My, single)
                    else:
                        general.append(j)
                if general:
                    self._actuation_general(general, tensions, Theta, pos, beta, beta_dot, F, My)
                Q = Q + My @ self.T
        if F.ndim == 1:
            Q = Q + F @ G
        else:
            Q = Q + (F[..., None, :] @ G)[..., 0, :]
        return M, Q

    def _actuation(self, j, T, Theta, pos, beta_dot, F, My, single=False):
        """Add rod j's contact, friction and end wrenches to F [Fx; Fz] and My (in place).

        ``single``: one real lane (1-D arrays), the operator from :meth:`_operator_1`.
        """
        S = self.S
        rod = self._rod(j)
        hx, nc, idx = rod.hx, rod.nc, rod.idx
        th = Theta[..., idx]
        s, c = np.sin(th), np.cos(th)
        # p_rod = p + r - r_loc, r = x_j (cos, 0, -sin)
        prx = pos[..., idx] + hx * c - hx
        prz = pos[..., idx + S] - hx * s
        lever = prz * s - prx * c  # (p_rod x z_hat)_y; z_hat = (sin, 0, cos)
        ffr = None
        if nc:
            cC, sC = c[..., :nc], s[..., :nc]
            la = prz[..., :nc] * cC + prx[..., :nc] * sC  # (p_rod x f_hat)_y
            reg = max(self.friction.contact_regularization, _REG_FLOOR)
            if single:
                X = self._operator_1(rod, cC, sC, la, reg)
            else:
                # A (..., 3, nc): columns [f_hat_x, f_hat_z, (p_rod x f_hat)_y], f_hat = (cos, 0, -sin)
                X = ls_operator(np.stack([cC, -sC, la], -2), reg)
            if single:
                cc = rod.cc  # (nc, 3) = [z; p x z]
                cc[:, 0], cc[:, 1], cc[:, 2] = sC, cC, lever[:nc]
                cn = np.array([s[nc], c[nc], lever[nc]])
            else:
                cc = np.stack([sC, cC, lever[..., :nc]], -1)  # (..., nc, 3) = [z; p x z]
                cn = np.stack([s[..., nc], c[..., nc], lever[..., nc]], -1)  # (..., 3)
            fr = self.friction
            fT, H = affine_contact_map(X, cn, cc, T * _B_T0, T, friction=fr.mu > 0)
            musig = fr.mu * sat(beta_dot @ rod.SdT, fr.d_sat_m_s) if fr.mu > 0 else None
            if single:
                f, ffr, _, _ = friction_fixed_point(fT, lambda x: fT + H @ x, musig, fr)
            else:
                f, ffr, _, _ = friction_fixed_point(fT, lambda x: fT + (H @ x[..., None])[..., 0], musig, fr)
            if ffr is None:
                F[..., rod.contact] += f * cC
                F[..., rod.contact + S] -= f * sC
            else:
                F[..., rod.contact] += f * cC - ffr * sC
                F[..., rod.contact + S] -= f * sC + ffr * cC
                My[..., rod.contact] += hx * ffr
        Tend = T if ffr is None else T - np.sum(ffr, axis=-1)
        n = rod.end
        F[..., n] -= Tend * s[..., nc]
        F[..., n + S] -= Tend * c[..., nc]
        My[..., n] += hx * Tend

    @staticmethod
    def _operator_1(rod: _Rod, cC, sC, la, reg: float) -> np.ndarray:
        """:func:`vp_model.contact.ls_operator` of A = [cos; -sin; la] (3, nc) for one real lane.

        The same augmented system, assembled in a preallocated Fortran array (|A|_F^2 = nc +
        |la|^2 in closed form: each column [cos, -sin, la] has norm^2 1 + la^2) and solved by
        LAPACK ``gesv`` without numpy's per-call overhead.
        """
        nc = rod.nc
        fro = np.sqrt(nc + la @ la)
        a = fro / np.sqrt(3 * nc)
        K = rod.K
        K[0, 0] = K[1, 1] = K[2, 2] = a
        K[0, 3:] = K[3:, 0] = cC
        K[1, 3:] = K[3:, 1] = -sC
        K[2, 3:] = K[3:, 2] = la
        K[rod.diag_c, rod.diag_c] = -((reg * fro) ** 2) / a
        _, _, sol, info = _dgesv(K, rod.rhs)
        if info != 0:
            sol = np.linalg.solve(K, rod.rhs)
        return sol[3:]  # (nc, 3)

    def _actuation_general(self, rods, tensions, Theta, pos, beta, beta_dot, F, My):
        """Rods outside the closed form through :func:`vp_model.contact.actuation_loads`."""
        S = self.S
        c, s = np.cos(Theta), np.sin(Theta)
        z = np.zeros_like(c)
        o = np.ones_like(c)
        R = np.stack([np.stack([c, z, s], -1), np.stack([z, o, z], -1), np.stack([-s, z, c], -1)], -2)
        p = np.stack([pos[..., :S], z, pos[..., S:]], -1)
        dt = F.dtype
        q = np.zeros(beta.shape + (2,), dtype=dt)
        q[..., 0] = beta
        qd = np.zeros(beta_dot.shape + (2,), dtype=np.result_type(beta_dot, float))
        qd[..., 0] = beta_dot
        T = np.zeros(len(tensions))
        T[rods] = np.asarray(tensions, dtype=float)[rods]
        Fa, Ma, _ = actuation_loads(self.frames, FramePose(p=p, R=R), q, T, self.friction, planar=True, qdot=qd)
        F[..., :S] += Fa[..., 0]
        F[..., S:] += Fa[..., 2]
        My += Ma[..., 1]
