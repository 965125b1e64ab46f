"""The coupled statics' start for the core: the tendon estimate, its tied-holes equilibrium and gravity.

:func:`tendon_start`: every arc a rod passes bends with k = sum_j T_j r_j / (E_c J_c + sum_j E_r
J_r) (r_j the hole's (x, y), m), the continuum estimate (the start with free holes).
:func:`tied_start` (the start with tied holes) solves each arc's equilibrium with every rod
concentric with the core (:func:`vp_model.coupled.statics.concentric_rods`: curvature
k / (1 - k.r), span length L (1 - k.r)):

    G(k) = E_c J_c k + sum_r E_r J_r (k / (1 - k.r) + |k|^2 r / (2 (1 - k.r)^2)) = sum_j T_j r_j + M_g

(N m; G is the gradient over L of the arc's elastic energy E_c J_c |k|^2 L / 2 + sum_r E_r J_r
|k|^2 L / (2 (1 - k.r)), the tensions' work on the pull-ins L k.r gives sum T r), where M_g
(:func:`gravity_moments`) is the moment of the frames' weights beyond the arc about its midpoint,
in the arc's start frame, at the shape of the continuum estimate: the first-order term of the
generalised gravity forces of Eq. (2) (Omega ~ L R e_y, L R (-e_x) at the arc's midpoint; the
twist it drives is left to Newton).  Why it is nearly exact: with one core subsegment per spacing
and two rod arcs per span (the defaults) a tied rod's span has 3 unknowns (2 curvatures, a length)
and 3 constraints (the far hole's position and tangent in the plane), so the rods are concentric
with the core at equilibrium and the tied equilibrium is this equation with the exact generalised
gravity forces.  Without gravity it is the tied holes' equilibrium itself: measured, the start's
scaled residual 1e-7 - 1e-6 on the paper's cases (rod 1-1 30 N: 0.083 with the continuum
estimate), so Newton takes one iteration; with gravity the first-order moment leaves ~1e-2, from
where the second step is a chord step (:meth:`vp_model.kernels.coupled_fast.PlanarCoupledFast.newton`).

Measured on the prototype (g 9.81 m/s^2, tied holes, medians interleaved): rod 1-1 30 N planar,
the start's scaled residual 1.74 -> 0.0096, Newton 3 -> 2 iterations; rod 2-2 30 N 3 -> 2; rod 2-1
10 N spatial 3 -> 2 (its start's residual 1.8 -> 0.2, in the twist rows).  With free holes the rods'
own shapes between the holes carry the start's residual (2.57 -> 2.24 on rod 1-1 30 N with the
gravity moment) and no iteration was saved: free holes keep the continuum estimate.  Units: SI.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from ..kinematics import _SERIES, _SERIES_LIMIT

__all__ = ["arc_chain", "concentric_moments", "gravity_moments", "tendon_start", "tied_start"]

#: the Taylor coefficients of S and A in w (vp_model.kinematics' series), highest power first
_SA_ROWS = tuple(tuple(float(v) for v in row) for row in _SERIES[::-1, 1:3])
#: the fixed point of :func:`tied_start`: its iterations without gravity (rate ~ max |k.r|, 0.05-0.1
#: on the paper's cases; measured start residual after 0 / 1 / 2 / 3 iterations, rod 1-1 30 N:
#: 8.2e-2 / 5.5e-4 / 3.6e-6 / 2.4e-7, rod 2-2 30 N: 0.24 / 4.6e-3 / 8.8e-5 / 1.7e-6), and with
#: gravity, whose first-order moment leaves ~1e-2 planar (0.2-0.7 spatial, in the twist rows) that
#: one iteration already reaches (9.8e-3 / 9.1e-3 after one on those cases); the smallest 1 - k.r
#: it accepts (else the continuum estimate is kept)
TIED_ITERATIONS = 3
TIED_ITERATIONS_GRAVITY = 1
MIN_ONE_MINUS_KR = 0.2


def _tendon_rhs(fr, tensions, planar: bool, tendon_tensions=None) -> np.ndarray:
    """sum_j T_j r_j (S, 2) (N m) over the rods (and the design's tendons) each arc passes."""
    _, present, _ = _tendon_layout(fr)
    rhs = (present * np.asarray(tensions, dtype=float)[None, :]) @ fr.holes_m
    if tendon_tensions is not None and np.any(tendon_tensions):
        for T, route in zip(tendon_tensions, fr.design.tendon_routes):
            end = fr.disk_frames[route.termination_disk - 1]
            rhs[: end + 1] += T * np.asarray(route.entry_m[:2])
    if planar:
        rhs[:, 1] = 0.0
    return rhs


def tendon_start(fr, tensions, planar: bool, tendon_tensions=None) -> np.ndarray:
    """The continuum tendon estimate (S, 2) (1/m): every arc a rod passes bends with
    k = sum_j T_j r_j / (E_c J_c + sum_j E_r J_r) (vector r_j = hole (x, y)); gravity and friction
    left to Newton (:func:`tied_start` with tied holes).  ``tendon_tensions`` (K,) N: the design's
    tendons alike (r = their first eyelet; the continuum limit of :mod:`vp_model.tendons`)."""
    return _tendon_rhs(fr, tensions, planar, tendon_tensions) / _tendon_layout(fr)[2]


def tied_start(fr, tensions, gravity, planar: bool, tendon_tensions=None) -> np.ndarray:
    """The tied holes' start (S, 2) (1/m): G(k) = sum_j T_j r_j + M_g (module text) by the fixed
    point k <- (rhs - sum_r E_r J_r |k|^2 r / (2 (1 - k.r)^2)) / (E_c J_c + sum_r E_r J_r / (1 - k.r))
    from the continuum estimate, :data:`TIED_ITERATIONS` times (:data:`TIED_ITERATIONS_GRAVITY`
    with gravity); ``gravity`` (3,) m/s^2.  The
    continuum estimate (with M_g) if 1 - k.r falls below :data:`MIN_ONE_MINUS_KR` or the iterate is
    not finite (a start only: Newton decides)."""
    ej, _, ej_col = _tendon_layout(fr)
    rhs = _tendon_rhs(fr, tensions, planar, tendon_tensions)
    q0 = rhs / ej_col
    g = np.asarray(gravity, dtype=float)
    iterations = TIED_ITERATIONS
    if g.any():
        rhs = rhs + gravity_moments(fr, q0, g, planar)
        q0 = rhs / ej_col
        iterations = TIED_ITERATIONS_GRAVITY
    H = fr.holes_m[:, :1] if planar else fr.holes_m  # planar: the offsets in the plane
    nc = H.shape[1]
    r, k = rhs[:, :nc], q0[:, :nc]
    for _ in range(iterations):
        d = 1.0 - k @ H.T  # (S, R)
        if not d.min() >= MIN_ONE_MINUS_KR:
            return q0
        k2 = np.sum(k * k, axis=1)
        k = (r - (fr.rod_ej * (0.5 * k2[:, None]) / (d * d)) @ H) / (fr.core_ej + (fr.rod_ej / d).sum(1))[:, None]
    if not np.isfinite(k).all():
        return q0
    out = np.zeros_like(q0)
    out[:, :nc] = k
    return out


def concentric_moments(fr, q: np.ndarray, planar: bool) -> np.ndarray:
    """G(k) (S, 2) (N m) of the module text at curvatures ``q`` (S, 2) (1/m) (planar: the offsets
    in the plane, x, alone); :func:`tied_start` solves G(k) = rhs."""
    H = fr.holes_m[:, :1] if planar else fr.holes_m
    k = q[:, : H.shape[1]]
    d = 1.0 - k @ H.T
    k2 = np.sum(k * k, axis=1)
    G = np.zeros((q.shape[0], 2))
    G[:, : H.shape[1]] = (fr.core_ej + (fr.rod_ej / d).sum(1))[:, None] * k + (
        fr.rod_ej * (0.5 * k2[:, None]) / (d * d)
    ) @ H
    return G


@functools.lru_cache(maxsize=64)
def _tendon_layout(fr):
    """Per frames (identity-hashed, once): E_c J_c + sum E_r J_r (S,), the rods present in each
    arc (S, R) and the stiffness as a column (S, 1) (:func:`tendon_start`)."""
    ej = fr.core_ej + fr.rod_ej.sum(-1)
    present = np.arange(fr.n_frames)[:, None] <= fr.rod_end_frames[None, :]
    return ej, present, ej[:, None]


def _sa(w: float) -> tuple[float, float]:
    """S = sin t / t and A = (1 - cos t) / t^2 of w = t^2 (a real scalar): the Taylor rows of
    :mod:`vp_model.kinematics` (Horner) below its limit, the closed forms above."""
    if w < _SERIES_LIMIT:
        s_ = a_ = 0.0
        for cs, ca in _SA_ROWS:
            s_ = s_ * w + cs
            a_ = a_ * w + ca
        return s_, a_
    t = math.sqrt(w)
    return math.sin(t) / t, (1.0 - math.cos(t)) / w


def arc_chain(q: np.ndarray, lengths: np.ndarray):
    """Frame positions p (S + 1, 3) (m; p[0] the base) and start rotations Rs (S, 3, 3) of the
    arcs of curvatures ``q`` (S, 2) (1/m) on ``lengths`` (S,) (m): Eqs. (9)-(10),
    p_loc = [beta L^2 A, gamma L^2 A, L S], R_loc = exp([rho]x) = I + S [rho]x + A [rho]x^2 with
    rho = L (-gamma, beta, 0) (so [rho]x^2 = rho rho^T - |rho|^2 I); real q.  Scalar Python: S is
    a few tens of arcs, where numpy's per-call overhead dominates."""
    p, Rs = _chain_lists(q[:, 0].tolist(), q[:, 1].tolist(), np.asarray(lengths, dtype=float).tolist())
    return np.array(p), np.array(Rs).reshape(-1, 3, 3)


def _chain_lists(b, c, L):
    """:func:`arc_chain` on lists: (positions [S + 1] of (x, y, z), start rotations [S] of 9
    row-major entries)."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
    x = y = z = 0.0
    p = [(0.0, 0.0, 0.0)]
    Rs = []
    for bi, ci, Li in zip(b, c, L):
        Rs.append((r00, r01, r02, r10, r11, r12, r20, r21, r22))
        rx, ry = -Li * ci, Li * bi
        w = rx * rx + ry * ry
        Sf, A = _sa(w)
        lx, ly, lz = ry * Li * A, -rx * Li * A, Li * Sf
        x += r00 * lx + r01 * ly + r02 * lz
        y += r10 * lx + r11 * ly + r12 * lz
        z += r20 * lx + r21 * ly + r22 * lz
        p.append((x, y, z))
        axy = A * rx * ry  # R_loc = I + S [rho]x + A (rho rho^T - w I), rho_z = 0
        l00, l01, l02 = 1.0 - A * ry * ry, axy, Sf * ry
        l10, l11, l12 = axy, 1.0 - A * rx * rx, -Sf * rx
        l20, l21, l22 = -Sf * ry, Sf * rx, 1.0 - A * w
        r00, r01, r02 = (r00 * l00 + r01 * l10 + r02 * l20, r00 * l01 + r01 * l11 + r02 * l21,
                         r00 * l02 + r01 * l12 + r02 * l22)  # fmt: skip
        r10, r11, r12 = (r10 * l00 + r11 * l10 + r12 * l20, r10 * l01 + r11 * l11 + r12 * l21,
                         r10 * l02 + r11 * l12 + r12 * l22)  # fmt: skip
        r20, r21, r22 = (r20 * l00 + r21 * l10 + r22 * l20, r20 * l01 + r21 * l11 + r22 * l21,
                         r20 * l02 + r21 * l12 + r22 * l22)  # fmt: skip
    return p, Rs


def gravity_moments(fr, q: np.ndarray, gravity, planar: bool) -> np.ndarray:
    """M_g (S, 2) (N m): for each arc, (M_y, -M_x) of the moment of the frames' weights beyond it
    (m_k g at frame k, ``fr.mass_kg``) about its midpoint, in its start frame, at the shape ``q``
    (S, 2) (1/m); ``gravity`` (3,) m/s^2.  Divided by the arc's bending stiffness it is the
    curvature the weights add (the module text); planar: the first column alone."""
    g = np.asarray(gravity, dtype=float)
    m = fr.mass_kg.tolist()
    gx, gy, gz = g.tolist()
    b = q[:, 0].tolist()
    p, Rs = _chain_lists(b, [0.0] * len(b) if planar else q[:, 1].tolist(), fr.lengths_m.tolist())
    Ml = np.zeros((len(b), 2))
    sfx = sfy = sfz = smx = smy = smz = 0.0  # suffix sums of F_k and p_k x F_k
    for i in range(len(b) - 1, -1, -1):
        fx, fy, fz = m[i] * gx, m[i] * gy, m[i] * gz
        x, y, z = p[i + 1]
        sfx, sfy, sfz = sfx + fx, sfy + fy, sfz + fz
        smx, smy, smz = smx + y * fz - z * fy, smy + z * fx - x * fz, smz + x * fy - y * fx
        x0, y0, z0 = p[i]
        cx, cy, cz = 0.5 * (x + x0), 0.5 * (y + y0), 0.5 * (z + z0)  # the arc's midpoint (chord)
        Mx = smx - (cy * sfz - cz * sfy)  # sum_{k >= i} (p_k - c) x F_k
        My = smy - (cz * sfx - cx * sfz)
        Mz = smz - (cx * sfy - cy * sfx)
        r = Rs[i]  # R^T M: the moment in the arc's start frame
        Ml[i, 0] = r[1] * Mx + r[4] * My + r[7] * Mz
        if not planar:
            Ml[i, 1] = -(r[0] * Mx + r[3] * My + r[6] * Mz)
    return Ml
