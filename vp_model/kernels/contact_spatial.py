"""The spatial contact stage of the kernels: the paper's rod contact with both bending planes.

Compiled twin of :func:`vp_model.contact.actuation_loads` (``planar=False``, the direct
solver) for one rod and one state, shared by the static residual
(:mod:`vp_model.kernels.static_spatial`, static sign rule on the sliding displacements) and
the dynamics terms (:mod:`vp_model.kernels.spatial`, sat(d-dot / d_sat) on the sliding
rates); generic over float64 / complex128:

* :func:`contact_direction` -- f_hat_c = R_c [cos phi, sin phi, 0], phi the bending-plane
  angle of the next subsegment (Eq. (35); phi = 0 below the curvature floor :data:`KMIN`);
* :func:`end_geometry`, :func:`contact_rows` -- the rod's end tangent z_n and hole lever
  r_n, and the 6-row least-squares columns A[:, c] = [f_hat_c; p_rod,c x f_hat_c]
  (Eqs. (37), (59)), c_c = [z_c; p_rod,c x z_c], c_n = [z_n; p_rod,n x z_n];
* :func:`ls_operator` -- X of :func:`vp_model.contact.ls_operator` through the augmented
  system [[a I, A], [A^T, -(lambda / a) I]] (regularisation lambda = (reg |A|_F)^2), solved
  by :func:`vp_model.kernels.linalg.gauss_solve`;
* :func:`affine_map`, :func:`friction_matrix` -- f = f_T + H f_fr of
  :func:`vp_model.contact.affine_contact_map` (Eqs. (41), (47)-(48));
* :func:`sliding_sign` -- sat(d / scale) of the rod's sliding displacement (or rate) of
  Eq. (46) (:func:`vp_model.loads.sliding_displacements`, :func:`vp_model.contact.sat`);
* :func:`rod_loads` -- one rod: the above, the fixed-iteration friction rule of Sec. 6.2
  (:func:`vp_model.kernels.friction.friction_iterate`) and the wrenches of Eqs. (31), (49),
  (50) added to the frames.

Holes (x_j, y_j) in m, tensions in N, forces in N, moments in N m.
"""

from __future__ import annotations

import math

import numpy as np

from .friction import friction_iterate, sat_sign
from .jit import njit
from .linalg import gauss_solve

__all__ = [
    "KMIN",
    "contact_direction",
    "end_geometry",
    "contact_rows",
    "ls_operator",
    "affine_map",
    "friction_matrix",
    "sliding_sign",
    "rod_loads",
]

#: curvature (1/m) below which a subsegment's bending plane is taken as phi = 0 (as vp_model.contact)
KMIN = 1e-9


@njit(inline="always")
def contact_direction(Rf, c, bq, gq):
    """f_hat (3 scalars) at contact frame c: R_c [b / k, g / k, 0] of subsegment c + 1's
    curvatures (b, g) = (bq, gq), [1, 0, 0] when k <= KMIN (Eq. (35))."""
    zero = bq * 0.0
    k2 = bq * bq + gq * gq
    if k2.real > KMIN * KMIN:
        kk = np.sqrt(k2)
        cph = bq / kk
        sph = gq / kk
    else:
        cph = zero + 1.0
        sph = zero
    return (
        Rf[c, 0, 0] * cph + Rf[c, 0, 1] * sph,
        Rf[c, 1, 0] * cph + Rf[c, 1, 1] * sph,
        Rf[c, 2, 0] * cph + Rf[c, 2, 1] * sph,
    )


@njit(inline="always")
def end_geometry(Rf, en, hx, hy):
    """(z_n, r_n): the rod's end tangent z_n = R_n e_z and hole lever r_n = R_n [x_j, y_j, 0] (3-tuples)."""
    zn = (Rf[en, 0, 2], Rf[en, 1, 2], Rf[en, 2, 2])
    rn = (
        Rf[en, 0, 0] * hx + Rf[en, 0, 1] * hy,
        Rf[en, 1, 0] * hx + Rf[en, 1, 1] * hy,
        Rf[en, 2, 0] * hx + Rf[en, 2, 1] * hy,
    )
    return zn, rn


@njit
def end_row(p, en, hx, hy, zn, rn, cn):
    """c_n ``cn`` (6,) = [z_n; p_rod,n x z_n], p_rod,n = p_n + r_n - [x_j, y_j, 0] (Eq. (37))."""
    pn0 = p[en, 0] + rn[0] - hx
    pn1 = p[en, 1] + rn[1] - hy
    pn2 = p[en, 2] + rn[2]
    cn[0] = zn[0]
    cn[1] = zn[1]
    cn[2] = zn[2]
    cn[3] = pn1 * zn[2] - pn2 * zn[1]
    cn[4] = pn2 * zn[0] - pn0 * zn[2]
    cn[5] = pn0 * zn[1] - pn1 * zn[0]


@njit
def contact_rows(q, hx, hy, contact, p, Rf, Am, cc, rcv):
    """The least-squares columns of a rod's ``nc = Am.shape[1]`` contacts (frames ``contact[:nc]``).

    Fills A ``Am`` (6, nc) = [f_hat; p_rod x f_hat] (Eq. (59)), c_c ``cc`` (nc, 6) =
    [z_c; p_rod x z_c] and the hole levers r_c ``rcv`` (nc, 3); returns |Re A|_F^2.
    """
    nc = Am.shape[1]
    fro2 = 0.0
    for a in range(nc):
        c = contact[a]
        f0, f1_, f2_ = contact_direction(Rf, c, q[2 * (c + 1)], q[2 * (c + 1) + 1])
        r0 = Rf[c, 0, 0] * hx + Rf[c, 0, 1] * hy
        r1 = Rf[c, 1, 0] * hx + Rf[c, 1, 1] * hy
        r2 = Rf[c, 2, 0] * hx + Rf[c, 2, 1] * hy
        rcv[a, 0] = r0
        rcv[a, 1] = r1
        rcv[a, 2] = r2
        pr0 = p[c, 0] + r0 - hx
        pr1 = p[c, 1] + r1 - hy
        pr2 = p[c, 2] + r2
        Am[0, a] = f0
        Am[1, a] = f1_
        Am[2, a] = f2_
        Am[3, a] = pr1 * f2_ - pr2 * f1_
        Am[4, a] = pr2 * f0 - pr0 * f2_
        Am[5, a] = pr0 * f1_ - pr1 * f0
        z0 = Rf[c, 0, 2]
        z1 = Rf[c, 1, 2]
        z2 = Rf[c, 2, 2]
        cc[a, 0] = z0
        cc[a, 1] = z1
        cc[a, 2] = z2
        cc[a, 3] = pr1 * z2 - pr2 * z1
        cc[a, 4] = pr2 * z0 - pr0 * z2
        cc[a, 5] = pr0 * z1 - pr1 * z0
        for e in range(6):
            fro2 += Am[e, a].real ** 2
    return fro2


@njit
def ls_operator(Am, fro2, reg):
    """(ok, Bm): rows 6: of Bm (6 + nc, 6) hold X of :func:`vp_model.contact.ls_operator`.

    The augmented system [[a I_6, A], [A^T, -(lambda / a) I_nc]] [R; X] = [I_6; 0], a =
    |A|_F / sqrt(6 nc), lambda = (reg |A|_F)^2 (``fro2`` = |Re A|_F^2), so that f = -X b
    minimises |A f + b|^2 + lambda |f|^2.  ``ok`` False on a zero pivot.
    """
    nc = Am.shape[1]
    dt = Am.dtype
    zero = Am[0, 0] * 0.0
    fro = math.sqrt(fro2)
    aa = fro / math.sqrt(6.0 * nc)
    dd = -((reg * fro) ** 2) / aa
    nK = 6 + nc
    K = np.zeros((nK, nK), dtype=dt)
    Bm = np.zeros((nK, 6), dtype=dt)
    for r in range(6):
        K[r, r] = zero + aa
        Bm[r, r] = zero + 1.0
        for a in range(nc):
            K[r, 6 + a] = Am[r, a]
            K[6 + a, r] = Am[r, a]
    for a in range(nc):
        K[6 + a, 6 + a] = zero + dd
    return gauss_solve(K, Bm), Bm


@njit
def affine_map(Bm, cn, Tj, fT, gn):
    """f_T = X (T c_n - b_T0) ``fT`` (nc,) and X c_n ``gn`` (nc,) (b_T0 = [0, 0, T, 0, 0, 0]; X = Bm[6:])."""
    nc = fT.shape[0]
    zero = Bm[0, 0] * 0.0
    for a in range(nc):
        s = zero
        t = zero
        for e in range(6):
            s = s + Bm[6 + a, e] * (Tj * cn[e])
            t = t + Bm[6 + a, e] * cn[e]
        s = s - Bm[6 + a, 2] * Tj
        fT[a] = s
        gn[a] = t


@njit
def friction_matrix(Bm, cc, gn):
    """H (nc, nc) = X c_c^T - (X c_n) 1^T of :func:`vp_model.contact.affine_contact_map`."""
    nc = gn.shape[0]
    zero = Bm[0, 0] * 0.0
    H = np.empty((nc, nc), dtype=Bm.dtype)
    for a in range(nc):
        for b_ in range(nc):
            s = zero
            for e in range(6):
                s = s + Bm[6 + a, e] * cc[b_, e]
            H[a, b_] = s - gn[a]
    return H


@njit(inline="always")
def sliding_sign(qs, L, cf, en, hx, hy, scale):
    """sat(d / scale) (sgn for scale 0) of d = sum_{m=cf+1}^{en} L_m (x_j qs_m,0 + y_j qs_m,1), Eq. (46).

    ``qs`` = q.ravel() gives the sliding displacement (m, static rule), q-dot.ravel() the
    sliding rate (m/s, dynamic rule with scale d_sat)."""
    d = qs[0] * 0.0
    for m in range(cf + 1, en + 1):
        d = d + L[m] * (qs[2 * m] * hx + qs[2 * m + 1] * hy)
    return sat_sign(d, scale)


@njit
def _contact_wrenches(contact, f, ffr, Am, rcv, Rf, Tend, F, Mt):
    """Add f_c f_hat_c - f_fr,c z_c (Eq. (49)) and r_c x (-f_fr,c z_c) (Eq. (50)) to the frames;
    returns T_end = T - sum_c f_fr,c (Eq. (41))."""
    for a in range(f.shape[0]):
        c = contact[a]
        z0 = Rf[c, 0, 2]
        z1 = Rf[c, 1, 2]
        z2 = Rf[c, 2, 2]
        v0 = -ffr[a] * z0
        v1 = -ffr[a] * z1
        v2 = -ffr[a] * z2
        F[c, 0] += f[a] * Am[0, a] + v0
        F[c, 1] += f[a] * Am[1, a] + v1
        F[c, 2] += f[a] * Am[2, a] + v2
        Mt[c, 0] += rcv[a, 1] * v2 - rcv[a, 2] * v1
        Mt[c, 1] += rcv[a, 2] * v0 - rcv[a, 0] * v2
        Mt[c, 2] += rcv[a, 0] * v1 - rcv[a, 1] * v0
        Tend = Tend - ffr[a]
    return Tend


@njit
def _end_wrench(en, Tend, zn, rn, F, Mt):
    """Add the end force -T_end z_n and its moment r_n x (-T_end z_n) (Eq. (31)) to frame en."""
    e0 = -Tend * zn[0]
    e1 = -Tend * zn[1]
    e2 = -Tend * zn[2]
    F[en, 0] += e0
    F[en, 1] += e1
    F[en, 2] += e2
    Mt[en, 0] += rn[1] * e2 - rn[2] * e1
    Mt[en, 1] += rn[2] * e0 - rn[0] * e2
    Mt[en, 2] += rn[0] * e1 - rn[1] * e0


@njit
def rod_loads(Tj, hx, hy, en, contact, nc, q, qs, scale, L, p, Rf, mu, n_iter, reg, F, Mt, hist):
    """One tensioned rod's wrenches added to ``F``, ``Mt`` (S, 3) (:func:`vp_model.contact.actuation_loads`).

    Base tension ``Tj`` (N), hole (``hx``, ``hy``) (m), end frame ``en``, contact frames
    ``contact[:nc]`` (``nc = 0``: end force only, T_end = T); ``q`` the coordinates
    (q.ravel(), 1/m), ``qs`` and ``scale`` the sign rule's argument and scale
    (:func:`sliding_sign`); friction coefficient ``mu``, ``n_iter`` contact/friction
    evaluations, regularisation ``reg``.  ``hist`` (n_iter, nc) receives the magnitudes after
    every evaluation when it has rows.

    Returns (ok, T_end, evaluations, f, f_fr, A, c_c, c_n, z_n (3-tuple)): ``ok`` False
    (nothing added) if the least squares met a zero pivot; the rest for the static record.
    """
    dt = F.dtype
    zero = q[0] * 0.0
    zn, rn = end_geometry(Rf, en, hx, hy)
    Tend = zero + Tj
    f = np.empty(nc, dtype=dt)
    ffr = np.zeros(nc, dtype=dt)
    Am = np.empty((6, nc), dtype=dt)
    cc = np.empty((nc, 6), dtype=dt)
    cn = np.empty(6, dtype=dt)
    n_done = 1
    if nc > 0:
        end_row(p, en, hx, hy, zn, rn, cn)
        rcv = np.empty((nc, 3), dtype=dt)
        fro2 = contact_rows(q, hx, hy, contact, p, Rf, Am, cc, rcv)
        ok, Bm = ls_operator(Am, fro2, reg)
        if not ok:
            return False, Tend, n_done, f, ffr, Am, cc, cn, zn
        gn = np.empty(nc, dtype=dt)
        affine_map(Bm, cn, Tj, f, gn)
        if hist.shape[0] > 0:
            for a in range(nc):
                hist[0, a] = f[a].real
        if mu > 0:
            fT = f.copy()
            H = friction_matrix(Bm, cc, gn)
            musig = np.empty(nc, dtype=dt)
            for a in range(nc):
                musig[a] = mu * sliding_sign(qs, L, contact[a], en, hx, hy, scale)
            n_done = max(1, friction_iterate(fT, H, musig, n_iter, f, ffr, hist))
        Tend = _contact_wrenches(contact, f, ffr, Am, rcv, Rf, Tend, F, Mt)
    _end_wrench(en, Tend, zn, rn, F, Mt)
    return True, Tend, n_done, f, ffr, Am, cc, cn, zn
