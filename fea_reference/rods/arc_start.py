"""A constant-curvature start for spatial solves pulled in several planes (no turned start).

Between two disks where the same rods pass, the pulled rods' tensions load the section with the
bending moment (disk frame) M = sum_r T_r (-h_y, h_x, 0) = -sum_r T_r h_r x z (h_r the hole,
the rod force -T_r along the tangent at its end disk, small-deflection lever), which the core and
the rods passing carry together with one curvature u = M / (EI_core + sum EI_rod) (the
piecewise-constant-curvature model of continuum robots; gravity and the core's compression
left out).  So, span by span from the clamp, R_{k+1} = R_k exp(L_k [u_k]x) and
p_{k+1} = p_k + R_k int_0^L exp(s [u_k]x) e3 ds, and the shooting unknowns
(:mod:`.unknowns`) follow:

* core: p, psi = log R, n = -(sum of the passing tensions) d3 at mid-span (the rods' pull on
  the disks above), m = EI_core R u;
* each rod: its hole point p + R h, the disk's rotation (the rod frame parallel to the disk's,
  both without twist), n = T d3 at mid-span (constant along a span without weight), m =
  EI_rod R u; the guide's (n_x, n_y, m_x, m_y) likewise at the plate;
* span lengths L (1 - h . (u x z)) (a fibre at h from the neutral core), the hole forces the
  jump of T d3 between the spans' mid-points in the rod's (d1, d2), tied couples 0.

The spatial Newton on the full equations then starts from there instead of the straight guess:
a better start only (``RodsOptions.planar_start``), the same equilibrium to round-off
(``tests/test_rods_spatial_fast.py``).  :func:`planar_arc` is the same in the x-z plane (theta
the tangent angle, kappa = sum T h_x / EI): the start of the planar solve that makes the turned
start of :mod:`.rotated_start`, of the planar solve of an in-plane spatial load
(:mod:`.planar_start`) and of the planar path (:func:`planar_path_start`, :data:`PLANAR_PATH_ARC`),
each with chord steps (measured on the prototype: 1-2 Jacobians instead of 5-8, about 1.6 x
faster; the same equilibrium to round-off, ``tests/test_rods_fast.py``).
"""

from __future__ import annotations

import numpy as np

__all__ = ["ARC_START", "PLANAR_PATH_ARC", "arc_start", "planar_arc", "planar_path_start"]

#: [True]: out-of-plane loads without a turned start begin at the constant-curvature arcs, and
#: the planar solve of the turned start too; [False]: at the straight guess, as before
#: (:func:`.flow_jacobian.issue26_fast_path`)
ARC_START = [True]
#: ``reuse`` of those planar solves (None: plain Newton; measured: chord steps at the same
#: contraction as the spatial ones, :data:`.newton.CHORD_CONTRACTION`, are faster there too)
PLANAR_CHORD = [0.3]
#: [True]: the planar path and the planar solve of in-plane spatial loads (:mod:`.planar_start`)
#: start at the planar arcs with those chord steps too (with :data:`ARC_START`); [False]: from
#: the straight guess with plain Newton, as before
PLANAR_PATH_ARC = [True]


def planar_path_start(prob, o) -> np.ndarray | None:
    """The planar arcs (:func:`planar_arc`) as the start of a planar-path solve ``prob``, or None
    where they do not apply (switched off, options, nothing pulled)."""
    on = ARC_START[0] and PLANAR_PATH_ARC[0] and o.fast and o.planar_start and o.method == "shooting"
    if not on or not prob.planar or not np.any(prob.lay.tension):
        return None
    return planar_arc(prob)


def planar_start_solve(pp, o):
    """continuation's tuple for the planar solve ``pp`` that makes the turned start: from the
    planar arcs (:func:`planar_arc`) with :data:`ARC_START`, else from the straight guess."""
    from .solve import continuation, initial_guess

    if ARC_START[0]:
        return continuation(pp, planar_arc(pp), o, reuse=PLANAR_CHORD[0])
    return continuation(pp, initial_guess(pp), o)


def _hat(u):
    return np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])


def _arc(u, L):
    """(exp(L [u]x), int_0^L exp(s [u]x) ds e3) for a constant curvature u (1/m) over L (m)."""
    k = float(np.linalg.norm(u))
    U = _hat(u)
    th = k * L
    if th < 1e-8:
        return np.eye(3) + L * U, np.array([0.0, 0.0, L]) + 0.5 * L * L * U[:, 2]
    a, b = np.sin(th) / k, (1 - np.cos(th)) / k**2
    E = np.eye(3) + a * U + b * (U @ U)
    c = (th - np.sin(th)) / k**3
    chord = (L * np.eye(3) + b * U + c * (U @ U))[:, 2]
    return E, chord


def arc_start(prob, o) -> np.ndarray | None:
    """The spatial unknowns (n,) at the constant-curvature arcs (the module text), or None where
    it does not apply (options, a planar problem, no tension)."""
    from scipy.spatial.transform import Rotation

    if not (ARC_START[0] and o.fast and o.planar_start and o.method == "shooting") or prob.planar:
        return None
    lay, unk = prob.lay, prob.unk
    T = np.asarray(lay.tension, dtype=float)
    if not np.any(T):
        return None
    nd, nr, n = lay.n_disks, lay.n_rods, unk.n
    h = np.asarray(lay.hole_local_m, dtype=float)
    x = np.zeros(n + 1)
    R, p = np.eye(3), np.zeros(3)
    frames, d3mid, curv = [], [], []
    for k in range(nd):  # span k: disk k (0: the plate) to disk k + 1
        passing = lay.term >= k + 1
        M = np.sum(T[passing, None] * np.stack([-h[passing, 1], h[passing, 0], np.zeros(passing.sum())], axis=1), 0)
        u = M / (lay.core_ei + float(np.sum(lay.rod_ei[passing])))
        E, chord = _arc(u, float(lay.spans_m[k]))
        Eh, _ = _arc(u, 0.5 * float(lay.spans_m[k]))
        frames.append((R, p))
        d3mid.append(R @ Eh[:, 2])
        curv.append(u)
        R, p = R @ E, p + R @ chord
    for k in range(nd):
        Rk, pk = frames[k]
        u, t = curv[k], d3mid[k]
        passing = lay.term >= k + 1
        n_core = -float(np.sum(T[passing])) * t
        m_core = lay.core_ei * (Rk @ u)
        if k == 0:
            x[unk.core0] = np.concatenate([n_core, m_core])
        else:
            psi = Rotation.from_matrix(Rk).as_rotvec()
            x[unk.core_state[k]] = np.concatenate([pk, psi, n_core, m_core])
        for r in range(nr):
            if not passing[r]:
                continue
            n_rod, m_rod = T[r] * t, lay.rod_ei[r] * (Rk @ u)
            if k == 0:
                x[unk.base[r]] = [n_rod[0], n_rod[1], m_rod[0], m_rod[1]]
            else:
                x[unk.rod_state[r, k]] = np.concatenate([pk + Rk @ h[r], psi, n_rod, m_rod])
            x[unk.ell[r, k]] = lay.spans_m[k] * (1.0 - h[r] @ np.cross(u, [0.0, 0.0, 1.0]))
            if k + 1 < lay.term[r]:  # a hole of disk k + 1: the jump of T d3 there
                F = T[r] * (t - d3mid[k + 1])
                R1 = frames[k + 1][0]
                x[unk.force[r, k]] = [F @ R1[:, 0], F @ R1[:, 1]]
    return x[:n]


def planar_arc(prob) -> np.ndarray:
    """The planar unknowns (n,) of a :class:`.shooting_planar.PlanarShooting` problem at the
    constant-curvature arcs (the module text, in the x-z plane: merged rods with their counts
    in T and EI); the straight guess where nothing is pulled."""
    from .solve import initial_guess

    lay, unk = prob.lay, prob.unk
    T = np.asarray(lay.tension, dtype=float)
    if not np.any(T):
        return initial_guess(prob)
    nd, nr, n = lay.n_disks, lay.n_rods, unk.n
    hx = np.asarray(lay.hole_local_m, dtype=float)[:, 0]
    x = np.zeros(n + 1)
    th, px, pz = 0.0, 0.0, 0.0
    spans = []
    for k in range(nd):
        passing = lay.term >= k + 1
        kap = float(np.sum(T[passing] * hx[passing])) / (lay.core_ei + float(np.sum(lay.rod_ei[passing])))
        L = float(lay.spans_m[k])
        spans.append((px, pz, th, kap, th + 0.5 * kap * L))
        t1 = th + kap * L
        if abs(kap * L) < 1e-8:
            px, pz = px + L * np.sin(th + 0.5 * kap * L), pz + L * np.cos(th + 0.5 * kap * L)
        else:
            px, pz = px + (np.cos(th) - np.cos(t1)) / kap, pz + (np.sin(t1) - np.sin(th)) / kap
        th = t1
    for k in range(nd):
        px, pz, th, kap, tm = spans[k]
        passing = lay.term >= k + 1
        Ttot = float(np.sum(T[passing]))
        if k == 0:
            x[unk.core0] = [-Ttot * np.sin(tm), -Ttot * np.cos(tm), lay.core_ei * kap]
        else:
            x[unk.core_state[k]] = [px, pz, th, -Ttot * np.sin(tm), -Ttot * np.cos(tm), lay.core_ei * kap]
        for r in range(nr):
            if not passing[r]:
                continue
            nxr, nzr, mr = T[r] * np.sin(tm), T[r] * np.cos(tm), lay.rod_ei[r] * kap
            if k == 0:
                x[unk.base[r]] = [nxr, mr]
            else:
                x[unk.rod_state[r, k]] = [px + hx[r] * np.cos(th), pz - hx[r] * np.sin(th), th, nxr, nzr, mr]
            x[unk.ell[r, k]] = lay.spans_m[k] * (1.0 - hx[r] * kap)
            if k + 1 < lay.term[r]:  # a hole of disk k + 1: the jump of T d3, along d1 there
                t2, th1 = spans[k + 1][4], spans[k + 1][2]
                Fx, Fz = T[r] * (np.sin(tm) - np.sin(t2)), T[r] * (np.cos(tm) - np.cos(t2))
                x[unk.force[r, k]] = Fx * np.cos(th1) - Fz * np.sin(th1)
    return x[:n]
