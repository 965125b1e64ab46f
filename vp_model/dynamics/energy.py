"""Energy bookkeeping of :func:`vp_model.dynamics.simulation.simulate` (Secs. 4.5, 5).

At every point of an evaluation grid (the output samples, and for the Newmark steps the
scheme's own step points): the kinetic energy, the elastic and gravitational energy of the
model that was integrated, and the cumulative works of the rod tensions and of friction.  The
balance E(t) - E(0) - W_tension(t) + W_friction(t) is zero for an exact solution of a model
whose forces derive from a potential.  SI units: J, W, s, N, m.

Which elastic energy and which sliding (the bookkeeping of each contact model):

* the paper's contact (:class:`~vp_model.dynamics.system.VPDynamics`): the lumped elastic
  energy of Eqs. (23)-(29) (:func:`vp_model.loads.elastic_energy`) and the base sliding
  d_base,j = sum_m L_m (q_m . r_j) of Eq. (46), linear in q;
* the coupled contact (:class:`~vp_model.coupled.dynamics.CoupledDynamics`): the core's own
  bending energy sum_m L_m E_c J_c |q_m|^2 / 2 plus every rod's own, sum E_r J_r k^2 h / 2 over
  its arcs, and the rods' own base sliding sum_k (L_k - l_k) from their span lengths, all from
  the massless rods solved at the point (:class:`~vp_model.coupled.condensed_rods.CondensedRods`);
  the condensed rod force on the core is minus the gradient of that energy plus T d_base (the
  rods' equilibrium is a stationary point of it), so the balance closes to the integrator's
  error.  (The lumped energy and the concentric sliding of the paper's formulas are not this
  model's: they missed ~10 % of the tension work on rod 1-1 10 N.)

With torsion (:mod:`vp_model.twist_kinematics`) both include the core's twist energy
sum_m L_m G_c J_c tau_m^2 / 2 (the rods carry no torque; the twist slides no rod, Eq. (46)).

The tension work is the Stieltjes trapezoid W_{k+1} = W_k + (T_k + T_{k+1})/2 . (d_{k+1} - d_k)
with T_k, T_{k+1} the tensions on the interval (left and right limits at a jump): exact for the
constant tensions of a step whatever d does between the points; at a tension jump the grid
carries the state twice, before and after (:func:`grid_tensions`).  The trapezoidal Newmark
rule integrates d exactly as the trapezoid of its rate at its step points, so the work at the
step points is the scheme's own.  The friction work is the trapezoid of the dissipated power
int sum_c f_fr,c d-dot_c dt (Eqs. (45)-(46)) on the grid (second order in its spacing).

Tendons and tip loads (:mod:`vp_model.tendons`) add their work to the tension work: a tendon's
tension on its drawn-in length -L(q) (the same Stieltjes trapezoid; exact for a constant tension,
whose frictionless force is -T dL/dq), the tip force's F . (p_tip(t) - p_tip(0)) and the tip
moment's trapezoid of M . omega_tip (:func:`external_work`); the grids' tension columns are the
rods', then the tendons' (:func:`vp_model.tendon_loads.with_tendon_tensions`).

:func:`balance_relative` is the balance relative to the largest tension work (or, unactuated,
to the largest kinetic energy): the number every :class:`~vp_model.dynamics.result.DynamicResult`
reports.
"""

from __future__ import annotations

import numpy as np

from ..kinematics import frame_positions_planar
from ..loads import elastic_energy, gravity_energy

#: ``details["energy_quadrature"]`` of a run: how the works are integrated.
ENERGY_QUADRATURE = (
    "tension work: Stieltjes trapezoid (T_k + T_k+1)/2 . (d_k+1 - d_k) on the output samples and both "
    "sides of every tension jump (exact for constant tensions); friction work: trapezoid of its power"
)
#: ``details["elastic_energy"]``: whose elastic energy ``elastic_j`` is, per contact model.
ELASTIC_ENERGY = {
    "paper": "the lumped rods and core of Eqs. (23)-(29); tension work on the base sliding of Eq. (46)",
    "coupled": "the core's own bending energy plus every rod's own (the rods solved at each sample); "
    "tension work on the rods' own base sliding sum (L_k - l_k)",
}

__all__ = [
    "cumtrapz",
    "energies",
    "grid_tensions",
    "balance_relative",
    "is_coupled",
    "output_grid",
    "step_grid",
    "ENERGY_QUADRATURE",
    "ELASTIC_ENERGY",
    "energy_control_skip",
    "refined_step_factor",
    "external_work",
]


def cumtrapz(t, y):
    """Cumulative trapezoid integral of ``y`` over ``t`` (0 at t[0])."""
    out = np.zeros_like(t)
    if t.size > 1:
        out[1:] = np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(t))
    return out


def grid_tensions(tfun, t, left) -> np.ndarray:
    """Tensions (N, R) N at the grid points ``t``: T(t) (right-continuous, as the tension inputs),
    or the left limit T(t-) where ``left`` is true (the copy of a state just before a jump)."""
    t = np.asarray(t, dtype=float)
    left = np.broadcast_to(np.asarray(left, dtype=bool), t.shape)
    return np.array([tfun(float(np.nextafter(tk, -np.inf)) if lk else float(tk)) for tk, lk in zip(t, left)])


def is_coupled(system) -> bool:
    """Does ``system`` carry the coupled contact's condensed rods?"""
    return getattr(system, "rods", None) is not None and hasattr(system, "rod_tension")


def _core_stiffness(sysm) -> np.ndarray:
    """The core's own stiffness per coordinate (S, 2) L E_c J_c, or (S, 3) with the twist's L G_c J_c
    (N m^2): its elastic energy is 1/2 sum k q^2."""
    k = getattr(sysm, "core_stiff_q", None)
    if k is None:
        k = np.stack([sysm.core_stiff] * 2, -1)
    return k[:, : (3 if getattr(sysm, "torsion", False) else 2)]


def _coupled_terms(system, x, xd, T, t=None):
    """The coupled rods at every point (times ``t`` (N,) s, or None): (elastic energy (N,) J of
    the core and the rods, base sliding (N, B) m and tensions (N, B) N of the rods' backbones, dissipated friction power
    (N,) W, as :meth:`~vp_model.coupled.dynamics.CoupledDynamics.friction_power`, from the same
    solve)."""
    rods = system.rods
    s = rods.sysm
    fric = getattr(system, "hole_friction", None) is not None
    N = x.shape[0]
    k = _core_stiffness(s)  # (S, 2 or 3): the core's own, with its twist
    if s.R == 0:  # no rods: the core's own bending (and twist) energy only
        q = system.full_q(x)
        U = 0.5 * np.sum(k[None] * q[..., : k.shape[-1]] ** 2, axis=(-2, -1))
        return U, np.zeros((N, 0)), np.zeros((N, 0)), np.zeros(N)
    U = np.empty(N)
    d = np.empty((N, s.R))
    Tb = np.empty((N, s.R))
    P = np.zeros(N)
    L = s.spacings[: s.e_max]
    present = s.len_idx >= 0
    path = getattr(rods, "path", None) if t is not None else None  # the monolithic run's steps
    for i in range(N):
        rods._cache.clear()  # a memo hit would leave rods.x at another state
        X0 = path.start(t[i]) if path is not None else None
        if X0 is not None:  # start at the run's own rods (vp_model.coupled.joint_path): a few chord
            X0[s.core_rows] = x[i]  # iterations instead of the predictor's from the last sample
            rods.x, rods._q = X0, np.array(x[i], dtype=float)
        rods(x[i], T[i], xd[i] if fric else None)
        q, beta, gamma, ell, _, _ = s.unpack(rods.x[None, :])
        h = ell[0][:, s.arc_span] / s.m  # (B, A): arcs beyond a rod's end have zero curvature
        U[i] = 0.5 * float(np.sum(s.rod_ei[:, None] * (beta[0] ** 2 + gamma[0] ** 2) * h))
        U[i] += 0.5 * float(np.sum(k * q[0][:, : k.shape[-1]] ** 2))
        d[i] = np.sum(np.where(present, L[None, :] - ell[0], 0.0), -1)
        Tb[i] = s.backbone_tensions(T[i])
        if fric and np.any(T[i]):
            phi, _ = rods.friction_forces(xd[i])
            P[i] = float(np.sum(phi * (rods._Dmat @ xd[i])))
    return U, d, Tb, P


def _friction_power(system, x, xd, T) -> np.ndarray:
    """Dissipated friction power (N,) W, batched over points that share their tensions."""
    keep_t, keep_r = system.tension, getattr(system, "rod_tension", None)
    P = np.zeros(x.shape[0])
    groups: dict = {}
    for k in range(x.shape[0]):
        groups.setdefault(T[k].tobytes(), []).append(k)
    for idx in groups.values():
        idx = np.array(idx)
        Tv = T[idx[0]]
        if not np.any(Tv):
            continue
        system.tension = lambda t, Tv=Tv: Tv
        if keep_r is not None:  # the coupled contact's rods carry the tensions
            system.rod_tension = system.tension
        try:
            P[idx] = system.friction_power(0.0, x[idx], xd[idx])
        finally:
            system.tension = keep_t
            if keep_r is not None:
                system.rod_tension = keep_r
    return P


def energies(system, model, t, x, xd, T, g, friction, planar: bool):
    """Kinetic, elastic, gravitational energy (J) and the friction and tension works (J) on a grid.

    ``system`` the dynamic system (:class:`~vp_model.dynamics.system.VPDynamics` or the coupled
    one), ``t`` (N,) s the grid (non-decreasing; a tension jump appears as two points at the same
    time), ``x``, ``xd`` (N, n) its free states and rates, ``T`` (N, R) N the tensions the system
    sees at each point (Eq. (51) order; :func:`grid_tensions`), ``g`` (3,) m/s^2, ``friction`` the
    contact/friction rule, ``planar`` whether the frames are planar.
    """
    fr = model.frames
    q = system.full_q(x)
    p = frame_positions_planar(q, fr.lengths_m) if planar else model.kinematics(q).p
    kinetic = system.kinetic_energy(x, xd)
    grav = gravity_energy(fr, p, g)
    T = np.asarray(T, dtype=float).reshape(t.size, -1)
    T, T_tendon = T[:, : fr.n_rods], T[:, fr.n_rods :]  # rods, then tendons (simulate's grid)
    Pf = np.zeros(t.size)
    if is_coupled(system):
        elastic, d, Tb, Pf = _coupled_terms(system, x, xd, T, t)
    else:
        elastic, d, Tb = elastic_energy(fr, q), system.base_sliding_rates(x), T  # d_base: linear in q
        if friction.mu > 0 and np.any(T):
            Pf = _friction_power(system, x, xd, T)
    Wt = np.zeros(t.size)
    if t.size > 1:
        Wt[1:] = np.cumsum(np.sum(0.5 * (Tb[1:] + Tb[:-1]) * np.diff(d, axis=0), -1))
    ext = getattr(system, "external", None)
    if ext is not None:
        Wt = Wt + external_work(system, model, t, x, xd, p, T_tendon, ext)
    return kinetic, elastic, grav, cumtrapz(np.asarray(t, dtype=float), Pf), Wt


def external_work(system, model, t, x, xd, p, T_tendon, ext) -> np.ndarray:
    """Cumulative work (N,) J of the tendons and the tip load (:mod:`vp_model.tendons`) on a grid:
    the tendons' Stieltjes trapezoid on their drawn-in length -L(q) (exact for a constant tension:
    the frictionless tendon's force is -T dL/dq), the tip force's F . (p_tip - p_tip(0)) (a dead
    load) and the tip moment's trapezoid of its power M . omega_tip."""
    W = np.zeros(t.size)
    if T_tendon.shape[1] and np.any(T_tendon):
        d = system.tendon_drawn_in(x)  # (N, K)
        if t.size > 1:
            W[1:] += np.cumsum(np.sum(0.5 * (T_tendon[1:] + T_tendon[:-1]) * np.diff(d, axis=0), -1))
    if np.any(ext.tip_force_n):
        W += (p[:, -1, :] - p[:1, -1, :]) @ ext.tip_force_n
    if np.any(ext.tip_moment_n_m):
        from ..kinematics import frame_velocities

        kin = model.kinematics(system.full_q(x))
        _, om = frame_velocities(kin, system.full_q(xd))
        W += cumtrapz(np.asarray(t, dtype=float), om[:, -1, :] @ ext.tip_moment_n_m)
    return W


def balance_relative(kinetic, elastic, grav, Wf, Wt) -> tuple[float, str, float]:
    """(max |E - E0 - W_t + W_f| / reference, reference name, reference (J)): the reference is the
    largest |tension work|, or without tension work the largest kinetic energy; NaN when both are
    zero (nothing moved) or an energy is not finite."""
    E = kinetic + elastic + grav
    b = E - E[0] - Wt + Wf
    wt = float(np.max(np.abs(Wt))) if Wt.size else 0.0
    ref, name = (wt, "tension work") if wt > 0 else (float(np.max(kinetic)) if kinetic.size else 0.0, "kinetic energy")
    err = float(np.max(np.abs(b))) if b.size else 0.0
    if not (np.isfinite(err) and np.isfinite(ref)) or ref <= 0:
        return float("nan"), name, ref
    return err / ref, name, ref


def output_grid(t_out, Y, break_states, tfun):
    """The output samples with every tension breakpoint inserted twice (the state just before the
    jump with the tension before it, and just after): (t (M,), X (M, 2 n), T (M, R), rows (N,) the
    positions of the output samples in the grid).  ``break_states``: [(t_b, X_b)] of the
    breakpoints reached."""
    pts = [(float(tk), 0, k) for k, tk in enumerate(t_out)]
    pts += [(float(tb), r, -1 - i) for i, (tb, _) in enumerate(break_states) for r in (-1, 1)]
    pts.sort(key=lambda p: (p[0], p[1]))
    t = np.array([p[0] for p in pts])
    X = np.array([Y[k] if k >= 0 else break_states[-1 - k][1] for _, _, k in pts]).reshape(len(pts), -1)
    T = grid_tensions(tfun, t, [r < 0 for _, r, _ in pts])
    rows = np.array([i for i, p in enumerate(pts) if p[2] >= 0], dtype=int)
    return t, X, T, rows


def step_grid(steps, tfun):
    """The fixed-step solvers' step points of every span [(t_steps, Y_steps)] in order: (t, X, T),
    the last point of a span with the tension just before its end (the span's own)."""
    t = np.concatenate([ts for ts, _ in steps])
    X = np.concatenate([ys for _, ys in steps])
    left = np.concatenate([np.arange(ts.size) == ts.size - 1 for ts, _ in steps])
    return t, X, grid_tensions(tfun, t, left)


def energy_control_skip(
    method, energy, first_step, energy_tol, contact, tmax, mu: float = 0.0, tendon_friction: bool = False
) -> str | None:
    """None if :func:`~vp_model.dynamics.simulation.simulate` refines the Newmark step until the
    energy balance closes (``energy_tol``), else why not (``details["energy_control"]["reason"]``).
    ``tendon_friction``: tensioned tendons with eyelet friction (``tendon_mu`` > 0)."""
    if method != "newmark":
        return f"{method} controls its error by rtol/atol, not by the energy balance"
    if not energy:
        return "energy=False: no energies computed"
    if energy_tol is None:
        return "energy_tol=None"
    if first_step is not None:
        return "first_step given: the step is the caller's"
    if contact == "paper" and np.any(tmax):
        return (
            "the paper's contact under tension is not derived from a potential (its linearised "
            "stiffness is asymmetric): its balance does not close as the step shrinks"
        )
    if tendon_friction:
        return (
            "tendon eyelet friction (tendon_mu > 0): the capstan law's dissipation is not in the energy balance "
            "(the tendon force has no potential), so the balance does not close"
        )
    if mu > 0:
        return (
            "friction (mu > 0): its work is a quadrature of a non-smooth power (the saturation band of "
            "Eq. (45)) on the samples, and refining costs up to 8x without closing it (rod 1-1 10 N, tied "
            "holes, mu 0.22: 13 % at the rule's step, 0.6 % at 1/16 of it)"
        )
    return None


def refined_step_factor(h_run: float, energy_tol: float, rel_steps: float, rule_step_s: float, min_factor: float):
    """The energy control's next step factor (times the period rule's step ``rule_step_s``, s):
    the balance at the step points ``rel_steps`` of a run at step ``h_run`` (s) scaled by
    (h / h_run)^2 to half ``energy_tol`` (the order is 1.5-2.2 here before the high modes are
    resolved), at most 0.9 h_run and at least ``min_factor``."""
    target = h_run * min(np.sqrt(0.5 * energy_tol / rel_steps), 0.9)
    return float(max(target / rule_step_s, min_factor))
