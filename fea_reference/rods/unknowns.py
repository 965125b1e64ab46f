"""Unknown and residual bookkeeping of the multiple-shooting formulation (planar and spatial).

Every span (between consecutive disks, or base plate and disk 1) of every backbone is
integrated from its own start state, so a strongly compressed core (30 N against a 0.5 N
Euler load of the bare core) does not make the shooting map ill-conditioned.  Unknowns:

* core, span 1: the clamp's internal force n(0) and moment m(0) (planar n_x, n_z, m_y;
  spatial 6); spans 2..: the full start state (planar x, z, theta, n_x, n_z, m; spatial
  p, rotation vector psi (R = exp[psi]x), n, m: 12);
* rod, span 1: the guide reaction just in front of the plate -- lateral force and bending
  moment (planar n_x, m_y; spatial n_x, n_y, m_x, m_y; the axial force follows from T and
  the tension reading; torsion 0: guide and actuator do not hold the rod's spin); spans
  2..end: the full start state as the core's; per disk reached the arc length l_k of the
  span ending there; per hole the contact force normal to the rod (planar 1, spatial 2
  components in the rod's d1, d2) and, for ``holes="tied"``, the hole's couple (1 / 2).

Residuals: per disk k and rod reaching it the rod point minus the hole point (2 / 3), where
the slope is held (tied hole, end clamp) the rod tangent in the disk frame (1 / 2); the
continuity of every start state with the previous span's end state after the disk's jump
(6 / 12 each); after the last disk the core's internal force and moment (free end).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .layout import Layout

__all__ = ["Unknowns", "build_unknowns"]


@dataclass(frozen=True)
class Unknowns:
    n: int
    planar: bool
    #: core clamp unknowns (nc0,)
    core0: np.ndarray
    #: (nd, ns) start-state indices per span of the core (row 0 unused: pad)
    core_state: np.ndarray
    #: (nr, nbase) rod base unknowns
    base: np.ndarray
    #: (nr, nd, ns) rod start-state indices (pad where span 0 or beyond the end disk)
    rod_state: np.ndarray
    #: (nr, nd) index of l_k (pad where absent)
    ell: np.ndarray
    #: (nr, nd, nf) contact-force component indices (pad)
    force: np.ndarray
    #: (nr, nd, nf) couple component indices (pad)
    couple: np.ndarray
    #: (nr, nd) slope held (tied hole or end clamp)
    slope_held: np.ndarray
    #: (nr, nd) rod has its own start state at span k (1 <= k < end disk)
    rod_span_unknown: np.ndarray


def build_unknowns(lay: Layout, planar: bool, tied: bool) -> Unknowns:
    ncore0 = 3 if planar else 6
    ns = 6 if planar else 12
    nbase = 2 if planar else 4
    nf = 1 if planar else 2
    npos, nslope = (2, 1) if planar else (3, 2)
    nr, nd = lay.n_rods, lay.n_disks
    holes, ends = lay.hole_mask(), lay.end_mask()
    c = ncore0
    core_state = np.full((nd, ns), -1, dtype=int)
    for k in range(1, nd):
        core_state[k] = np.arange(c, c + ns)
        c += ns
    base = np.zeros((nr, nbase), dtype=int)
    rod_state = np.full((nr, nd, ns), -1, dtype=int)
    ell = np.full((nr, nd), -1, dtype=int)
    force = np.full((nr, nd, nf), -1, dtype=int)
    couple = np.full((nr, nd, nf), -1, dtype=int)
    span_unknown = np.zeros((nr, nd), dtype=bool)
    for r in range(nr):
        base[r] = np.arange(c, c + nbase)
        c += nbase
        for k in range(nd):
            if not (holes[r, k] or ends[r, k]):
                continue
            if k >= 1:
                rod_state[r, k] = np.arange(c, c + ns)
                span_unknown[r, k] = True
                c += ns
            ell[r, k] = c
            c += 1
            if holes[r, k]:
                force[r, k] = np.arange(c, c + nf)
                c += nf
                if tied:
                    couple[r, k] = np.arange(c, c + nf)
                    c += nf
    n = c
    for a in (core_state, rod_state, ell, force, couple):
        a[a < 0] = n
    slope_held = ends | (holes & tied)
    n_res = (
        int(np.sum(holes | ends)) * npos
        + int(np.sum(slope_held)) * nslope
        + (nd - 1) * ns
        + int(span_unknown.sum()) * ns
        + ncore0
    )
    if n_res != n:
        raise AssertionError(f"rods shooting: {n} unknowns but {n_res} residuals")
    return Unknowns(
        n=n,
        planar=planar,
        core0=np.arange(ncore0),
        core_state=core_state,
        base=base,
        rod_state=rod_state,
        ell=ell,
        force=force,
        couple=couple,
        slope_held=slope_held,
        rod_span_unknown=span_unknown,
    )
