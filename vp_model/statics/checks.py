"""The checks behind a VP static result's flags: what ``converged`` needs, what ``warnings`` say.

Both contact models (:mod:`vp_model.statics.solve`, :mod:`vp_model.coupled.statics`) run them
on their answer:

* the Newton round-off floor: Newton accepts a residual up to 100 tol when no step can lower
  it any further; the answer is kept, with a warning giving the residual and the tolerance;
* the arcs' model limit, Eq. (26): a rod's arc radius 1/k - delta must stay positive; k delta
  >= 1 anywhere makes the answer not an equilibrium of the model (``converged`` False), k r_h
  >= 0.5 is near that limit (a warning, as the stability study marks it);
* disk-disk contact, which no model here has: consecutive disks whose rims overlap at the
  equilibrium's curvature (k R > 1 - t / L0 with disk radius R, thickness t, spacing L0);
* the lumped masses: a disk frame without mass under gravity, or Table 1's published masses
  standing in for a design whose densities give a very different mass;
* the paper contact's least squares: a rod-equilibrium residual above 1 % of the rod's tension
  (the contact forces do not balance the rod) and a ``contact_regularization`` above
  :data:`vp_model.friction_law.REGULARIZATION_WARN`;
* pushing rods against Euler buckling (:mod:`vp_model.buckling`).
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from ..buckling import buckling_report, buckling_warnings
from ..friction_law import REGULARIZATION_WARN, Friction

__all__ = [
    "NEAR_LIMIT_K_RH",
    "EQUILIBRIUM_WARN",
    "MASS_RATIO_WARN",
    "answer_checks",
    "answer_checks_lean",
    "relative_change",
    "floor_warning",
    "friction_at_disks",
    "friction_shortfall",
    "curvature_checks",
    "mass_warnings",
    "regularization_warnings",
    "equilibrium_warnings",
    "pushing_rods",
]

#: k delta (= k r_h for a rod in the bending plane) at which the arc model is "near its limit".
NEAR_LIMIT_K_RH = 0.5
#: Rod-equilibrium residual of the paper contact's least squares, relative to |T|, above which it warns.
EQUILIBRIUM_WARN = 1e-2
#: Table 1 mass / geometric mass outside [1 / r, r] warns.
MASS_RATIO_WARN = 2.0


def answer_checks(frames, q, *, newton_ok: bool, residual: float, tol: float, gravity, subsegments: int):
    """(error or None, warnings) common to both contact models: the round-off floor, the arcs'
    limit and disk overlap (of a Newton answer, ``newton_ok``), the lumped masses.  An error
    makes the answer not converged."""
    bad_arc, arc_warns = curvature_checks(frames, q)
    warns = floor_warning(residual, tol) + arc_warns if newton_ok else []
    warns += mass_warnings(frames, gravity, subsegments)
    return (bad_arc if newton_ok else None), warns


def answer_checks_lean(frames, q, *, newton_ok: bool, residual: float, tol: float, gravity):
    """:func:`answer_checks` (the same answer) with the per-frames parts memoised
    (:func:`_arc_layout`, :func:`_overlap_layout`, :func:`_mass_warnings`) and fewer numpy calls;
    ``q`` (S, 2) or (S, 3) (the twist is not read); the frames' own subsegments."""
    if newton_ok:
        bad_arc, arc_warns = _curvature_checks_lean(frames, q)
        warns = floor_warning(residual, tol) + arc_warns
    else:
        bad_arc, warns = None, []
    if np.asarray(gravity).any():  # mass_warnings
        warns += _mass_warnings(frames, frames.subsegments)
    return bad_arc, warns


@functools.lru_cache(maxsize=64)
def _arc_layout(frames):
    """Per frames (once): the rod names, the rods present in each arc (S, R), the holes'
    transpose (2, R) (the view :func:`curvature_checks` multiplies by) and the span lengths as a
    column (S, 1) (m)."""
    names = [r.name for r in frames.design.rods]
    present = np.arange(frames.n_frames)[:, None] <= frames.rod_end_frames[None, :]
    return names, present, frames.holes_m.T, frames.lengths_m[:, None]


def _curvature_checks_lean(frames, q):
    """:func:`curvature_checks` (the same operations on the same arrays, the per-frames ones
    memoised; a sum over one subsegment per disk is the value itself)."""
    q = np.asarray(q, dtype=float)[:, :2]
    names, present, holes_t, L_col = _arc_layout(frames)
    error, warns = None, []
    if frames.n_rods:
        eps = np.where(present, q @ holes_t, -np.inf)  # k delta (S, R)
        m, j = divmod(int(eps.argmax()), eps.shape[1])
        error, warns = _arc_limit(names[j], int(m), float(eps[m, j]))
    n = frames.subsegments
    if len(frames.lengths_m) != frames.design.n_disks * n:  # not one span per disk: the general loop
        return curvature_checks(frames, q)
    nd, L0s, Rm, lim, pair = _overlap_layout(frames)
    w = q * L_col
    if n > 1:
        w = w.reshape(nd, n, 2).sum(axis=1)
    ks = np.sqrt(np.add.reduce(w * w, axis=1)) / L0s  # np.linalg.norm(w, axis=1) / L0s
    over = pair & (ks[1:] * Rm > lim)  # disk i+1 to disk i+2 (1-based): the second disk's span
    if over.any():
        kR = ks[1:] * Rm
        bad = [(int(i) + 1, float(kR[i]), float(lim[i])) for i in np.flatnonzero(over)]
        warns.append(_overlap_warning(bad))
    return error, warns


def relative_change(history) -> float:
    """max |h[-1] - h[-2]| / max |h[-1]| of a sequence of contact magnitudes (inf for one entry)."""
    if len(history) < 2:
        return float("inf")
    last = np.asarray(history[-1], dtype=float)
    return float(np.max(np.abs(last - np.asarray(history[-2], dtype=float))) / max(float(np.max(np.abs(last))), 1e-300))


def floor_warning(residual: float, tol: float, what: str = "Newton") -> list[str]:
    """A warning when an accepted residual is above the tolerance (the round-off floor rule)."""
    if residual > tol:
        return [
            f"{what} stopped at its round-off floor: residual {residual:.3e} 1/m is above tol {tol:g} "
            "(accepted up to 100 tol when no step lowers it further)"
        ]
    return []


def _arc_limit(rod: str, m: int, worst: float) -> tuple[str | None, list[str]]:
    """(error or None, warnings) of the largest k delta ``worst`` (rod ``rod``, 0-based arc ``m``):
    Eq. (26)'s limit (>= 1: an error) and its neighbourhood (>= :data:`NEAR_LIMIT_K_RH`: a warning)."""
    if worst >= 1.0:
        return (
            f"rod {rod} in arc {m + 1} has k delta = {worst:.3f} >= 1: its radius of curvature "
            "1/k - delta is not positive (Eq. (26)), the answer is outside the arc model"
        ), []
    if worst >= NEAR_LIMIT_K_RH:
        return None, [
            f"rod {rod} in arc {m + 1} has k delta = {worst:.3f} >= {NEAR_LIMIT_K_RH}: its arc radius "
            "1/k - delta is no larger than its offset delta from the core, the arc model (Eq. (26)) is near "
            "its limit"
        ]
    return None, []


def _overlap_warning(bad) -> str:
    """The warning for the pairs of consecutive disks ``bad`` [(disk, k R, 1 - t / L0)] whose rims
    overlap (the worst named)."""
    d, kr, lim = max(bad, key=lambda x: x[1])
    return (
        f"disks {d} and {d + 1} overlap at their rims (k R = {kr:.3f} > 1 - t / L0 = {lim:.3f}; {len(bad)} "
        "pair(s) of consecutive disks): disk-disk contact is not modelled, so this pose is not reachable"
    )


def curvature_checks(frames, q: np.ndarray) -> tuple[str | None, list[str]]:
    """(error or None, warnings) of the core arcs ``q`` (S, 2) in 1/m (or (S, 3): the twist is
    not read): Eq. (26)'s limit for the rods present in each arc, and the overlap of consecutive
    disks."""
    q = np.asarray(q, dtype=float)[:, :2]
    S = frames.n_frames
    design = frames.design
    names = [r.name for r in design.rods]
    error, warns = None, []
    if frames.n_rods:
        present = np.arange(S)[:, None] <= frames.rod_end_frames[None, :]
        eps = np.where(present, q @ frames.holes_m.T, -np.inf)  # k delta (S, R)
        m, j = np.unravel_index(int(np.argmax(eps)), eps.shape)
        error, warns = _arc_limit(names[j], int(m), float(eps[m, j]))
    n = frames.subsegments
    L = frames.lengths_m
    bad = []
    if len(L) == frames.design.n_disks * n:  # the spans' mean curvature, all disks at once
        nd, L0s, Rm, lim, pair = _overlap_layout(frames)
        ks = np.linalg.norm((q * L[:, None]).reshape(nd, n, 2).sum(axis=1), axis=1) / L0s
        kR = ks[1:] * Rm  # disk i+1 to disk i+2 (1-based): the second disk's span
        over = pair & (kR > lim)
        bad = [(int(i) + 1, float(kR[i]), float(lim[i])) for i in np.flatnonzero(over)]
    else:
        disks = [design.segments[s].disk for s in design.disk_segment]  # one look-up per solve, not per disk
        for i in range(design.n_disks - 1):  # disk i+1 to disk i+2 (1-based)
            a, b = disks[i], disks[i + 1]
            if a is None or b is None:
                continue
            arcs = slice((i + 1) * n, (i + 2) * n)
            L0 = float(np.sum(L[arcs]))
            k = float(np.linalg.norm(np.sum(q[arcs] * L[arcs, None], axis=0))) / L0
            R = max(a.radius_m, b.radius_m)
            t = 0.5 * (a.thickness_m + b.thickness_m)
            if k * R > 1.0 - t / L0:
                bad.append((i + 1, k * R, 1.0 - t / L0))
    if bad:
        warns.append(_overlap_warning(bad))
    return error, warns


@functools.lru_cache(maxsize=64)
def _overlap_layout(frames):
    """Per frames (once): disks, span lengths L0 (m), the larger radius R (m) and 1 - t / L0 of
    each pair of consecutive disks, and whether both disks of the pair exist."""
    design = frames.design
    nd, n = design.n_disks, frames.subsegments
    L0s = frames.lengths_m.reshape(nd, n).sum(axis=1)
    disks = [design.segments[s].disk for s in design.disk_segment]
    pair = np.array([disks[i] is not None and disks[i + 1] is not None for i in range(nd - 1)], dtype=bool)
    Rm = np.array([max(disks[i].radius_m, disks[i + 1].radius_m) if pair[i] else 0.0 for i in range(nd - 1)])
    t = np.array([0.5 * (disks[i].thickness_m + disks[i + 1].thickness_m) if pair[i] else 0.0 for i in range(nd - 1)])
    lim = 1.0 - t / L0s[1:]
    return nd, L0s, Rm, lim, pair


def mass_warnings(frames, gravity: np.ndarray, subsegments: int) -> list[str]:
    """Disk frames without mass under gravity; Table 1's masses far from the design's own."""
    if not np.any(np.asarray(gravity) != 0):
        return []
    return list(_mass_warnings(frames, subsegments))


@functools.lru_cache(maxsize=64)
def _mass_warnings(frames, subsegments: int) -> tuple:
    """:func:`mass_warnings` under gravity (a property of the frames alone, once per frames)."""
    from ..model import cached_model

    warns = []
    m = frames.mass_kg[frames.disk_frames]
    zero = np.flatnonzero(~(m > 0))
    if zero.size:
        warns.append(
            f"the lumped mass of disk(s) {', '.join(str(int(k) + 1) for k in zero[:8])} is {m[zero[0]]:.3g} kg "
            "(not > 0): the gravity load is not represented there"
        )
    lump = frames.lumping
    if lump.mass == "table1" and any(s.published_disk_mass_kg is not None for s in frames.design.segments):
        geo = cached_model(frames.design, subsegments, dataclasses.replace(lump, mass="geometry")).frames
        a, b = float(np.sum(frames.mass_kg)), float(np.sum(geo.mass_kg))
        if not (b / MASS_RATIO_WARN <= a <= b * MASS_RATIO_WARN):
            warns.append(
                f"Table 1's published disk masses (total {a:.4g} kg, Lumping(mass='table1')) stand in for a design "
                f"whose densities give {b:.4g} kg: the published masses override the design's densities "
                "(Lumping(mass='geometry') uses them)"
            )
    return tuple(warns)


@functools.lru_cache(maxsize=1)
def _default_friction() -> Friction:
    return Friction()


def regularization_warnings(friction: Friction, contact: str) -> list[str]:
    """The paper contact's Tikhonov weight above :data:`REGULARIZATION_WARN`; the coupled contact's
    unused paper-contact settings."""
    reg = friction.contact_regularization
    default = _default_friction()
    if contact == "paper":
        if reg > REGULARIZATION_WARN:
            return [
                f"contact_regularization = {reg:g} > {REGULARIZATION_WARN:g}: the Tikhonov term caps the contact "
                "forces and moves the tip by millimetres (rod 2-2 30 N: 1e-3 -> 1e-2 moves it 8.6 mm, 1e-1 bends "
                "the robot the other way); the rod equilibrium is no longer met"
            ]
        return []
    out = []
    if reg != default.contact_regularization:
        out.append(f"contact_regularization = {reg:g} is not used by the coupled contact (no least squares)")
    if friction.mu > 0 and friction.iterations != default.iterations:
        out.append(
            f"Friction.iterations = {friction.iterations} is not used by the coupled contact: it iterates the "
            "friction to Friction.tol (default 1e-10) within Friction.max_iterations"
        )
    return out


def equilibrium_warnings(contact_dict: dict) -> list[str]:
    """Rods of the paper contact whose least squares leave their equilibrium unbalanced by more
    than :data:`EQUILIBRIUM_WARN` of their tension (``contact_dict``: ContactSolution.to_dict())."""
    bad = []
    for name, rc in contact_dict.items():
        T = abs(float(rc.get("T_base_n", 0.0)))
        res = float(rc.get("equilibrium_residual", 0.0))
        if T > 0 and res > EQUILIBRIUM_WARN * T:
            bad.append((name, res, T))
    if not bad:
        return []
    return [
        "the contact least squares leave the rod equilibrium (Eqs. (32)-(34)) unbalanced: "
        + ", ".join(f"rod {n} by {r:.3g} (N and N m rows) at {T:g} N ({100 * r / T:.1f} %)" for n, r, T in bad)
    ]


def pushing_rods(design, tensions, friction_n: dict | None, details: dict) -> list[str]:
    """Warnings of :mod:`vp_model.buckling` for the pushing rods; ``details["rod_buckling"]`` set to
    the check of every rod in compression (nothing without one)."""
    if not np.any(np.asarray(tensions) < 0):
        return []
    rep = buckling_report(design, tensions, friction_n)
    details["rod_buckling"] = rep
    return list(buckling_warnings(rep))


def friction_shortfall(info, friction) -> str:
    """rod: iterations and last relative change of the rods whose friction iteration fell short."""
    parts = []
    for r in info.rods:
        if r.converged:
            continue
        ch = relative_change(r.history_n)
        parts.append(f"rod {r.name}: {r.iterations} iterations, last relative change {ch:.3g} > tol {friction.tol:g}")
    return "; ".join(parts)


def friction_at_disks(fr, info) -> dict | None:
    """rod name -> friction force (N) at disks 1 .. its end disk - 1 (zeros where it has no contact)."""
    if info is None:
        return None
    out = {}
    for r in info.rods:
        arr = np.zeros(max(r.end_disk - 1, 0))
        if r.disks.size and r.friction_n.size:
            arr[r.disks - 1] = r.friction_n
        out[r.name] = arr
    return out
