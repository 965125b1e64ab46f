"""The VP model's equations of motion, Eqs. (53)-(58): :class:`VPDynamics`.

Kane's equations (Eq. (4)) with the inertial wrenches of Eq. (55) give Eq. (53),
M_wgt(q) q-ddot = V_wgt(q, q-dot), with (Eqs. (56)-(57))::

    M_wgt = sum_i m_i V_i^T V_i + W_i^T I_i W_i,       I_i = R_i diag(I_loc,i) R_i^T   (Eq. (22))
    V_wgt = Q_el + Q_gr + Q_act(q, q-dot)
            + sum_i V_i^T (-m_i a_i) + W_i^T (-I_i alpha_i - omega_i x I_i omega_i)

V_i, W_i (3 x n) are the partial linear and angular velocities (Eq. (2)) and a_i, alpha_i
the bias accelerations sum_k v-dot_{i,k} q-dot_k, sum_k omega-dot_{i,k} q-dot_k (Eq. (54)),
computed in closed form by :mod:`vp_model.dynamics.kinematics`.  Because the kinematics
use the exact angular velocity of the local frames (:mod:`vp_model.kinematics`), these are
exactly Lagrange's equations for T = 1/2 q-dot^T M_wgt q-dot: without friction and
actuation, planar motion conserves T + U exactly (the tests check it).

Friction (Sec. 4.5): the contact/friction iteration of statics runs at every right-hand-side
evaluation with sigma = sat(d-dot / d_sat) (Eq. (45)) on the sliding velocities of Eq. (46)'s
time derivative (:func:`vp_model.contact.actuation_loads` with ``qdot``).  As sat(0) = 0,
friction vanishes at rest: the dynamic model settles where the frictionless (contact-only)
static equilibrium is, not where the static model with the sign rule sgn(d) puts it.

Jacobian: every function of the right-hand side is analytic in (q, q-dot) (the friction
saturation decides its branch on real parts), so d f / dX is evaluated exactly by the complex
step (:mod:`vp_model.newton`), all 2 n lanes X + i h e_k in one batched call.

Planar cases (Sec. 6.1) integrate only beta and beta-dot; their right-hand side is the fast
planar path of :mod:`vp_model.dynamics.planar` (equal to the general chain to round-off).
One real state goes through :meth:`VPDynamics.rhs` with a LAPACK Cholesky solve of M_wgt.

Torsion (``torsion=True``, spatial only; :mod:`vp_model.twist_kinematics`): three coordinates
(beta, gamma, tau) per subsegment, n = 3 S; the same Eqs. (53)-(57) with the partial velocities
of the twisting arc (the polar inertia I_zz of each frame enters M_wgt through the body-frame
angular partials), the bias terms of :mod:`vp_model.dynamics.twist_bias` and the core's twist
stiffness -G J L tau in Q_el.  The rods' actuation (the paper's contact, Eqs. (31)-(50)) reads
the frames' poses (twist included) and the bending curvatures (beta, gamma) only (their sliding,
Eq. (46), is linear in the curvatures).  The compiled kernels have no twist coordinate: the
numpy path, said in ``kernel_note``.
"""

from __future__ import annotations

import numpy as np

from .. import backend as _backend
from ..contact import Friction, actuation_loads
from ..kinematics import chain_kinematics, generalised_forces, partial_velocity_matrices
from ..loads import elastic_forces, sliding_displacements
from ..model import VPModel
from ..newton import complex_step_jacobian, complex_step_lanes
from .kinematics import chain_bias_accelerations
from .newmark_scheme import STEP_BUDGET
from .planar import PlanarDynamics

__all__ = ["VPDynamics", "SingularMassError"]

#: Relative eigenvalue floor of M_wgt below which it is called singular.
_SINGULAR_RCOND = 1e-12


class SingularMassError(ValueError):
    """M_wgt is singular (massless frames, e.g. subsegments > 1 with wire='paper')."""


class VPDynamics:
    """M_wgt, V_wgt and the first-order right-hand side (Eq. (58)) of one VP model.

    Parameters
    ----------
    model
        The VP model (frames, masses, stiffnesses).
    tension
        T(t) -> (R,) base tensions (N), or a constant (R,) array.
    gravity_m_s2
        Gravity vector (3,) in the base frame.
    friction
        :class:`vp_model.contact.Friction` (mu, iteration rule, d_sat).
    planar
        Integrate only beta, beta-dot (gamma = 0 is an invariant for the load).
    fast_planar
        Use the fast planar path (:mod:`vp_model.dynamics.planar`) for planar runs (default);
        False evaluates the general chain and keeps only the beta columns (for cross-checks).

    torsion
        Spatial only: carry the core's twist rate tau (rad/m) per subsegment (n = 3 S; ignored
        when ``planar``).

    Coordinates: the free unknowns x (n,) are beta (planar, n = S) or q.ravel() (n = 2 S; with
    torsion n = 3 S, q (S, 3) = (beta, gamma, tau)); state X = [x, x-dot] (2 n,).  Every method
    takes leading batch dimensions.
    """

    def __init__(
        self,
        model: VPModel,
        tension,
        gravity_m_s2,
        friction: Friction | None = None,
        *,
        planar: bool = False,
        fast_planar: bool = True,
        check_mass: bool = True,
        backend: str = "auto",
        external=None,
        torsion: bool = False,
    ):
        self.model = model
        #: the backend option and what :func:`vp_model.backend.resolve` made of it
        self.backend_requested = backend
        self.backend = _backend.resolve(backend)
        self.frames = fr = model.frames
        self.friction = friction or Friction()
        self.planar = bool(planar)
        self.S = S = fr.n_frames
        #: the twist coordinate tau per subsegment (spatial runs only)
        self.torsion = bool(torsion) and not self.planar
        #: coordinates per subsegment of q: 2 (beta, gamma) or 3 (with the twist tau)
        self.nq = 3 if self.torsion else 2
        self.n = S if planar else self.nq * S
        self.gravity = np.asarray(gravity_m_s2, dtype=float)
        if callable(tension):
            self.tension = tension
        else:
            Tc = np.asarray(tension, dtype=float)
            self.tension = lambda t: Tc
        self.m = fr.mass_kg
        self.Iloc = fr.inertia_kg_m2
        self.Fg = self.m[:, None] * self.gravity[None, :]
        #: the tendons and tip load (:class:`vp_model.tendons.ExternalDrive`) or None
        self.external = external if external is not None and external.active else None
        #: tendon tensions T(t) -> (K,) N (the spans of simulate cut it at its breakpoints), or None
        self.tendon_tension = self.external.history.fun if self.external is not None else None
        # tendons and tip loads are frame wrenches of the general chain (numpy): no fast planar path
        self.fast = self.planar and fast_planar and self.external is None
        if self.fast:
            self.pd = PlanarDynamics(fr, self.gravity, self.friction)
        #: the compiled kernel (vp_model.kernels.planar or .spatial) or None (numpy path)
        self.kernel = None
        self.kernel_note = None
        # subclasses that change the terms (vp_model.coupled) keep the numpy path
        custom = type(self)._terms_planar is not VPDynamics._terms_planar
        if self.external is not None:
            self.kernel_note = (
                "tendon or tip loads: numpy general chain (the compiled dynamics kernels have no tendon terms)"
            )
        elif custom:
            self.kernel_note = f"{type(self).__name__}: numpy path (its terms are not in the compiled kernel)"
        elif self.torsion:
            self.kernel_note = "torsion: numpy path (the compiled dynamics kernels have no twist coordinate)"
        elif self.backend == "numpy":
            self.kernel_note = "backend numpy: numpy path"
        elif self.fast:
            from ..kernels import planar as _k

            self.kernel = _k.PlanarKernel(fr, self.gravity, self.friction)
        else:  # the general (spatial) chain's compiled kernel
            from ..kernels import spatial as kernels_spatial

            self.kernel, self.kernel_note = kernels_spatial.for_dynamics(
                fr, self.gravity, self.friction, planar=self.planar, fast=self.fast, custom=custom
            )
        self.stats = {"rhs_calls": 0, "rhs_lanes": 0, "jac_calls": 0}
        if check_mass:
            self.check_mass_matrix(np.zeros(self.n) + 0.01)

    @property
    def newmark_options(self) -> dict:
        """The Newmark driver's Newton budget for this system (:func:`~vp_model.dynamics.drivers.newmark_run`):
        :data:`~vp_model.dynamics.newmark_scheme.STEP_BUDGET`, 16 iterations per attempt, a Jacobian
        refresh after a step that needed more than 12.
        GeneralizedAlpha's own 8 / 4 halved the paper contact's 2.56 s rod 1-1 10 N step (from
        straight, gravity on) 330 times, 2265 steps for 1372: the halvings' step changes left its tip
        path 31.6 mm from a 100x finer step's (peak-to-peak 70.0 against 55.8 mm) at 12x real time;
        16 / 12 halves none, 10.3 mm and 56.9 mm at 90x.  Fig. 8's case (no tension) never halved
        and is unchanged to the bit.  Planar runs only: out of the plane (rod 2-1 10 N, 1 s) 16 / 12
        was worse, 449 halvings, 136 s CPU and 373 mm from the fine run against 554, 75 s and 77 mm
        at 8 / 4 (the fine run itself took 65 s), so spatial runs keep GeneralizedAlpha's own."""
        return dict(zip(("max_newton", "refresh_iterations"), STEP_BUDGET)) if self.planar else {}

    # --- coordinates ------------------------------------------------------------------------
    def full_q(self, x: np.ndarray) -> np.ndarray:
        """(..., n) free unknowns -> (..., S, 2) coordinates ((..., S, 3) with torsion)."""
        x = np.asarray(x)
        if self.planar:
            q = np.zeros(x.shape[:-1] + (self.S, 2), dtype=x.dtype)
            q[..., 0] = x
            return q
        return x.reshape(x.shape[:-1] + (self.S, self.nq))

    def free(self, q: np.ndarray) -> np.ndarray:
        """(..., S, 2) (or (..., S, 3) with torsion; a (..., S, 2) q then has zero twist) -> (..., n)."""
        q = np.asarray(q)
        if self.planar:
            return q[..., 0]
        if self.torsion and q.shape[-1] == 2:
            q = np.concatenate([q, np.zeros(q.shape[:-1] + (1,), dtype=q.dtype)], -1)
        return q.reshape(q.shape[:-2] + (self.nq * self.S,))

    # --- Eqs. (53)-(57) ---------------------------------------------------------------------------
    def terms(self, x, xd, t: float = 0.0, *, forces: bool = True):
        """(M_wgt (..., n, n), V_wgt (..., n)) at unknowns x and rates xd (Eqs. (56)-(57))."""
        x = np.asarray(x)
        xd = np.asarray(xd)
        if self.fast:
            return self._terms_planar(x, xd, t, forces)
        return self._terms_general(x, xd, t, forces)

    def _terms_planar(self, beta, beta_dot, t, forces):
        """The fast planar path (:mod:`vp_model.dynamics.planar`)."""
        if not forces:
            return self.pd.terms(beta)
        return self.pd.terms(beta, beta_dot, self.tension(t))

    def _terms_general(self, x, xd, t, forces):
        fr = self.frames
        # complex q when only q-dot is complex: actuation_loads takes its dtype from q
        q = self.full_q(x).astype(np.result_type(x, xd), copy=False)
        qd = self.full_q(xd)
        kin = chain_kinematics(q, fr.lengths_m)
        R = kin.R
        M = None
        if not (forces and getattr(self, "_no_mass", False)):  # M_wgt, Eq. (57)
            V, W = partial_velocity_matrices(kin)  # (..., S, 3, 2S) (3S with torsion)
            Wl = np.einsum("...sji,...sjk->...sik", R, W)  # body-frame angular partials
            G = np.concatenate([np.sqrt(self.m)[:, None, None] * V, np.sqrt(self.Iloc)[:, :, None] * Wl], -2)
            if self.planar:
                G = G[..., 0::2]
            Gf = G.reshape(G.shape[:-3] + (6 * self.S, self.n))
            M = np.swapaxes(Gf, -1, -2) @ Gf
        if not forces:
            return M, None
        v, om, a, al = chain_bias_accelerations(kin, qd, fr.lengths_m)
        oml = np.einsum("...sji,...sj->...si", R, om)
        all_ = np.einsum("...sji,...sj->...si", R, al)
        Mb_l = -(self.Iloc * all_ + np.cross(oml, self.Iloc * oml))  # Eq. (55), body frame
        Mb = np.einsum("...sij,...sj->...si", R, Mb_l)
        F = self.Fg - self.m[:, None] * a
        Mt = Mb
        tensions = self.tension(t)
        if np.any(tensions):
            Fa, Ma, _ = actuation_loads(
                fr, kin, q[..., :2], tensions, self.friction, planar=self.planar, qdot=qd[..., :2]
            )
            F = F + Fa
            Mt = Mt + Ma
        if self.external is not None:  # tendons and tip load (vp_model.tendons), frame wrenches
            F = np.array(F, dtype=np.result_type(F, q))
            Mt = np.array(Mt, dtype=F.dtype)
            self.external.at(self.tendon_tension(t)).wrenches(fr, kin, F, Mt)
        Q = elastic_forces(fr, q) + generalised_forces(kin, F, Mt)
        return M, self.free(Q)

    def mass_matrix(self, x) -> np.ndarray:
        """M_wgt(q) (..., n, n) of Eq. (57) (kg m^2 per (1/m)^2 ... SI: kg m^2)."""
        x = np.asarray(x)
        return self.terms(x, np.zeros_like(x), forces=False)[0]

    def forcing(self, x, xd, t: float = 0.0) -> np.ndarray:
        """V_wgt(q, q-dot) (..., n) of Eq. (57) (N m^2).  The general chain skips M_wgt here (its
        n x n product per lane is most of a complex-step lane's cost, and V_wgt does not need it)."""
        self._no_mass = True
        try:
            return self.terms(x, xd, t)[1]
        finally:
            self._no_mass = False

    def velocity_terms(self, x, xd) -> np.ndarray:
        """The velocity-dependent part of V_wgt (inertial bias and gyroscopic terms) (..., n)."""
        x = np.asarray(x)
        xd = np.asarray(xd)
        bare = VPDynamics(
            self.model,
            np.zeros(self.frames.n_rods),
            np.zeros(3),
            planar=self.planar,
            fast_planar=self.fast,
            check_mass=False,
            torsion=self.torsion,
        )
        return bare.forcing(x, xd) - bare.forcing(x, np.zeros_like(xd))

    def check_mass_matrix(self, x) -> None:
        """Raise :class:`SingularMassError` if M_wgt(x) is singular (massless frames)."""
        M = self.mass_matrix(np.asarray(x, dtype=float))
        ev = np.linalg.eigvalsh(M)
        if not ev[0] > _SINGULAR_RCOND * ev[-1]:
            lump = self.frames.lumping
            raise SingularMassError(
                f"the VP mass matrix M_wgt is singular (eigenvalues {ev[0]:.3e} .. {ev[-1]:.3e}): "
                f"{int(np.sum(self.frames.mass_kg == 0))} of {self.S} frames carry no mass "
                f"(subsegments={self.frames.subsegments}, wire={lump.wire!r}); use Lumping(wire='tributary') "
                "(--wire tributary) so every frame carries its share of the wire"
            )

    # --- Eq. (58) ----------------------------------------------------------------------------
    def rhs_batch(self, t: float, X: np.ndarray) -> np.ndarray:
        """X-dot = [x-dot; M_wgt^-1 V_wgt] for states X (..., 2 n) (Eq. (58))."""
        n = self.n
        x, xd = X[..., :n], X[..., n:]
        M, Q = self.terms(x, xd, t)
        xdd = np.linalg.solve(M, Q[..., None])[..., 0]
        self.stats["rhs_lanes"] += int(np.prod(X.shape[:-1], dtype=int))
        return np.concatenate([xd, xdd], -1)

    def rhs(self, t: float, X: np.ndarray) -> np.ndarray:
        """X-dot for one real state (2 n,): the path every integrator step takes."""
        self.stats["rhs_calls"] += 1
        k = self.kernel
        if k is not None and X.dtype == np.float64:
            T = np.asarray(self.tension(t), dtype=float)
            if k.supports(T):
                self.stats["rhs_lanes"] += 1
                return k.rhs(X, T)
        if self.fast and X.dtype == np.float64:
            from scipy.linalg.lapack import dposv as _dposv

            n = self.n
            xd = X[n:]
            M, Q = self._terms_planar(X[:n], xd, t, True)
            _, a, info = _dposv(M, Q)  # Cholesky: M_wgt is SPD
            if info != 0:
                a = np.linalg.solve(M, Q)
            self.stats["rhs_lanes"] += 1
            out = np.empty(2 * n)
            out[:n] = xd
            out[n:] = a
            return out
        return self.rhs_batch(t, X[None, :])[0]

    def jac(self, t: float, X: np.ndarray) -> np.ndarray:
        """d X-dot / d X (2 n, 2 n), exact by the complex step in 2 n batched lanes."""
        self.stats["jac_calls"] += 1
        k = self.kernel
        if k is not None:
            T = np.asarray(self.tension(t), dtype=float)
            if k.supports(T):
                return k.jac(X, T)
        return complex_step_jacobian(self.rhs_batch(t, complex_step_lanes(X)))

    # --- energy -------------------------------------------------------------------------------
    def kinetic_energy(self, x, xd) -> np.ndarray:
        M = self.mass_matrix(x)
        return 0.5 * np.einsum("...j,...jk,...k->...", xd, M, xd)

    def base_sliding_rates(self, xd) -> np.ndarray:
        """d-dot_base,j (m/s) (..., R): rate at which each rod is drawn in at the base (Eq. (46))."""
        fr = self.frames
        qd = self.full_q(xd)[..., :2]  # the twist does not slide the rods (Eq. (46))
        per = fr.lengths_m[:, None] * (qd @ fr.holes_m.T)  # (..., S, R)
        present = np.arange(self.S)[:, None] <= fr.rod_end_frames[None, :]
        return np.sum(per * present, -2)

    def tendon_drawn_in(self, x) -> np.ndarray:
        """-L(q) (..., K) m: how far each tendon is drawn in at the base (up to a constant; its
        tension works on this, :mod:`vp_model.dynamics.energy`)."""
        from ..tendons import tendon_layout, tendon_lengths

        kin = chain_kinematics(self.full_q(np.asarray(x, dtype=float)), self.frames.lengths_m)
        return -tendon_lengths(tendon_layout(self.frames), kin)

    def tension_power(self, t: float, x, xd) -> np.ndarray:
        """sum_j T_j(t) d-dot_base,j (W): power of the base tensions."""
        return self.base_sliding_rates(xd) @ self.tension(t)

    def friction_power(self, t: float, x, xd) -> np.ndarray:
        """sum_{j,c} f_fr,c,j d-dot_c,j >= 0 (W): power dissipated at the rod-disk contacts."""
        fr = self.frames
        T = self.tension(t)
        q, qd = self.full_q(x), self.full_q(xd)[..., :2]
        out = np.zeros(np.shape(x)[:-1])
        if self.friction.mu == 0 or not np.any(T):
            return out
        kin = chain_kinematics(q, fr.lengths_m)
        for j in np.flatnonzero(T):
            contact = fr.contact_frames(j)
            if contact.size == 0:
                continue
            Tj = np.zeros_like(T)
            Tj[j] = T[j]
            F, _, _ = actuation_loads(fr, kin, q[..., :2], Tj, self.friction, planar=self.planar, qdot=qd)
            zc = kin.R[..., contact, :, :][..., :, 2]
            ffr = -np.sum(F[..., contact, :] * zc, -1)  # F = f n_hat - f_fr z_c
            dd = sliding_displacements(fr, qd, j, contact)
            out = out + np.sum(ffr * dd, -1)
        return out
