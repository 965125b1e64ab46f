"""The core's twist in the VP statics: coordinates, the numpy-path note and the result's entries.

With ``VPOptions.torsion`` on (the default for spatial solves, :meth:`VPOptions.torsion_for`)
both contact models (:mod:`vp_model.statics.solve`, :mod:`vp_model.coupled`) solve three
coordinates per subsegment, q_m = (beta_m, gamma_m, tau_m): the two curvatures of Eqs. (6)-(7)
(1/m) and the core's twist rate tau_m (rad/m) (:mod:`vp_model.twist_kinematics`), with the
twist's elastic force -G_c J_c L_m tau_m (:mod:`vp_model.loads`).  The solvers' flat layout is
coordinate k = 3 m + a.  Only the core twists: the rods carry no torsion coordinate (a round
rod in a round hole, pulled by an actuator that does not spin it, transmits no torque), so in
the paper's contact (Eqs. (31)-(50)) nothing but the tip and gravity loads act on the twist,
and in the coupled contact the rods resist it by bending: the disks' rotation about the axis
moves the holes tangentially and the rods' own arcs follow them.  The rods' sliding (Eq. (46))
and the paper's contact directions (Eq. (35)) read the curvatures (beta, gamma) only (the
twist changes a rod's length at second order, sqrt((1 - k delta)^2 + (tau r)^2), left out as
the paper leaves out every second-order term of Eq. (42)).

Residuals keep their unit: the twist rows of Q (N m^2 per rad/m) are scaled by the same
min_m(L_m E_c J_c) as the bending rows (G J and E J are of the same order, G J = E J / (1 + nu)
for a round wire).

The coupled contact's twist is compiled (:mod:`vp_model.kernels.coupled_spatial`, the arcs of
:mod:`vp_model.kernels.twist_arc`: residual, Jacobian and Newton step on the ``numba`` backend).
The paper contact's compiled kernels implement the torsion-free model only: its torsion solve
runs on the numpy path and ``result.backend["reason"]`` says so (:data:`NUMPY_NOTE`).
"""

from __future__ import annotations

import numpy as np

__all__ = ["NUMPY_NOTE", "coordinates", "twist_details", "twist_entries", "swing_twist_angle"]

#: Why a torsion solve of the paper contact runs on numpy (``result.backend["reason"]``).
NUMPY_NOTE = (
    "torsion (VPOptions.torsion: a twist rate per subsegment) runs on the numpy path: the paper contact's "
    "compiled kernels have no twist coordinate (torsion=False is the model they implement; the coupled "
    "contact's twist is compiled)"
)


def coordinates(q, S: int, nc: int) -> np.ndarray:
    """``q`` ((S, 2), (S, 3) or flat) as (S, nc): a missing twist is zero, a dropped one is cut."""
    q = np.asarray(q, dtype=float)
    have = q.size // S if S else nc
    if have not in (2, 3) or have * S != q.size:
        from ..results import InputError

        raise InputError(
            f"q0 must hold 2 (beta, gamma) or 3 (beta, gamma, tau) coordinates for each of the {S} subsegments "
            f"(1/m, 1/m, rad/m), got shape {q.shape}",
            field="q0",
        )
    q = q.reshape(S, have)
    out = np.zeros((S, nc))
    k = min(have, nc)
    out[:, :k] = q[:, :k]
    return out


def swing_twist_angle(R: np.ndarray) -> float:
    """The rotation (rad, in [-pi, pi]) of a frame ``R`` (3, 3) about its own z axis beyond the
    minimal rotation (the swing) taking the base axis e3 to it: R = R_swing(e3 -> R e3) Rz(psi).

    A geometric measure: a single torsion-free arc has psi = 0 exactly, but arcs bending in
    different planes rotate their end frame about its axis without any twist (a holonomy).
    2 atan2(q_z, q_w) of the unit quaternion of R (= 2 atan2(R_10 - R_01, 1 + tr R))."""
    R = np.asarray(R, dtype=float)
    c, s = 1.0 + R[0, 0] + R[1, 1] + R[2, 2], R[1, 0] - R[0, 1]  # 4 q_w^2, 4 q_w q_z
    if c <= 0.0 and s == 0.0:  # a half turn about a horizontal axis: no defined twist
        return 0.0
    return float(2.0 * np.arctan2(s, c))  # q_z / q_w = tan(psi / 2), c >= 0: psi in [-pi, pi]


def twist_details(q, lengths_m, R_tip, torsion: bool) -> dict:
    """``details`` entries of a static answer: ``torsion`` (bool), ``twist_per_m`` (S,) rad/m
    (zeros without torsion), ``tip_twist_rad`` = sum_m tau_m L_m (the core's integrated twist,
    exact: the angle its material frame turns about its own tangent, the tip frame's rotation
    about the axis for a straight core), ``tip_swing_twist_rad`` the tip frame's rotation about
    its own axis beyond the minimal rotation from the base (:func:`swing_twist_angle`, geometric:
    nonzero without twist when arcs bend in different planes)."""
    q = np.asarray(q, dtype=float)
    tau = q[:, 2].copy() if q.shape[-1] == 3 else np.zeros(q.shape[0])
    return {
        "torsion": bool(torsion),
        "twist_per_m": tau,
        "twist_unit": "rad/m (twist rate per subsegment)",
        "tip_twist_rad": float(np.sum(tau * np.asarray(lengths_m, dtype=float))),
        "tip_swing_twist_rad": swing_twist_angle(np.real(R_tip)),
    }


def twist_entries(q, lengths_m, swing_rad: float, torsion: bool) -> dict:
    """:func:`twist_details` with the tip's swing twist already known (``swing_rad``,
    :func:`swing_twist_angle` of the tip rotation): the same entries.  Without a twist column the
    integrated twist is 0.0 (the sum of zeros times the positive lengths) without computing it."""
    if q.shape[-1] == 3:
        tau = q[:, 2].copy()
        tip = float(np.sum(tau * np.asarray(lengths_m, dtype=float)))
    else:
        tau, tip = np.zeros(q.shape[0]), 0.0
    return {
        "torsion": bool(torsion),
        "twist_per_m": tau,
        "twist_unit": "rad/m (twist rate per subsegment)",
        "tip_twist_rad": tip,
        "tip_swing_twist_rad": swing_rad,
    }
