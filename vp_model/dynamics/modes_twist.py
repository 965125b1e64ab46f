"""The twist coordinate in the VP's modes: the rest state's twist, the disk rotations and labels.

With torsion (:attr:`vp_model.options.VPOptions.torsion`, spatial modes), the linearisation of
:mod:`vp_model.dynamics.modes` is in 3 S coordinates (beta, gamma, tau) per subsegment
(:mod:`vp_model.twist_kinematics`): M_wgt from the partial velocities of the twisting arcs with
the frames' polar inertia I_zz, K = -dV_wgt/dq by the complex step, the core's twist stiffness
G J L included.

Rest state (:func:`settle`): the statics' bending curvatures and, where the statics reports it,
its twist (``details["twist_per_m"]``, (S,) rad/m), else zero twist; then Newton on the dynamic
model's own rest equation V_wgt(q, 0) = 0 (friction vanishes at rest, Eq. (45)) in the 3 S
coordinates with K from the complex step, to an equivalent curvature |Q_k| / (L_m E_c J_c)
(bending rows) or |Q_k| / (L_m G_c J_c) (twist rows) of :data:`REST_TOL` 1/m (or its round-off
floor).  About a pose in the x-z plane the twist rows vanish by symmetry and Newton takes no step.

Mode shapes (:func:`disk_rotations`): ``mode_shapes`` stay the disk displacements (n_modes,
n_disks, 3) per unit largest component; ``details["mode_rotations_rad"]`` (n_modes, n_disks, 3)
are the disk rotations (base frame) of the same modal vector and scaling, as the rods reference
reports them, and ``details["twist_shapes"]`` (n_modes, S) its twist rates tau (rad/m).  A mode
whose disks do not translate (a pure twist of a straight robot: its displacements vanish
exactly) is scaled to unit largest rotation component instead.  Labels then follow the one rule
of :func:`vp_model.results.label_mode` with the rotation about z weighted by the largest disk
radius (the rods reference's ``classification_radius_m``).
"""

from __future__ import annotations

import numpy as np

from ..results import ConvergenceError, normalise_shape

__all__ = ["REST_TOL", "REST_ITERATIONS", "twist_of", "settle", "disk_rotations", "classification_radius"]

#: Newton tolerance of the rest state in the 3 S coordinates: equivalent curvature (1/m), the
#: statics' default (:attr:`vp_model.options.VPOptions.tol`).
REST_TOL = 1e-9
#: A round-off floor up to this times :data:`REST_TOL` is accepted (said in the message).
FLOOR_FACTOR = 100.0
#: Newton iterations of the rest state at most.
REST_ITERATIONS = 12
#: Displacements below this share of radius x rotation: a mode without translation (pure twist).
_PURE_TWIST = 1e-9


def twist_of(static_result, S: int) -> tuple[np.ndarray, str]:
    """(tau (S,) rad/m, where it came from) of a static result: ``details["twist_per_m"]`` or zeros."""
    tw = (getattr(static_result, "details", None) or {}).get("twist_per_m")
    if tw is None:
        return np.zeros(S), "zero (the statics reports no twist)"
    return np.asarray(tw, dtype=float).reshape(S), "the statics' twist_per_m"


def rest_state(static_result, S: int, torsion: bool) -> tuple[np.ndarray, str]:
    """(q_eq (S, 2) or with the twist (S, 3), message) of a converged static result: its
    curvatures, and with ``torsion`` its twist (:func:`twist_of`)."""
    q_eq = np.array(static_result.curvatures_per_m, dtype=float)
    msg = static_result.message
    if torsion:
        tau, src = twist_of(static_result, S)
        q_eq = np.concatenate([q_eq[:, :2], tau[:, None]], -1)
        msg += f"; twist: {src}"
    return q_eq, msg


def _scale(frames) -> np.ndarray:
    """Per coordinate (beta, gamma, tau) of each subsegment: L E_c J_c, L E_c J_c, L G_c J_c (N m^2)."""
    L = frames.lengths_m
    return np.stack([L * frames.core_ej, L * frames.core_ej, L * frames.core_gj], -1).ravel()


def settle(sysd, x0: np.ndarray, matrices) -> tuple:
    """Newton on V_wgt(x, 0) = 0 from ``x0`` (3 S,): (x, (K, C, M) at x, message).

    ``matrices(x)`` -> (K, C, M) of the linearisation at x (K = -dV/dx).  Converged at
    :data:`REST_TOL`, or at a round-off floor up to :data:`FLOOR_FACTOR` times it (a Newton step
    that no longer halves the residual: the coupled contact's inner rod solve has its own
    tolerance); else :class:`ConvergenceError` (iterations, residual)."""
    scale = _scale(sysd.frames)
    x = np.array(x0, dtype=float)
    n = x.size
    x_old, res_old, mats = x, np.inf, None
    for it in range(REST_ITERATIONS + 1):
        V = np.real(sysd.forcing(x, np.zeros(n)))
        res = float(np.max(np.abs(V) / scale))
        floor = res <= FLOOR_FACTOR * REST_TOL and res > 0.5 * res_old
        if res <= REST_TOL or floor:
            keep = floor and res_old <= res  # the previous point was better: keep it (and its matrices)
            x, res = (x_old, res_old) if keep else (x, res)
            what = "round-off floor" if floor else "converged"
            text = f"rest state with twist: {it} Newton iteration(s) in 3 S, {what}, residual {res:.2e} 1/m"
            return x, (mats if keep else matrices(x)), text
        if it == REST_ITERATIONS:
            break
        mats = matrices(x)
        x_old, res_old = x, res
        x = x + np.linalg.solve(mats[0], V)  # K dx = V  (V(x + dx) = V - K dx = 0)
    raise ConvergenceError(
        f"rest state with twist (3 S coordinates): no convergence in {REST_ITERATIONS} Newton iterations, "
        f"residual {res:.3e} 1/m",
        REST_ITERATIONS,
        res,
    )


def classification_radius(design) -> float:
    """The largest disk radius (m) (core radius where a segment has no disk): the rods reference's rule."""
    return max((seg.disk.radius_m if seg.disk is not None else seg.core.diameter_m / 2) for seg in design.segments)


def disk_rotations(V_disks, W_disks, phi, radius_m: float, S: int):
    """(shapes (k, n_disks, 3), rotations (k, n_disks, 3) rad, twist (k, S) rad/m) of the modal
    vectors ``phi`` (3 S, k), scaled as the module text says."""
    k = phi.shape[1]
    disp = np.einsum("dcn,nm->mdc", V_disks, phi)
    rot = np.einsum("dcn,nm->mdc", W_disks, phi)
    tw = phi.reshape(S, 3, k)[:, 2, :].T.copy()
    shapes = np.empty_like(disp)
    rots = np.empty_like(rot)
    for m in range(k):
        big = float(np.max(np.abs(disp[m]), initial=0.0))
        big_r = float(np.max(np.abs(rot[m]), initial=0.0))
        if big > _PURE_TWIST * radius_m * big_r:
            ref = disp[m].ravel()[np.argmax(np.abs(disp[m]))]
            shapes[m] = normalise_shape(disp[m], by="component")
        else:  # no translation: a pure twist, per unit largest rotation
            ref = rot[m].ravel()[np.argmax(np.abs(rot[m]))] if big_r > 0 else 1.0
            shapes[m] = disp[m] / ref
        rots[m] = rot[m] / ref
        tw[m] = tw[m] / ref
    return shapes, rots, tw
