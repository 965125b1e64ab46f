"""Rod-disk contact and friction forces, Eqs. (31)-(41), (45)-(50).

For each tensioned rod j the contact magnitudes f_{c,j} at the disks it passes follow from
the rod's static equilibrium (Eqs. (32)-(34), with friction (47)-(48)).  For fixed friction
signs these residuals are *linear* in the magnitudes::

    [f_eq; m_eq] = A f + b,   A[:, c] = [f_hat_c ; p_rod,c x f_hat_c]   (Eq. (59))

so the paper's nonlinear least squares is a linear least-squares problem.  ``method="direct"``
solves it in closed form (minimum norm where the rod has more contacts than equations,
ordinary least squares where it has fewer), batched over complex-step lanes;
``method="iterative"`` keeps the paper's route: :func:`scipy.optimize.least_squares` from
zero with the analytic Jacobian of Eq. (59).

Friction iteration (Secs. 4.4, 4.5, 6.2): starting from a constant axial force
(T_end = T_base, no friction), alternate contact solve and friction update
f_fr,c = -mu |f_c| sigma_c z_c (force on the disk; sigma = sgn of the sliding displacement
in statics, Eq. (46), or sat(d-dot/d_sat) in dynamics, Eq. (45)) and
T_end = T_base - mu sum |f_c| sigma_c (Eq. (41)), a fixed number of times (6 in the paper) or
to a tolerance.  Contact normals are magnitudes of normal force: friction uses |f_c|.

One kernel: for fixed sliding directions the rod's least squares is linear in the friction
magnitudes, f = f_T + H f_fr (:func:`affine_contact_map`), so every pass of the iteration is
the affine fixed point f <- f_T + H (mu sigma |f|) (:func:`friction_fixed_point`).  The
statics (:func:`actuation_loads`) and the fast planar dynamics
(:mod:`vp_model.dynamics.planar`) both run it; only the assembly of A, c_n, c_c differs
(spatial here, closed-form planar there).  The paper's iterative route runs the same
fixed point with a least-squares solve per pass.

Recorded contact force vectors (:attr:`RodContact.forces_on_rod_n`) are the forces the disks
exert on the rod, in the base frame: -(f_c f_hat_c - f_fr,c z_c) at each contact disk, and
T_end z_n at the end disk (the end disk's reaction, pulling the rod towards the tip).

Moments: contact forces act in the disk plane through the hole; the paper drops their
torsional moment (Eqs. (38)-(39)), keeps the end moment r x F_end and the friction moment
r x f_fr (Eq. (50)).  We do the same.

This module assembles the rod's equilibrium (contact directions Eq. (35), rod points Eq. (37),
A, c_n, c_c of Eqs. (47)-(48), (59)) and the wrenches (Eqs. (31), (49)-(50)) in
:func:`actuation_loads`; the least squares are :mod:`vp_model.contact_least_squares`
(:func:`ls_operator`, :func:`affine_contact_map`, the iterative route), the friction law and
the iteration :mod:`vp_model.friction_law` (:class:`Friction`, :func:`sat`,
:func:`friction_fixed_point`).  All of those names are importable from here as before.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .contact_least_squares import _iterative_solve, affine_contact_map, ls_operator
from .contact_least_squares import _min_norm_solve as _min_norm_solve
from .friction_law import Friction, friction_fixed_point, sat
from .friction_law import _cabs as _cabs
from .kinematics import ChainKinematics
from .loads import sliding_displacements
from .lumping import Frames

__all__ = [
    "Friction",
    "RodContact",
    "ContactSolution",
    "actuation_loads",
    "sat",
    "ls_operator",
    "affine_contact_map",
    "friction_fixed_point",
]

_PLANAR_ROWS = np.array([0, 2, 4])  # f_x, f_z, m_y (Sec. 6.1)
_KMIN = 1e-9  # 1/m: below it the bending plane of a subsegment is undefined
_REG_FLOOR = 1e-12  # contact_regularization 0 means this: exact to round-off, never singular
_ls_operator = ls_operator  # the former private name


def cross(a, b):
    """a x b over the last axis (faster than np.cross for small stacked arrays; complex-safe)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], -1)


@dataclass(frozen=True, eq=False)
class RodContact:
    """Contact solution for one rod (real part of lane 0 when batched)."""

    name: str
    #: 1-based disk numbers of the contacts.
    disks: np.ndarray
    #: Contact magnitudes f_C (N) at those disks.
    magnitudes_n: np.ndarray
    #: Friction force magnitudes mu |f_C| sigma (N), positive opposing a rod drawn to the base.
    friction_n: np.ndarray
    T_base_n: float
    T_end_n: float
    #: Rod-equilibrium least-squares residual |[f_eq; m_eq]| after the final solve (N, N m mixed).
    equilibrium_residual: float
    #: Contact magnitudes after each iteration (n_iter, n_contacts) (N).
    history_n: np.ndarray
    iterations: int
    converged: bool
    #: Force of each contact disk on the rod, then of the end disk (n_contacts + 1, 3) (N, base
    #: frame): -(f_c f_hat_c - f_fr,c z_c) at the contacts, T_end z_n at the end disk.
    forces_on_rod_n: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    #: 1-based number of the rod's end disk.
    end_disk: int = 0


@dataclass(frozen=True, eq=False)
class ContactSolution:
    rods: tuple[RodContact, ...] = ()

    @property
    def converged(self) -> bool:
        return all(r.converged for r in self.rods)

    def to_dict(self) -> dict:
        return {
            r.name: {
                "disks": r.disks.tolist(),
                "contact_forces_n": r.magnitudes_n.tolist(),
                "friction_forces_n": r.friction_n.tolist(),
                "T_base_n": r.T_base_n,
                "T_end_n": r.T_end_n,
                "iterations": r.iterations,
                "equilibrium_residual": r.equilibrium_residual,
                "history_n": r.history_n.tolist(),
            }
            for r in self.rods
        }


def _contact_directions(kin: ChainKinematics, q, contact: np.ndarray, planar: bool):
    """f_hat at contact frames c: R_c [c_phi, s_phi, 0] of subsegment c+1 (Eq. (35))."""
    Rc = kin.R[..., contact, :, :]
    if planar:
        d = np.zeros(q.shape[:-2] + (contact.size, 3), dtype=Rc.dtype)
        d[..., 0] = 1.0
    else:
        nxt = q[..., contact + 1, :2]  # (beta, gamma): a twist does not turn the bending plane
        k2 = np.sum(nxt * nxt, axis=-1)
        ok = np.real(k2) > _KMIN**2
        k = np.sqrt(np.where(ok, k2, 1.0))
        c = np.where(ok, nxt[..., 0] / k, 1.0)
        s = np.where(ok, nxt[..., 1] / k, 0.0)
        d = np.stack([c, s, np.zeros_like(c)], -1)
    return np.einsum("...cij,...cj->...ci", Rc, d)


def actuation_loads(
    frames: Frames,
    kin: ChainKinematics,
    q,
    tensions: np.ndarray,
    friction: Friction,
    *,
    planar: bool,
    qdot=None,
    method: str = "direct",
    contacts: bool = True,
    record: bool = False,
):
    """Actuation wrenches on the frames (Eqs. (31), (38)-(41), (49)-(50)).

    ``q`` (..., S, 2), or (..., S, 3) with the core's twist (its curvatures (beta, gamma) give
    the contact directions and the sliding; ``kin`` the chain of the same q); ``tensions`` (R,)
    base tensions (N); ``qdot`` given -> dynamic friction
    with sat(d-dot/d_sat), else the static sign rule.  ``contacts=False`` applies only the end
    forces with T_end = T_base (the first step of the paper's two-step statics, Sec. 6.1).
    Returns (F, M, ContactSolution or None): F, M (..., S, 3) in N and N m.

    Of ``kin`` only the frame positions ``kin.p`` and orientations ``kin.R`` are read, so any
    object carrying those two arrays (e.g. a planar chain's) may be passed.
    """
    batch = q.shape[:-2]
    S = frames.n_frames
    dtype = np.result_type(q, float) if qdot is None else np.result_type(q, qdot, float)
    F = np.zeros(batch + (S, 3), dtype=dtype)
    M = np.zeros(batch + (S, 3), dtype=dtype)
    rods_out = []
    rows = _PLANAR_ROWS if planar else slice(None)
    z0 = np.array([0.0, 0.0, 1.0])
    for j in np.flatnonzero(tensions):
        T = float(tensions[j])
        n = int(frames.rod_end_frames[j])
        r_loc = np.array([frames.holes_m[j, 0], frames.holes_m[j, 1], 0.0])
        zn = kin.R[..., n, :, 2]
        r_n = np.einsum("...ij,j->...i", kin.R[..., n, :, :], r_loc)
        p_rod_n = kin.p[..., n, :] + r_n - r_loc
        contact = frames.contact_frames(j)
        if not contacts or contact.size == 0:
            Fend = -T * zn
            F[..., n, :] += Fend
            M[..., n, :] += cross(r_n, Fend)
            if record:
                lane = (0,) * len(batch)
                rods_out.append(
                    RodContact(
                        frames.design.rods[j].name,
                        np.array([], int),
                        np.array([]),
                        np.array([]),
                        T,
                        T,
                        0.0,
                        np.zeros((0, 0)),
                        0,
                        True,
                        forces_on_rod_n=-np.real(Fend[lane])[None, :],
                        end_disk=int(np.searchsorted(frames.disk_frames, n) + 1),
                    )
                )
            continue
        fhat = _contact_directions(kin, q, contact, planar)  # (..., nc, 3)
        Rc = kin.R[..., contact, :, :]
        zc = Rc[..., :, 2]
        r_c = np.einsum("...cij,j->...ci", Rc, r_loc)
        p_rod = kin.p[..., contact, :] + r_c - r_loc  # Eq. (37)
        A = np.concatenate([fhat, cross(p_rod, fhat)], axis=-1)  # (..., nc, 6), Eq. (59)
        A = np.swapaxes(A, -1, -2)[..., rows, :]  # (..., neq, nc)
        # the rhs b of Eqs. (47)-(48) is affine in (T_end, friction magnitudes):
        #   b = b_T0 - T_end c_n - sum_c ffr_c c_c   with c = [z; p_rod x z]
        c_n = np.concatenate([zn, cross(p_rod_n, zn)], axis=-1)[..., rows]  # (..., neq)
        c_c = np.concatenate([zc, cross(p_rod, zc)], axis=-1)[..., rows]  # (..., nc, neq)
        b_T0 = np.concatenate([T * z0, np.zeros(3)])[rows]
        if qdot is None:
            d = sliding_displacements(frames, q[..., :2], j, contact)
            sigma = sat(d, friction.static_sign_scale_m)
        else:
            dd = sliding_displacements(frames, qdot[..., :2], j, contact)
            sigma = sat(dd, friction.d_sat_m_s)
        musig = friction.mu * sigma
        reg = max(friction.contact_regularization, _REG_FLOOR)
        if method == "iterative":  # the paper's route: a least-squares solve per pass

            def step(ffr, A=A, b_T0=b_T0, c_n=c_n, c_c=c_c, T=T, reg=reg):
                T_end = T - np.sum(ffr, axis=-1)
                b = b_T0 - T_end[..., None] * c_n - np.einsum("...c,...ce->...e", ffr, c_c)
                return _iterative_solve(A, b, reg)

            f0 = _iterative_solve(A, b_T0 - T * c_n, reg)
        else:
            fT, H = affine_contact_map(ls_operator(A, reg), c_n, c_c, b_T0, T, friction=friction.mu > 0)

            def step(ffr, fT=fT, H=H):
                return fT + (H @ ffr[..., None])[..., 0]

            f0 = fT
        history = [] if record else None
        fmag, ffr, it, converged = friction_fixed_point(f0, step, musig, friction, history)
        if ffr is None:
            ffr = np.zeros_like(fmag)
        T_end = T - np.sum(ffr, axis=-1)
        fr_vec = -ffr[..., None] * zc
        Fc = fmag[..., None] * fhat + fr_vec
        F[..., contact, :] += Fc  # Eq. (49)
        M[..., contact, :] += cross(r_c, fr_vec)  # Eq. (50)
        Fend = -T_end[..., None] * zn  # Eq. (31)
        F[..., n, :] += Fend
        M[..., n, :] += cross(r_n, Fend)
        if record:
            lane = (0,) * len(batch)
            b = b_T0 - T_end[..., None] * c_n - np.einsum("...c,...ce->...e", ffr, c_c)
            resid = np.real((A @ fmag[..., None])[..., 0] + b)
            on_rod = np.concatenate([-np.real(Fc[lane]), -np.real(Fend[lane])[None, :]], axis=0)
            rods_out.append(
                RodContact(
                    name=frames.design.rods[j].name,
                    disks=np.searchsorted(frames.disk_frames, contact) + 1,
                    magnitudes_n=np.real(fmag[lane]).copy(),
                    friction_n=np.real(ffr[lane]).copy(),
                    T_base_n=T,
                    T_end_n=float(np.real(np.asarray(T_end)[lane])),
                    equilibrium_residual=float(np.linalg.norm(resid[lane])),
                    history_n=np.array([np.real(h[lane]) for h in history]),
                    iterations=it,
                    converged=bool(converged),
                    forces_on_rod_n=on_rod,
                    end_disk=int(np.searchsorted(frames.disk_frames, n) + 1),
                )
            )
    return F, M, (ContactSolution(tuple(rods_out)) if record else None)
