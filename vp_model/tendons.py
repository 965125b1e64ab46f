"""Tendons and tip loads in the VP model: their frame wrenches, mapped by Eq. (4).

A tendon (:class:`vp_model.design.Tendon`) is a string of tension T (N) that runs straight
between consecutive eyelets: from its base entry point X_0 = (x, y, 0) (base frame) to the
eyelet of disk 1, then from disk to disk up to its termination disk n, the eyelet of disk k at
X_k = p_k + R_k [x_k, y_k, 0] (the disk's frame origin p_k and orientation R_k, Eqs. (13)-(15)).
Segment s (s = 1 .. n) runs from X_{s-1} to X_s with unit vector u_s = (X_s - X_{s-1}) / l_s.

Frictionless, the force on disk k < n is T (u_{k+1} - u_k) (the unit vectors towards its two
neighbours along the tendon), on the termination disk -T u_n, and the moment about the disk
frame's origin (X_k - p_k) x F_k.  These are exactly the generalised forces of the tendon's
potential, Q = -T dL/dq with L(q) = sum_s l_s the path length from the entry point to the
termination eyelet (the virtual work of a constant-tension frictionless string;
:func:`tendon_lengths`, and the tests check the two routes agree).

Eyelet friction (``VPOptions.tendon_mu``, default 0), capstan-style: the tension drops by
exp(-mu theta_k) across eyelet k, theta_k the angle between the incoming and outgoing
directions u_k, u_{k+1}, so segment s carries T_s = T exp(-mu sum_{k<s} theta_k) and disk k
receives T_{k+1} u_{k+1} - T_k u_k.  The tendon is assumed to be *pulling* (drawn in towards the
base, friction opposing it: the tension falls from the base to the tip) in statics and in
dynamics alike; stick and reversal are not modelled.  T is the tension of the first free segment
(entry point to disk 1): the base entry eyelet's own friction is the actuator's.  theta is
smoothed below ~1e-8 rad (sqrt(|u x u'|^2 + d^2) - d) so that the law is analytic at a straight
tendon (complex-step Jacobians stay exact).  With friction the tendon force has no potential.

Tip loads: ``LoadCase.tip_force_n`` (N) at the last disk's centre (the last frame's origin) and
``LoadCase.tip_moment_n_m`` (N m) on the last disk, both in the base frame, constant (dead
loads): frame wrenches of the last frame.

Every term here is a frame wrench (F_i, M_i) in the base frame, inserted in Eq. (4) beside
gravity (Eq. (30)) and the rods' actuation (Eqs. (31)-(50)) by
:meth:`vp_model.model.VPModel.generalised_forces`; all functions take leading batch dimensions
and complex states (complex-step derivatives).  SI units throughout.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .results import InputError

__all__ = [
    "TendonLayout",
    "ExternalLoads",
    "tendon_layout",
    "eyelet_points",
    "tendon_lengths",
    "tendon_wrenches",
    "tendon_forces",
    "tendon_details",
    "continuum_start",
    "external_loads",
    "has_external",
    "check_tendon_mu",
    "THETA_SMOOTHING_RAD",
]

#: Wrap angles are smoothed below this (rad): theta = sqrt(|u x u'|^2 + d^2) - d (analytic at 0).
THETA_SMOOTHING_RAD = 1e-8


def check_tendon_mu(value) -> float:
    """``tendon_mu`` (eyelet friction coefficient, -): a finite number in [0, 2], else InputError."""
    ok = isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))
    v = float(value) if ok else float("nan")
    if not (ok and math.isfinite(v) and 0.0 <= v <= 2.0):
        raise InputError(
            f"tendon_mu (eyelet friction coefficient, capstan law) must be a number in [0, 2], got {value!r}",
            field="tendon_mu",
        )
    return v


@dataclass(frozen=True, eq=False)
class TendonLayout:
    """The design's tendons on one model's frames (:class:`vp_model.lumping.Frames`).

    Per tendon k (design order): ``frame_idx[k]`` (n_k,) the frame of each disk it passes
    (disks 1 .. its termination), ``eyelets_m[k]`` (n_k, 3) the eyelets in those disk frames
    (z = 0, m), ``entry_m`` (K, 3) the base entry points (m, base frame).
    """

    names: tuple[str, ...]
    frame_idx: tuple[np.ndarray, ...]
    eyelets_m: tuple[np.ndarray, ...]
    entry_m: np.ndarray
    n_frames: int
    #: every tendon's frames (N,) and eyelets (N, 3) one after the other, and where each starts (K,)
    cat_frames: np.ndarray = None
    cat_eyelets_m: np.ndarray = None
    starts: np.ndarray = None

    @property
    def n_tendons(self) -> int:
        return len(self.names)


_LAYOUTS: dict = {}


def tendon_layout(frames) -> TendonLayout:
    """The (cached) :class:`TendonLayout` of ``frames``."""
    hit = _LAYOUTS.get(id(frames))
    if hit is not None and hit[0] is frames:
        return hit[1]
    design = frames.design
    routes = design.tendon_routes
    idx, eye = [], []
    for r in routes:
        f = np.asarray(frames.disk_frames[: r.termination_disk], dtype=int)
        e = np.zeros((r.termination_disk, 3))
        e[:, :2] = np.asarray(r.eyelets_m, dtype=float)
        f.setflags(write=False)
        e.setflags(write=False)
        idx.append(f)
        eye.append(e)
    entry = np.array([r.entry_m for r in routes], dtype=float).reshape(len(routes), 3)
    cat_f = np.concatenate(idx) if idx else np.zeros(0, dtype=int)
    cat_e = np.concatenate(eye) if eye else np.zeros((0, 3))
    starts = np.cumsum([0] + [f.size for f in idx[:-1]]).astype(int) if idx else np.zeros(0, dtype=int)
    lay = TendonLayout(
        tuple(r.name for r in routes), tuple(idx), tuple(eye), entry, int(frames.n_frames), cat_f, cat_e, starts
    )
    if len(_LAYOUTS) > 64:
        _LAYOUTS.clear()
    _LAYOUTS[id(frames)] = (frames, lay)
    return lay


def eyelet_points(layout: TendonLayout, kin, k: int) -> np.ndarray:
    """X (..., n_k + 1, 3) m, base frame: tendon k's entry point, then its eyelets X_j =
    p_j + R_j e_j.  Of ``kin`` only ``p`` (..., S, 3) and ``R`` (..., S, 3, 3) are read."""
    f = layout.frame_idx[k]
    R = kin.R[..., f, :, :]
    X = kin.p[..., f, :] + np.einsum("...nij,nj->...ni", R, layout.eyelets_m[k])
    entry = np.broadcast_to(layout.entry_m[k], X.shape[:-2] + (1, 3)).astype(X.dtype)
    return np.concatenate([entry, X], axis=-2)


def _norm(v):
    """|v| over the last axis, analytic (complex-safe: sqrt of the sum of squares, no conjugate)."""
    return np.sqrt(np.sum(v * v, axis=-1))


def _all_segments(layout: TendonLayout, kin) -> tuple[np.ndarray, np.ndarray]:
    """(X (..., N, 3) every tendon's eyelets one after the other, d (..., N, 3) the segment into each
    from its predecessor: the entry point for a tendon's first) in one pass."""
    f = layout.cat_frames
    X = kin.p[..., f, :] + np.einsum("...nij,nj->...ni", kin.R[..., f, :, :], layout.cat_eyelets_m)
    prev = np.empty_like(X)
    prev[..., 1:, :] = X[..., :-1, :]
    prev[..., layout.starts, :] = layout.entry_m
    return X, X - prev


def tendon_lengths(layout: TendonLayout, kin) -> np.ndarray:
    """L (..., K) m: each tendon's path length from its entry point to its termination eyelet."""
    if not layout.n_tendons:
        return np.zeros(kin.p.shape[:-2] + (0,))
    _, d = _all_segments(layout, kin)
    return np.add.reduceat(_norm(d), layout.starts, axis=-1)


def _segment_tensions(u: np.ndarray, T: float, mu: float) -> np.ndarray:
    """T_s (..., n) N of the n segments with unit vectors ``u`` (..., n, 3): T at the base, falling
    by exp(-mu theta_k) across every eyelet k < n (capstan law, pulling assumed)."""
    n = u.shape[-2]
    shape = u.shape[:-1]
    if mu == 0.0 or n < 2:
        return np.full(shape, T, dtype=u.dtype)
    a, b = u[..., :-1, :], u[..., 1:, :]
    c = np.stack(
        [
            a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
            a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
            a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0],
        ],
        -1,
    )
    d = THETA_SMOOTHING_RAD
    sin_t = np.sqrt(np.sum(c * c, -1) + d * d) - d
    cos_t = np.sum(a * b, -1)
    theta = np.arctan2(sin_t, cos_t) if not np.iscomplexobj(u) else _atan2_complex(sin_t, cos_t)
    wrap = np.concatenate([np.zeros(shape[:-1] + (1,), dtype=u.dtype), np.cumsum(theta, -1)], -1)
    return T * np.exp(-mu * wrap)


def _atan2_complex(y, x):
    """atan2(y, x) continued analytically (x > 0 here: wrap angles below 90 degrees per eyelet;
    larger ones branch by the real parts)."""
    base = np.arctan2(np.real(y), np.real(x))
    # atan2 = base + atan((y r_x - x r_y) / (x r_x + y r_y)) with r the real point (exact analytic shift)
    rx, ry = np.real(x), np.real(y)
    return base + np.arctan((y * rx - x * ry) / (x * rx + y * ry))


def tendon_wrenches(layout: TendonLayout, kin, tensions, mu: float = 0.0, F=None, M=None):
    """(F, M) (..., S, 3): the tendons' forces (N) and moments (N m) on the frames, base frame.

    ``tensions`` (K,) N in the order of the design's tendons (zero: slack, skipped); ``mu`` the
    eyelet friction (capstan law, see the module text).  ``F``, ``M`` given: added to in place
    (and returned).  Of ``kin`` only ``p`` and ``R`` are read."""
    p = kin.p
    if F is None:
        dt = np.result_type(p.dtype, float)
        F = np.zeros(p.shape, dtype=dt)
        M = np.zeros(p.shape, dtype=dt)
    T = np.asarray(tensions, dtype=float)
    for k in np.flatnonzero(T):
        Fk, _, X = tendon_forces(layout, kin, k, float(T[k]), mu)
        f = layout.frame_idx[k]
        arm = X[..., 1:, :] - p[..., f, :]
        Mk = np.stack(
            [
                arm[..., 1] * Fk[..., 2] - arm[..., 2] * Fk[..., 1],
                arm[..., 2] * Fk[..., 0] - arm[..., 0] * Fk[..., 2],
                arm[..., 0] * Fk[..., 1] - arm[..., 1] * Fk[..., 0],
            ],
            -1,
        )
        F[..., f, :] += Fk  # one eyelet per disk: no repeated frames within a tendon
        M[..., f, :] += Mk
    return F, M


@dataclass(frozen=True, eq=False)
class ExternalLoads:
    """The loads a :class:`~vp_model.loadcase.BoundLoad` adds beyond rods and gravity.

    ``tendon_tensions`` (K,) N (design order), ``tip_force_n`` (3,) N and ``tip_moment_n_m``
    (3,) N m (base frame, on the last disk), ``tendon_mu`` the eyelet friction.
    """

    tendon_tensions: np.ndarray
    tip_force_n: np.ndarray
    tip_moment_n_m: np.ndarray
    tendon_mu: float = 0.0

    @property
    def has_tendons(self) -> bool:
        return bool(np.any(self.tendon_tensions))

    @property
    def has_tip(self) -> bool:
        return bool(np.any(self.tip_force_n) or np.any(self.tip_moment_n_m))

    @property
    def active(self) -> bool:
        return self.has_tendons or self.has_tip

    def wrenches(self, frames, kin, F=None, M=None, tendon_tensions=None):
        """(F, M) (..., S, 3) of the tendons and the tip load (added to ``F``, ``M`` if given)."""
        tt = self.tendon_tensions if tendon_tensions is None else tendon_tensions
        if F is None:
            dt = np.result_type(kin.p.dtype, float)
            F = np.zeros(kin.p.shape, dtype=dt)
            M = np.zeros(kin.p.shape, dtype=dt)
        if np.any(tt):
            tendon_wrenches(tendon_layout(frames), kin, tt, self.tendon_mu, F, M)
        if self.has_tip:
            F[..., -1, :] += self.tip_force_n
            M[..., -1, :] += self.tip_moment_n_m
        return F, M

    def scaled(self, factor: float) -> ExternalLoads:
        """Tendon tensions and tip load times ``factor`` (load continuation)."""
        f = float(factor)
        return ExternalLoads(self.tendon_tensions * f, self.tip_force_n * f, self.tip_moment_n_m * f, self.tendon_mu)

    def describe(self) -> dict:
        return {
            "tendon_tensions_n": self.tendon_tensions.tolist(),
            "tip_force_n": self.tip_force_n.tolist(),
            "tip_moment_n_m": self.tip_moment_n_m.tolist(),
            "tendon_mu": self.tendon_mu,
            "tendon_friction": "capstan exp(-mu theta) per eyelet, tendon pulling (drawn towards the base)",
        }


def has_external(load) -> bool:
    """Does the bound load carry tendon tension or a tip load? (cheap: read on every residual)"""
    case = load.case
    return bool(load.tendon_tensions.any()) or any(case.tip_force_n) or any(case.tip_moment_n_m)


def external_loads(load, tendon_mu: float = 0.0, tendon_tensions=None) -> ExternalLoads:
    """:class:`ExternalLoads` of a bound load (``tendon_tensions`` overrides the load's)."""
    tt = load.tendon_tensions if tendon_tensions is None else np.asarray(tendon_tensions, dtype=float)
    return ExternalLoads(tt, load.tip_force_n, load.tip_moment_n_m, float(tendon_mu))


def tendon_forces(layout: TendonLayout, kin, k: int, T: float, mu: float = 0.0):
    """(forces of tendon ``k`` on the disks it passes (..., n_k, 3) N base frame, its segment
    tensions (..., n_k) N, its points X (..., n_k + 1, 3) m) at tension ``T``: on disk j
    T_{j+1} u_{j+1} - T_j u_j, on the termination -T_n u_n (see the module text)."""
    X = eyelet_points(layout, kin, k)
    d = np.diff(X, axis=-2)  # segments s = 1..n
    u = d / _norm(d)[..., None]
    Ts = _segment_tensions(u, float(T), float(mu))
    Tu = Ts[..., None] * u
    Fk = -Tu.copy()
    Fk[..., :-1, :] += Tu[..., 1:, :]
    return Fk, Ts, X


_STRAIGHT: dict = {}


def _straight_lengths(model, lay: TendonLayout) -> np.ndarray:
    """The tendons' path lengths (K,) m of the straight robot (cached per model)."""
    hit = _STRAIGHT.get(id(model))
    if hit is None or hit[0] is not model:
        L0 = tendon_lengths(lay, model.kinematics(np.zeros((model.n_frames, 2))))
        if len(_STRAIGHT) > 64:
            _STRAIGHT.clear()
        hit = _STRAIGHT[id(model)] = (model, L0)
    return hit[1]


def continuum_start(frames, tendon_tensions) -> np.ndarray:
    """The continuum estimate of the tendons' curvature (S, 2) 1/m: every arc a tendon passes bends
    by T [x, y] / (E_c J_c + sum E_r J_r) (its first eyelet (x, y); the closed form of a tendon
    following the backbone, exact to O((spacing kappa)^2) for straight routing): a Newton start."""
    q = np.zeros((frames.n_frames, 2))
    lay = tendon_layout(frames)
    ej = frames.core_ej + frames.rod_ej.sum(-1)
    for k in np.flatnonzero(np.asarray(tendon_tensions)):
        end = int(lay.frame_idx[k][-1])
        q[: end + 1] += tendon_tensions[k] * lay.eyelets_m[k][0, :2] / ej[: end + 1, None]
    return q


def tendon_details(model, load, q, planar: bool, tendon_mu: float = 0.0, kin=None) -> dict:
    """``details["tendons"]`` of a static result at coordinates ``q`` (S, 2) (or (S, 3) with the
    core's twist): per tendon its
    tension (N), path length (m), pull-in (straight length - length, m: how far the actuator drew
    it in), end tension (N, after the eyelet friction) and the force on every disk it passes (N,
    base frame, disks 1 .. its termination); the tip load and the friction law.  ``kin``: the frames'
    pose at ``q`` if known (anything with ``p`` (S, 3) and ``R`` (S, 3, 3))."""
    frames = model.frames
    lay = tendon_layout(frames)
    q = np.asarray(q, dtype=float)
    if kin is None:
        kin = model.kinematics(q, planar)
    L0 = _straight_lengths(model, lay)
    _, d = _all_segments(lay, kin)
    ell = _norm(d)
    L = np.add.reduceat(ell, lay.starts) if lay.n_tendons else np.zeros(0)
    u = d / ell[:, None]
    out = {}
    for k, name in enumerate(lay.names):
        T = float(load.tendon_tensions[k])
        n, a = lay.frame_idx[k].size, lay.starts[k]
        if T and tendon_mu:
            F, Ts, _ = tendon_forces(lay, kin, k, T, tendon_mu)
        else:  # frictionless: T (u_{j+1} - u_j), the termination -T u_n
            F = -T * u[a : a + n]
            F[:-1] += T * u[a + 1 : a + n]
            Ts = np.full(n, T)
        out[name] = {
            "tension_n": T,
            "termination_disk": int(n),
            "path_length_m": float(L[k]),
            "pull_in_m": float(L0[k] - L[k]),
            "end_tension_n": float(Ts[-1]),
            "forces_on_disks_n": F.tolist(),
        }
    return {
        "tendons": out,
        "tip_force_n": load.tip_force_n.tolist(),
        "tip_moment_n_m": load.tip_moment_n_m.tolist(),
        "tendon_mu": float(tendon_mu),
        "tendon_friction": "capstan exp(-mu theta) per eyelet, tendon pulling (drawn towards the base)"
        if tendon_mu
        else "frictionless eyelets",
    }
