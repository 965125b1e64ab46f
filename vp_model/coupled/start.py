"""The coupled statics' start for the core: the continuum tendon estimate and its gravity moment.

:func:`tendon_start`: every arc a rod passes bends with k = sum_j T_j r_j / (E_c J_c + sum_j
E_r J_r) (r_j the hole's (x, y), m), exact for tied holes without gravity.  :func:`gravity_start`
adds the weight of the lumped frames: each arc's curvature takes the moment (N m) about its
midpoint of the weights beyond it, at the shape of the tendon estimate, over the same stiffness
(N m^2): beta += M_y / EJ, gamma -= M_x / EJ in the arc's start frame (the tendons' moment
-T r x e_z gives the first formula's k the same way).  It is the first-order term of the
generalised gravity forces of Eq. (2) (Omega ~ L R e_y, L R (-e_x) at the arc's midpoint), so
with tied holes Newton starts from about the residual of the estimate without gravity.  Measured
on the prototype (g 9.81 m/s^2, tied holes, medians of 40 solves interleaved): rod 1-1 30 N planar,
the start's scaled residual 1.74 -> 0.077, Newton 3 -> 2 iterations, 1.14 -> 0.99 ms; rod 2-1
10 N spatial 3 -> 2 iterations, 4.48 -> 3.37 ms; rod 2-2 30 N stays at 3 (its start residual
without gravity is 0.24 already).  The statics use it with tied holes only: with free holes the
rods' own shapes between the holes carry the start's residual (2.57 -> 2.24 on rod 1-1 30 N) and
no iteration was saved, so it only cost its ~30 us.  Units: SI.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from ..kinematics import _SERIES, _SERIES_LIMIT

__all__ = ["gravity_start", "tendon_start"]

#: the Taylor coefficients of S and A in w (vp_model.kinematics' series), highest power first
_SA_ROWS = tuple(tuple(float(v) for v in row) for row in _SERIES[::-1, 1:3])


def tendon_start(fr, tensions, planar: bool, tendon_tensions=None) -> np.ndarray:
    """The continuum tendon estimate (S, 2) (1/m): every arc a rod passes bends with
    k = sum_j T_j r_j / (E_c J_c + sum_j E_r J_r) (vector r_j = hole (x, y)), exact for tied holes
    without gravity; gravity by :func:`gravity_start`, friction left to Newton.  ``tendon_tensions``
    (K,) N: the design's tendons alike (r = their first eyelet; the continuum limit of
    :mod:`vp_model.tendons`)."""
    ej, present, ej_col = _tendon_layout(fr)
    q = ((present * np.asarray(tensions, dtype=float)[None, :]) @ fr.holes_m) / ej_col
    if tendon_tensions is not None and np.any(tendon_tensions):
        for T, route in zip(tendon_tensions, fr.design.tendon_routes):
            end = fr.disk_frames[route.termination_disk - 1]
            q[: end + 1] += T * np.asarray(route.entry_m[:2]) / ej[: end + 1, None]
    if planar:
        q[:, 1] = 0.0
    return q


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


def gravity_start(fr, q: np.ndarray, gravity, planar: bool) -> np.ndarray:
    """``q`` (S, 2) (1/m) with each arc's curvature changed by the moment of the frames' weights
    beyond it (m_k g at frame k, ``fr.mass_kg``) about the arc's midpoint at the shape ``q``,
    over E_c J_c + sum E_r J_r (the module text); ``gravity`` (3,) m/s^2.  Returns ``q`` itself
    when gravity is zero.  Planar systems (x-z plane) change beta alone."""
    g = np.asarray(gravity, dtype=float)
    if not g.any():
        return q
    ej = _tendon_layout(fr)[0].tolist()
    m = fr.mass_kg.tolist()
    gx, gy, gz = g.tolist()
    b = q[:, 0].tolist()
    p, Rs = _chain_lists(b, [0.0] * len(b) if planar else q[:, 1].tolist(), fr.lengths_m.tolist())
    out = q.copy()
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
        out[i, 0] += (r[1] * Mx + r[4] * My + r[7] * Mz) / ej[i]
        if not planar:
            out[i, 1] -= (r[0] * Mx + r[3] * My + r[6] * Mz) / ej[i]
    return out
