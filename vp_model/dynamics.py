"""Virtual-power dynamics of the VP model, Eqs. (53)-(58), and its time integration.

Equations of motion
-------------------
Kane's equations (Eq. (4)) with the inertial wrenches of Eq. (55) give Eq. (53),
M_wgt(q) q-ddot = V_wgt(q, q-dot), with (Eqs. (56)-(57))::

    M_wgt = sum_i m_i V_i^T V_i + W_i^T I_i W_i,       I_i = R_i diag(I_loc,i) R_i^T   (Eq. (22))
    V_wgt = Q_el + Q_gr + Q_act(q, q-dot)
            + sum_i V_i^T (-m_i a_i) + W_i^T (-I_i alpha_i - omega_i x I_i omega_i)

V_i, W_i (3 x n) are the partial linear and angular velocities (Eq. (2)) and a_i, alpha_i
the bias accelerations sum_k v-dot_{i,k} q-dot_k, sum_k omega-dot_{i,k} q-dot_k (Eq. (54)),
computed in closed form by :mod:`vp_model.dynamics_kinematics`.  Because the kinematics
use the exact angular velocity of the local frames (:mod:`vp_model.kinematics`), these are
exactly Lagrange's equations for T = 1/2 q-dot^T M_wgt q-dot: without friction and
actuation, planar motion conserves T + U exactly (the tests check it).  The first-order
form Eq. (58), X = [q; q-dot], is integrated by :func:`scipy.integrate.solve_ivp`.

Friction (Sec. 4.5): the contact/friction iteration of statics runs at every right-hand-side
evaluation with sigma = sat(d-dot / d_sat) (Eq. (45)) on the sliding velocities of Eq. (46)'s
time derivative (:func:`vp_model.contact.actuation_loads` with ``qdot``).  As sat(0) = 0,
friction vanishes at rest: the dynamic model settles where the frictionless (contact-only)
static equilibrium is, not where the static model with the sign rule sgn(d) puts it.

Jacobian: every function of the right-hand side is analytic in (q, q-dot) (the friction
saturation decides its branch on real parts), so d f / dX is evaluated exactly by the complex
step, all 2 n lanes X + i h e_k in one batched call, and passed to the implicit methods as
``jac``.

Planar cases (Sec. 6.1) integrate only beta and beta-dot; their right-hand side is the fast
planar path of :mod:`vp_model.dynamics_planar` (equal to the general chain to round-off; the
planar chain of :class:`vp_model.dynamics_kinematics.PlanarChain` with
:func:`vp_model.contact.actuation_loads` remains for tolerance-mode friction).  One real state
goes through :meth:`VPDynamics.rhs` with a LAPACK Cholesky solve of M_wgt.

Integrators: the solve_ivp methods, and ``method="newmark"``, the fixed-step implicit
trapezoidal Newmark / generalised-alpha solver of :mod:`vp_model.integrators` (an
:class:`scipy.integrate.OdeSolver`).  Releasing the robot from straight excites all its
planar modes (8.8 ... 900 Hz for the prototype) and the model has no damping, so an
error-controlled method must resolve the highest one (~5 kHz steps); Newmark's step is set by
the lowest mode's period error instead (1e-3: h ~ 2 ms) and the unresolved modes are aliased
(period elongation, amplitude kept), which the result reports (``details["integrator"]``).

Energy bookkeeping: kinetic + elastic + gravitational energy at the output samples; the
dissipated friction work int sum_c f_fr,c d-dot_c dt and the work of the rod tensions
int sum_j T_j d-dot_base,j dt are integrated by the trapezoid rule on the output samples
(so their accuracy follows the output rate, ``dt_out``).
"""

from __future__ import annotations

import csv
import time
from dataclasses import dataclass, field, replace
from typing import Callable, Mapping, Sequence

import numpy as np
from scipy.integrate import solve_ivp
from scipy.linalg.lapack import dposv as _dposv

from .contact import Friction, actuation_loads
from .design import RobotDesign
from .dynamics_kinematics import PlanarChain, chain_bias_accelerations
from .dynamics_planar import PlanarDynamics
from .integrators import GeneralizedAlpha, NewtonConvergenceError, integrate_fixed
from .kinematics import chain_kinematics, generalised_forces, partial_velocity_matrices
from .loadcase import LoadCase
from .loads import elastic_energy, elastic_forces, gravity_energy, sliding_displacements
from .lumping import Lumping
from .model import VPModel, is_planar
from .results import to_jsonable

__all__ = [
    "TensionInput",
    "VPDynamics",
    "DynamicResult",
    "SingularMassError",
    "NewtonConvergenceError",
    "simulate",
    "METHODS",
    "START_RULES",
]

#: Methods accepted: solve_ivp's (RK45 is the analogue of the paper's ode45) and "newmark", the
#: fixed-step trapezoidal Newmark / generalised-alpha solver of :mod:`vp_model.integrators`.
METHODS = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA", "newmark")
IMPLICIT = ("Radau", "BDF", "LSODA", "newmark")
#: Initial states: released from straight, or from the zero-actuation equilibrium (Sec. 6.1).
START_RULES = ("straight", "equilibrium")
_H = 1e-30  # complex step
#: Relative eigenvalue floor of M_wgt below which it is called singular.
_SINGULAR_RCOND = 1e-12


class SingularMassError(ValueError):
    """M_wgt is singular (massless frames, e.g. subsegments > 1 with wire='paper')."""


# --------------------------------------------------------------------------------------------
# tension input
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class TensionInput:
    """Rod base tensions T_j(t) (N): a step, a ramp or a sampled time series.

    ``kind="step"``: ``initial_n`` before ``t_start_s``, ``tensions_n`` from it on (the
    paper's case studies: a step at t = 0 from zero).  ``kind="ramp"``: linear from
    ``initial_n`` to ``tensions_n`` over [t_start_s, t_start_s + duration_s].
    ``kind="samples"``: piecewise-linear through ``samples_n[rod]`` at ``times_s``, held
    constant outside.  Rods not named carry no tension.
    """

    kind: str = "step"
    tensions_n: Mapping[str, float] = field(default_factory=dict)
    initial_n: Mapping[str, float] = field(default_factory=dict)
    t_start_s: float = 0.0
    duration_s: float = 0.0
    times_s: tuple = ()
    samples_n: Mapping[str, tuple] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.kind not in ("step", "ramp", "samples"):
            raise ValueError(f"TensionInput.kind must be 'step', 'ramp' or 'samples', got {self.kind!r}")
        if not (np.isfinite(self.t_start_s) and self.t_start_s >= 0):
            raise ValueError(f"TensionInput.t_start_s must be >= 0 (s), got {self.t_start_s!r}")
        if self.kind == "ramp" and not (self.duration_s > 0):
            raise ValueError(f"TensionInput.duration_s must be > 0 (s) for a ramp, got {self.duration_s!r}")
        if self.kind == "samples":
            t = np.asarray(self.times_s, dtype=float)
            if t.ndim != 1 or t.size < 2 or np.any(np.diff(t) <= 0):
                raise ValueError("TensionInput.times_s must be at least two increasing times (s)")
            for rod, vals in self.samples_n.items():
                if np.asarray(vals).shape != t.shape:
                    raise ValueError(f"TensionInput.samples_n[{rod!r}] must have one value per time "
                                     f"({t.size}), got shape {np.asarray(vals).shape}")

    @classmethod
    def step(cls, tensions_n: Mapping[str, float], t_start_s: float = 0.0,
             initial_n: Mapping[str, float] | None = None) -> "TensionInput":
        return cls("step", dict(tensions_n), dict(initial_n or {}), t_start_s)

    @classmethod
    def ramp(cls, tensions_n: Mapping[str, float], duration_s: float, t_start_s: float = 0.0,
             initial_n: Mapping[str, float] | None = None) -> "TensionInput":
        return cls("ramp", dict(tensions_n), dict(initial_n or {}), t_start_s, duration_s)

    @classmethod
    def sampled(cls, times_s: Sequence[float], samples_n: Mapping[str, Sequence[float]]) -> "TensionInput":
        return cls("samples", times_s=tuple(float(t) for t in times_s),
                   samples_n={k: tuple(float(v) for v in vals) for k, vals in samples_n.items()})

    def rods(self) -> set[str]:
        return set(self.tensions_n) | set(self.initial_n) | set(self.samples_n)

    def compile(self, design: RobotDesign) -> tuple[Callable[[float], np.ndarray], list[float], np.ndarray]:
        """(T(t) -> (R,) in Eq. (51) order, breakpoints in time (s), max |T| per rod)."""
        names = design.rod_names
        for k in self.rods():
            if k not in names:
                raise ValueError(f"tension on unknown rod {k!r}; this design has rods {', '.join(names)}")

        def vec(mapping):
            return np.array([float(mapping.get(n, 0.0)) for n in names])

        if self.kind == "samples":
            t = np.asarray(self.times_s, dtype=float)
            vals = np.array([np.asarray(self.samples_n.get(n, np.zeros(t.size)), dtype=float) for n in names])

            def fun(tt: float) -> np.ndarray:
                return np.array([np.interp(tt, t, v) for v in vals])
            return fun, [], np.max(np.abs(vals), axis=1)
        T0, T1 = vec(self.initial_n), vec(self.tensions_n)
        t0 = float(self.t_start_s)
        if self.kind == "step":
            def fun(tt: float) -> np.ndarray:
                return T1 if tt >= t0 else T0
            return fun, ([t0] if t0 > 0 else []), np.maximum(np.abs(T0), np.abs(T1))
        t1 = t0 + float(self.duration_s)

        def fun(tt: float) -> np.ndarray:
            lam = min(max((tt - t0) / (t1 - t0), 0.0), 1.0)
            return T0 + lam * (T1 - T0)
        return fun, [b for b in (t0, t1) if b > 0], np.maximum(np.abs(T0), np.abs(T1))

    def describe(self) -> dict:
        out = {"kind": self.kind}
        if self.kind == "samples":
            out.update(times_s=list(self.times_s), samples_n={k: list(v) for k, v in self.samples_n.items()})
        else:
            out.update(tensions_n=dict(self.tensions_n), initial_n=dict(self.initial_n), t_start_s=self.t_start_s)
            if self.kind == "ramp":
                out["duration_s"] = self.duration_s
        return out


# --------------------------------------------------------------------------------------------
# the dynamic system
# --------------------------------------------------------------------------------------------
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
        Use the planar chain for planar runs (default); False evaluates the general chain
        and keeps only the beta columns (for cross-checks).

    Coordinates: the free unknowns x (n,) are beta (planar, n = S) or q.ravel() (n = 2 S);
    state X = [x, x-dot] (2 n,).  Every method takes leading batch dimensions.
    """

    def __init__(self, model: VPModel, tension, gravity_m_s2, friction: Friction | None = None, *,
                 planar: bool = False, fast_planar: bool = True, check_mass: bool = True):
        self.model = model
        self.frames = fr = model.frames
        self.friction = friction or Friction()
        self.planar = bool(planar)
        self.S = S = fr.n_frames
        self.n = S if planar else 2 * S
        self.gravity = np.asarray(gravity_m_s2, dtype=float)
        if callable(tension):
            self.tension = tension
        else:
            Tc = np.asarray(tension, dtype=float)
            self.tension = lambda t: Tc
        self.m = fr.mass_kg
        self.Iloc = fr.inertia_kg_m2
        self.Fg = self.m[:, None] * self.gravity[None, :]
        self.fast = self.planar and fast_planar
        if self.fast:
            self.chain = PlanarChain(fr.lengths_m)
            # constant rotational part of M_wgt: sum_i I_yy,i T_i^T T_i
            self.M_rot = self.chain.T.T @ (self.Iloc[:, 1][:, None] * self.chain.T)
            self.sqrt_m = np.sqrt(self.m)
            self.pd = PlanarDynamics(fr, self.gravity, self.friction)
            # the fast contact path: fixed friction iterations, rods with holes in the x-z plane
            self._pd_contact = PlanarDynamics.supports(self.friction)
            self._hole_in_plane = np.abs(fr.holes_m[:, 1]) <= 1e-12 * max(np.abs(fr.holes_m).max(initial=0), 1e-30)
        self.stats = {"rhs_calls": 0, "rhs_lanes": 0, "jac_calls": 0}
        if check_mass:
            self.check_mass_matrix(np.zeros(self.n) + 0.01)

    # --- coordinates ------------------------------------------------------------------------
    def full_q(self, x: np.ndarray) -> np.ndarray:
        """(..., n) free unknowns -> (..., S, 2) coordinates."""
        x = np.asarray(x)
        if self.planar:
            q = np.zeros(x.shape[:-1] + (self.S, 2), dtype=x.dtype)
            q[..., 0] = x
            return q
        return x.reshape(x.shape[:-1] + (self.S, 2))

    def free(self, q: np.ndarray) -> np.ndarray:
        """(..., S, 2) -> (..., n)."""
        q = np.asarray(q)
        return q[..., 0] if self.planar else q.reshape(q.shape[:-2] + (2 * self.S,))

    # --- Eqs. (53)-(57) ---------------------------------------------------------------------------
    def _actuation(self, q, qd, tensions, pose):
        if not np.any(tensions):
            return None
        F, M, _ = actuation_loads(self.frames, pose, q, tensions, self.friction, planar=self.planar, qdot=qd)
        return F, M

    def terms(self, x, xd, t: float = 0.0, *, forces: bool = True):
        """(M_wgt (..., n, n), V_wgt (..., n)) at unknowns x and rates xd (Eqs. (56)-(57))."""
        x = np.asarray(x)
        xd = np.asarray(xd)
        if self.fast:
            return self._terms_planar(x, xd, t, forces)
        return self._terms_general(x, xd, t, forces)

    def _terms_planar(self, beta, beta_dot, t, forces):
        tensions = self.tension(t) if forces else None
        if not forces:
            return self.pd.terms(beta)
        if not np.any(tensions) or (self._pd_contact and np.all(self._hole_in_plane[tensions != 0])):
            return self.pd.terms(beta, beta_dot, tensions)
        return self._terms_planar_chain(beta, beta_dot, tensions)

    def _terms_planar_chain(self, beta, beta_dot, tensions):
        """The planar chain with the general contact routine (tolerance-mode friction)."""
        forces = True
        act = forces and bool(np.any(tensions))
        ch = self.chain.evaluate(beta, beta_dot if forces else None, pose=act)
        Vx, Vz = ch["Vx"], ch["Vz"]                   # (..., S, S)
        mVx = self.m[:, None] * Vx
        mVz = self.m[:, None] * Vz
        M = np.swapaxes(Vx, -1, -2) @ mVx + np.swapaxes(Vz, -1, -2) @ mVz + self.M_rot
        if not forces:
            return M, None
        # Eq. (56)-(57): frame forces in (x, z) are gravity - m a_bias (alpha_bias = 0 and the
        # gyroscopic term vanishes in planar motion: omega is along the principal axis y)
        # complex q when only q-dot is complex: actuation_loads takes its dtype from q
        q = self.full_q(beta).astype(np.result_type(beta, beta_dot), copy=False)
        Q = (self.Fg[:, 0] @ Vx + self.Fg[:, 2] @ Vz - (ch["ax"][..., None, :] @ mVx)[..., 0, :]
             - (ch["az"][..., None, :] @ mVz)[..., 0, :])
        if act:
            F, Ma, _ = actuation_loads(self.frames, ch["pose"], q, tensions, self.friction,
                                       planar=True, qdot=self.full_q(beta_dot))
            Q = (Q + (F[..., None, :, 0] @ Vx)[..., 0, :] + (F[..., None, :, 2] @ Vz)[..., 0, :]
                 + Ma[..., 1] @ self.chain.T)
        Q = Q + elastic_forces(self.frames, q)[..., 0]
        return M, Q

    def _terms_general(self, x, xd, t, forces):
        fr = self.frames
        q = self.full_q(x).astype(np.result_type(x, xd), copy=False)   # see _terms_planar
        qd = self.full_q(xd)
        kin = chain_kinematics(q, fr.lengths_m)
        V, W = partial_velocity_matrices(kin)          # (..., S, 3, 2S)
        R = kin.R
        Wl = np.einsum("...sji,...sjk->...sik", R, W)   # body-frame angular partials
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
        Mb_l = -(self.Iloc * all_ + np.cross(oml, self.Iloc * oml))          # Eq. (55), body frame
        Mb = np.einsum("...sij,...sj->...si", R, Mb_l)
        F = self.Fg - self.m[:, None] * a
        Mt = Mb
        tensions = self.tension(t)
        if np.any(tensions):
            Fa, Ma, _ = actuation_loads(fr, kin, q, tensions, self.friction, planar=self.planar, qdot=qd)
            F = F + Fa
            Mt = Mt + Ma
        Q = elastic_forces(fr, q) + generalised_forces(kin, F, Mt)
        return M, self.free(Q)

    def mass_matrix(self, x) -> np.ndarray:
        """M_wgt(q) (..., n, n) of Eq. (57) (kg m^2 per (1/m)^2 ... SI: kg m^2)."""
        x = np.asarray(x)
        return self.terms(x, np.zeros_like(x), forces=False)[0]

    def forcing(self, x, xd, t: float = 0.0) -> np.ndarray:
        """V_wgt(q, q-dot) (..., n) of Eq. (57) (N m^2)."""
        return self.terms(x, xd, t)[1]

    def velocity_terms(self, x, xd) -> np.ndarray:
        """The velocity-dependent part of V_wgt (inertial bias and gyroscopic terms) (..., n)."""
        x = np.asarray(x)
        xd = np.asarray(xd)
        bare = VPDynamics(self.model, np.zeros(self.frames.n_rods), np.zeros(3), planar=self.planar,
                          fast_planar=self.fast, check_mass=False)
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
                "(--wire tributary) so every frame carries its share of the wire")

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
        if self.fast and X.dtype == np.float64:
            n = self.n
            xd = X[n:]
            M, Q = self._terms_planar(X[:n], xd, t, True)
            _, a, info = _dposv(M, Q)          # Cholesky: M_wgt is SPD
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
        N = X.size
        lanes = X[None, :] + (1j * _H) * np.eye(N)
        return np.imag(self.rhs_batch(t, lanes)).T / _H

    # --- energy -------------------------------------------------------------------------------
    def kinetic_energy(self, x, xd) -> np.ndarray:
        M = self.mass_matrix(x)
        return 0.5 * np.einsum("...j,...jk,...k->...", xd, M, xd)

    def base_sliding_rates(self, xd) -> np.ndarray:
        """d-dot_base,j (m/s) (..., R): rate at which each rod is drawn in at the base (Eq. (46))."""
        fr = self.frames
        qd = self.full_q(xd)
        per = fr.lengths_m[:, None] * (qd @ fr.holes_m.T)                  # (..., S, R)
        present = np.arange(self.S)[:, None] <= fr.rod_end_frames[None, :]
        return np.sum(per * present, -2)

    def tension_power(self, t: float, x, xd) -> np.ndarray:
        """sum_j T_j(t) d-dot_base,j (W): power of the base tensions."""
        return self.base_sliding_rates(xd) @ self.tension(t)

    def friction_power(self, t: float, x, xd) -> np.ndarray:
        """sum_{j,c} f_fr,c,j d-dot_c,j >= 0 (W): power dissipated at the rod-disk contacts."""
        fr = self.frames
        T = self.tension(t)
        q, qd = self.full_q(x), self.full_q(xd)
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
            F, _, _ = actuation_loads(fr, kin, q, Tj, self.friction, planar=self.planar, qdot=qd)
            zc = kin.R[..., contact, :, :][..., :, 2]
            ffr = -np.sum(F[..., contact, :] * zc, -1)          # F = f n_hat - f_fr z_c
            dd = sliding_displacements(fr, qd, j, contact)
            out = out + np.sum(ffr * dd, -1)
        return out


# --------------------------------------------------------------------------------------------
# results
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class DynamicResult:
    """A VP time response (SI units) and its integrator statistics."""

    success: bool
    message: str
    method: str
    #: Output times (s), (N,).
    t: np.ndarray
    #: Coordinates (N, S, 2) (1/m) and rates (N, S, 2) (1/(m s)).
    q: np.ndarray
    qdot: np.ndarray
    #: Disk centre positions (N, n_disks, 3) (m).
    disk_positions_m: np.ndarray
    #: Energies (J) at the output times: kinetic, elastic, gravitational; cumulative works (J).
    kinetic_j: np.ndarray
    elastic_j: np.ndarray
    gravity_j: np.ndarray
    friction_work_j: np.ndarray
    tension_work_j: np.ndarray
    nfev: int
    njev: int
    nlu: int
    #: Accepted integrator steps.
    steps: int
    #: Unknowns of the first-order system (2 n).
    states: int
    wall_time_s: float
    #: Time spent on the output (energies, works) after the integration (s).
    post_time_s: float
    rtol: float
    atol: float
    planar: bool
    details: dict = field(default_factory=dict)

    @property
    def tip_path_m(self) -> np.ndarray:
        """Centre of the last disk over time (N, 3)."""
        return self.disk_positions_m[:, -1, :]

    @property
    def t_end_s(self) -> float:
        return float(self.t[-1])

    @property
    def potential_j(self) -> np.ndarray:
        return self.elastic_j + self.gravity_j

    @property
    def energy_j(self) -> np.ndarray:
        """Kinetic + elastic + gravitational energy (J)."""
        return self.kinetic_j + self.elastic_j + self.gravity_j

    @property
    def energy_balance_j(self) -> np.ndarray:
        """E(t) - E(0) - W_tension(t) + W_friction(t) (J): zero for an exact, consistent model."""
        return self.energy_j - self.energy_j[0] - self.tension_work_j + self.friction_work_j

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second of the integration."""
        return (self.t[-1] - self.t[0]) / self.wall_time_s if self.wall_time_s > 0 else float("inf")

    def window(self, fraction: float = 0.5) -> slice:
        """Samples of the last ``fraction`` of the record."""
        n = self.t.size
        return slice(min(n - 1, int(np.floor(n * (1 - fraction)))), n)

    def steady_state_disk_positions_m(self, fraction: float = 0.5) -> np.ndarray:
        """Time average of the disk positions over the last ``fraction`` of the record (m).

        The "steady-state component" of Sec. 6.4: the centre of the oscillation for an
        undamped response, the settled state for a damped one.
        """
        return self.disk_positions_m[self.window(fraction)].mean(axis=0)

    def tip_x_stats(self, fraction: float = 1.0) -> dict:
        x = self.tip_path_m[self.window(fraction), 0]
        return {"mean_m": float(x.mean()), "min_m": float(x.min()), "max_m": float(x.max()),
                "peak_to_peak_m": float(x.max() - x.min())}

    def fft_peak(self, disk: int = -1, component: int = 0, **kw):
        """The paper's frequency route (Sec. 6.5): FFT peak of a disk's displacement.

        ``disk`` is 1-based (or -1 for the tip); see :func:`vp_model.modes.fft_peak`.
        """
        from .modes import fft_peak

        d = disk - 1 if disk > 0 else disk
        return fft_peak(self.t, self.disk_positions_m[:, d, component], **kw)

    def summary(self, fft_disk: int = -1) -> dict:
        """The JSON summary of ``vpfea dynamic`` (ARCHITECTURE.md keys and more)."""
        tip = self.tip_x_stats()
        out = {
            "model": "vp",
            "success": bool(self.success),
            "message": self.message,
            "method": self.method,
            "rtol": self.rtol,
            "atol": self.atol,
            "t_end_s": self.t_end_s,
            "samples": int(self.t.size),
            "tip_x_mean_m": tip["mean_m"],
            "tip_x_peak_to_peak_m": tip["peak_to_peak_m"],
            "tip_x_min_m": tip["min_m"],
            "tip_x_max_m": tip["max_m"],
            "final_disk_positions_m": self.disk_positions_m[-1],
            "steady_state_disk_positions_m": self.steady_state_disk_positions_m(),
            "steady_state_rule": "mean over the last half of the record",
            "wall_time_s": self.wall_time_s,
            "post_time_s": self.post_time_s,
            "real_time_factor": self.real_time_factor,
            "nfev": self.nfev,
            "njev": self.njev,
            "nlu": self.nlu,
            "steps": self.steps,
            "dofs": self.states,
            "planar": self.planar,
            "energy_j": {"initial": float(self.energy_j[0]), "final": float(self.energy_j[-1]),
                         "max_abs_balance_error": float(np.max(np.abs(self.energy_balance_j))),
                         "friction_work_final": float(self.friction_work_j[-1]),
                         "tension_work_final": float(self.tension_work_j[-1])},
        }
        if self.t.size >= 8:
            pk = self.fft_peak(fft_disk)
            out.update(fft_peak_hz=pk.frequency_hz, fft_bin_hz=pk.bin_hz, fft_uncertainty_hz=pk.uncertainty_hz,
                       fft_refined_hz=pk.refined_hz, fft_record_s=pk.record_s, fft_disk=fft_disk if fft_disk > 0
                       else self.disk_positions_m.shape[1])
        out.update(to_jsonable(self.details))
        return to_jsonable(out)

    # --- files -------------------------------------------------------------------------------
    def arrays(self) -> dict[str, np.ndarray]:
        return {
            "t_s": self.t, "q": self.q, "qdot": self.qdot, "disk_positions_m": self.disk_positions_m,
            "tip_path_m": self.tip_path_m, "kinetic_j": self.kinetic_j, "elastic_j": self.elastic_j,
            "gravity_j": self.gravity_j, "energy_j": self.energy_j, "friction_work_j": self.friction_work_j,
            "tension_work_j": self.tension_work_j,
        }

    def save_npz(self, path) -> None:
        """All arrays plus the JSON summary (key ``summary_json``)."""
        import json

        np.savez_compressed(path, **self.arrays(), summary_json=np.array(json.dumps(self.summary())))

    def save_csv(self, path) -> None:
        """One row per output time: t, beta/gamma per subsegment, rates, disk positions, energies."""
        S = self.q.shape[1]
        nd = self.disk_positions_m.shape[1]
        head = ["t_s"] + [f"beta_{m + 1}_per_m" for m in range(S)] + [f"gamma_{m + 1}_per_m" for m in range(S)]
        head += [f"beta_dot_{m + 1}_per_m_s" for m in range(S)] + [f"gamma_dot_{m + 1}_per_m_s" for m in range(S)]
        head += [f"disk{d + 1}_{c}_m" for d in range(nd) for c in "xyz"]
        head += ["kinetic_j", "elastic_j", "gravity_j", "energy_j", "friction_work_j", "tension_work_j"]
        cols = [self.t[:, None], self.q[..., 0], self.q[..., 1], self.qdot[..., 0], self.qdot[..., 1],
                self.disk_positions_m.reshape(self.t.size, -1), self.kinetic_j[:, None], self.elastic_j[:, None],
                self.gravity_j[:, None], self.energy_j[:, None], self.friction_work_j[:, None],
                self.tension_work_j[:, None]]
        data = np.hstack(cols)
        with open(path, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(head)
            for row in data:
                w.writerow([f"{v:.12g}" for v in row])

    def save(self, path) -> str:
        """Write NPZ or CSV by the file suffix; returns the format written."""
        s = str(path).lower()
        if s.endswith(".npz"):
            self.save_npz(path)
            return "npz"
        if s.endswith(".csv"):
            self.save_csv(path)
            return "csv"
        raise ValueError(f"output file must end in .npz or .csv, got {path!r}")


# --------------------------------------------------------------------------------------------
# simulate
# --------------------------------------------------------------------------------------------
def _cumtrapz(t, y):
    out = np.zeros_like(t)
    if t.size > 1:
        out[1:] = np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(t))
    return out


def simulate(design: RobotDesign, load: LoadCase | None = None, t_end_s: float = 2.56, *,
             tension: TensionInput | None = None, method: str = "Radau", rtol: float = 1e-3,
             atol: float | None = None, subsegments: int = 1, lumping: Lumping | None = None,
             friction: Friction | None = None, planar: bool | None = None,
             start: str | None = "straight", q0=None, qdot0=None, dt_out: float = 1e-3,
             jac: bool = True, max_step: float = np.inf, first_step: float | None = None,
             fast_planar: bool = True, energy: bool = True, rho_inf: float = 1.0,
             period_tol: float = 1e-3, newton_tol: float = 1e-8) -> DynamicResult:
    """Time response of the VP model (Secs. 6.1, 6.3) through :func:`scipy.integrate.solve_ivp`.

    Parameters
    ----------
    design, load
        The robot; the load gives gravity and, unless ``tension`` is given, the tensions of a
        step at t = 0 (the paper's case studies).
    t_end_s
        End time (s).
    tension
        A :class:`TensionInput` (step, ramp or sampled series); overrides the load's tensions.
    method
        A solve_ivp method (:data:`METHODS`); RK45 is the paper's ode45 analogue; "newmark" the
        fixed-step implicit trapezoidal Newmark (``rho_inf = 1``) or generalised-alpha
        (``rho_inf < 1``) solver of :mod:`vp_model.integrators`, step from ``period_tol``.
    rtol, atol
        Integrator tolerances (defaults 1e-3 and rtol * 1e-3 = 1e-6, as MATLAB's ode45);
        ``atol`` applies to curvatures (1/m) and curvature rates (1/(m s)).  Not used by
        "newmark" (fixed step).
    rho_inf, period_tol, newton_tol
        "newmark" only: spectral radius at infinite step (1: no numerical dissipation), the
        period error of the lowest linearised mode that sets the step (``first_step``
        overrides it), and the Newton tolerance (relative to the largest |q-ddot|).
    friction
        :class:`vp_model.contact.Friction` (mu, iteration count or tolerance, d_sat).
    planar
        Integrate only beta, beta-dot; None decides from the load (:func:`is_planar`).
    start
        ``"straight"`` (q = 0; exact here, no -0.001 1/m offset needed) or ``"equilibrium"``
        (the zero-actuation static equilibrium); ignored when ``q0`` is given.
    q0, qdot0
        Initial coordinates / rates (S, 2) (1/m, 1/(m s)).
    dt_out
        Output sample spacing (s); samples at k dt_out from the dense output.
    jac
        Pass the complex-step Jacobian to the implicit methods (else solve_ivp's finite
        differences).
    """
    t0 = time.perf_counter()
    if method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    if not (np.isfinite(t_end_s) and t_end_s > 0):
        raise ValueError(f"t_end_s must be > 0 (s), got {t_end_s!r}")
    if not (rtol > 0):
        raise ValueError(f"rtol must be > 0, got {rtol!r}")
    if atol is None:
        atol = rtol * 1e-3
    if not (np.all(np.asarray(atol) > 0)):
        raise ValueError(f"atol must be > 0, got {atol!r}")
    if not (dt_out > 0):
        raise ValueError(f"dt_out must be > 0 (s), got {dt_out!r}")
    if start is not None and start not in START_RULES:
        raise ValueError(f"start must be one of {START_RULES}, got {start!r}")
    from .statics import cached_model, solve_static

    load = load or LoadCase()
    lumping = lumping or Lumping()
    friction = friction or Friction()
    tension = tension or TensionInput.step(load.tensions_n)
    model = cached_model(design, subsegments, lumping)
    fr = model.frames
    S = fr.n_frames
    tfun, breaks, tmax = tension.compile(design)
    g = load.gravity_vector_m_s2
    if planar is None:
        planar = is_planar(fr, tmax, g)
    if q0 is not None:
        q_init = np.array(q0, dtype=float).reshape(S, 2)
        start_rule = "given"
    elif start == "equilibrium":
        st = solve_static(design, replace(load, tensions_n={}), subsegments=subsegments, lumping=lumping,
                          friction=friction, planar=planar)
        if not st.converged:
            raise RuntimeError(f"zero-actuation equilibrium for the initial state failed: {st.message}")
        q_init = np.stack([st.details["beta"], st.details["gamma"]], -1)
        start_rule = "equilibrium"
    else:
        q_init = np.zeros((S, 2))
        start_rule = "straight"
    qd_init = np.zeros((S, 2)) if qdot0 is None else np.array(qdot0, dtype=float).reshape(S, 2)
    if planar and (np.any(q_init[:, 1] != 0) or np.any(qd_init[:, 1] != 0)):
        raise ValueError("planar=True needs gamma = 0 and gamma-dot = 0 initially")
    sys_ = VPDynamics(model, tfun, g, friction, planar=planar, fast_planar=fast_planar)
    n = sys_.n
    X0 = np.concatenate([sys_.free(q_init), sys_.free(qd_init)])
    kw = dict(rtol=rtol, atol=atol, dense_output=True, max_step=max_step)
    if first_step is not None:
        kw["first_step"] = first_step
    if method in IMPLICIT and jac:
        kw["jac"] = sys_.jac
    solvers: list = []
    ivp_method = method
    if method == "newmark":
        ivp_method = GeneralizedAlpha
        kw.update(rho_inf=rho_inf, period_tol=period_tol, newton_tol=newton_tol, monitor=solvers)
    edges = [0.0] + [b for b in sorted(set(breaks)) if 0 < b < t_end_s] + [float(t_end_s)]
    t_out = np.arange(0.0, t_end_s + 0.5 * dt_out, dt_out)
    t_out = t_out[t_out <= t_end_s + 1e-12 * t_end_s]
    if t_out[-1] < t_end_s * (1 - 1e-12):
        t_out = np.append(t_out, t_end_s)
    Y = np.empty((t_out.size, 2 * n))
    nfev = njev = nlu = steps = 0
    success, message = True, ""
    X = X0
    for a, b in zip(edges[:-1], edges[1:]):
        last = b == edges[-1]
        sel = (t_out >= a) & ((t_out <= b) if last else (t_out < b))
        if method == "newmark":
            # the fixed-step driver: same steps as solve_ivp(method=GeneralizedAlpha), less overhead
            opts = {k: v for k, v in kw.items() if k != "dense_output"}
            Ysel, sv, ts, ys = integrate_fixed(sys_.rhs, (a, b), X, t_out[sel], **opts)
            Y[sel] = Ysel
            nfev += sv.nfev
            njev += sv.njev
            nlu += sv.nlu
            steps += ts.size - 1
            message = "fixed-step generalised-alpha: reached the end of the span"
            X = ys[-1]
            continue
        sol = solve_ivp(sys_.rhs, (a, b), X, method=ivp_method, **kw)
        nfev += sol.nfev
        njev += sol.njev
        nlu += sol.nlu
        steps += sol.t.size - 1
        if sol.sol is not None and sel.any():
            Y[sel] = sol.sol(np.clip(t_out[sel], a, sol.t[-1])).T
        message = sol.message
        if not sol.success:
            success = False
            keep = t_out <= sol.t[-1]
            t_out, Y = t_out[keep], Y[keep]
            break
        X = sol.y[:, -1]
    wall = time.perf_counter() - t0
    # --- output ------------------------------------------------------------------------------
    tp = time.perf_counter()
    x, xd = Y[:, :n], Y[:, n:]
    q, qd = sys_.full_q(x), sys_.full_q(xd)
    kin = model.kinematics(q)
    disks = kin.p[:, fr.disk_frames, :]
    N = t_out.size
    if energy:
        kinetic = sys_.kinetic_energy(x, xd)
        elastic = elastic_energy(fr, q)
        grav = gravity_energy(fr, kin.p, g)
        Pf = np.zeros(N)
        Tk = np.array([tfun(tk) for tk in t_out])
        Pt = np.sum(sys_.base_sliding_rates(xd) * Tk, -1)
        # friction power: batched over samples sharing the same tensions (one call for steps)
        if friction.mu > 0 and np.any(tmax):
            groups: dict = {}
            for k in range(N):
                groups.setdefault(Tk[k].tobytes(), []).append(k)
            for key, idx in groups.items():
                idx = np.array(idx)
                Tv = Tk[idx[0]]
                if not np.any(Tv):
                    continue
                keep_t = sys_.tension
                sys_.tension = lambda t, Tv=Tv: Tv
                try:
                    Pf[idx] = sys_.friction_power(0.0, x[idx], xd[idx])
                finally:
                    sys_.tension = keep_t
        Wf, Wt = _cumtrapz(t_out, Pf), _cumtrapz(t_out, Pt)
    else:
        kinetic = elastic = grav = Wf = Wt = np.full(N, np.nan)
    post = time.perf_counter() - tp
    details = {
        "start": start_rule,
        "tension_input": tension.describe(),
        "gravity_m_s2": load.gravity_m_s2,
        "friction": {"mu": friction.mu, "iterations": friction.iterations, "tol": friction.tol,
                     "d_sat_m_s": friction.d_sat_m_s},
        "jacobian": ("complex step" if jac else "finite differences (solve_ivp)" if method != "newmark"
                     else "forward differences (integrator)") if method in IMPLICIT else "none",
        "subsegments": subsegments,
        "lumping": lumping.describe(),
        "rhs_lanes": sys_.stats["rhs_lanes"],
        "energy_quadrature": "trapezoid on the output samples",
        "dt_out_s": dt_out,
    }
    if solvers:
        info = dict(solvers[0].info)
        info["segments"] = [{"t0_s": float(sv.t_start), "step_s": sv.info["step_s"], "steps": sv.nsteps_planned}
                            for sv in solvers]
        info["newton_iterations"] = int(sum(sv.newton_iterations for sv in solvers))
        info["jacobian_refreshes"] = int(sum(sv.jac_refreshes for sv in solvers))
        info["step_halvings"] = int(sum(sv.halvings for sv in solvers))
        details["integrator"] = info
    return DynamicResult(success=success, message=message, method=method, t=t_out, q=q, qdot=qd,
                         disk_positions_m=disks, kinetic_j=kinetic, elastic_j=elastic, gravity_j=grav,
                         friction_work_j=Wf, tension_work_j=Wt, nfev=nfev, njev=njev, nlu=nlu, steps=steps,
                         states=2 * n, wall_time_s=wall, post_time_s=post, rtol=rtol,
                         atol=float(np.max(atol)), planar=bool(planar), details=details)
