"""The planar solution as the start of the spatial shooting Newton (in-plane loads).

When the load of a spatial solve is in the x-z plane (``RodsOptions(planar=False)`` on a case
:func:`.layout.is_planar_case` calls planar), the spatial equilibrium is the planar one: every
backbone stays in its plane y = y_hole, its rotation is about +y by the planar tangent angle
theta (RKMK4 and RK4 then give the same numbers, :mod:`.shooting_spatial`), and a merged
planar backbone of ``count`` c mirror rods carries c times each rod's force and moment.  So
the planar solve (:mod:`.shooting_planar`, about 5 x cheaper) and the map :func:`to_spatial`

    core / rod state (x, z, theta, n_x, n_z, m) -> p = (x, y_hole, z), psi = (0, theta, 0),
    n = (n_x, 0, n_z) / c, m = (0, m, 0) / c; base (n_x, m) -> (n_x, 0, 0, m) / c;
    contact force f -> (f1, f2) = (f, 0) / c (F = f d1); tied couple C -> (0, C) / c (d2 = +y)

give a start at which the spatial residual is already at round-off; Newton on the spatial
equations then confirms it (usually without a step).  Same equations, same tolerance: the
solution equals the spatial solve from the straight guess to round-off
(``tests/test_rods_spatial_algebra.py``).
"""

from __future__ import annotations

import dataclasses

import numpy as np

__all__ = ["planar_start", "to_spatial"]


def to_spatial(planar_prob, x_planar: np.ndarray, spatial_prob) -> np.ndarray:
    """The spatial unknowns (n,) of the planar solution ``x_planar`` (see the module text)."""
    up, us = planar_prob.unk, spatial_prob.unk
    lp, ls = planar_prob.lay, spatial_prob.lay
    P = np.concatenate([np.asarray(x_planar, dtype=float), [0.0]])
    xs = np.zeros(us.n + 1)
    nx, nz, m = P[up.core0]
    xs[us.core0] = [nx, 0.0, nz, 0.0, m, 0.0]

    def state(s, y, c):  # (x, z, theta, n_x, n_z, m) -> the spatial 12
        return [s[0], y, s[1], 0.0, s[2], 0.0, s[3] / c, 0.0, s[4] / c, 0.0, s[5] / c, 0.0]

    for k in range(1, lp.n_disks):
        xs[us.core_state[k]] = state(P[up.core_state[k]], 0.0, 1.0)
    backbone = {name: b for b, names in enumerate(lp.names) for name in names}
    for r, (name,) in enumerate(ls.names):
        b = backbone[name]
        c, y = float(lp.count[b]), float(ls.hole_local_m[r, 1])
        nb, mb = P[up.base[b]]
        xs[us.base[r]] = [nb / c, 0.0, 0.0, mb / c]
        for k in range(ls.n_disks):
            if us.rod_state[r, k, 0] < us.n:
                xs[us.rod_state[r, k]] = state(P[up.rod_state[b, k]], y, c)
            if us.ell[r, k] < us.n:
                xs[us.ell[r, k]] = P[up.ell[b, k]]
            if us.force[r, k, 0] < us.n:
                xs[us.force[r, k]] = [P[up.force[b, k, 0]] / c, 0.0]
            if us.couple[r, k, 0] < us.n:
                xs[us.couple[r, k]] = [0.0, P[up.couple[b, k, 0]] / c]
    return xs[:-1]


def planar_start(design, load, o, spatial_prob):
    """(spatial start x (frictionless, as the start it replaces), planar Newton iterations, what
    was done, the start of the friction stage or None, planar Jacobians formed) from the planar
    solves of an in-plane load (with ``o.mu``: the planar friction solve too; from the planar
    arcs with chord steps, :func:`.arc_start.planar_path_start`, where they apply), or None
    where the load leaves the plane, the method or options do not apply, or the planar solve
    fails."""
    from .arc_start import PLANAR_CHORD, planar_path_start
    from .layout import is_planar_case
    from .solve import build_problem, continuation, initial_guess, solve_friction

    if not (o.fast and o.planar_start and o.method == "shooting"):
        return None
    if not is_planar_case(design, load.tensions, load.gravity):
        return None
    _, pp = build_problem(design, load, dataclasses.replace(o, planar=True), True)
    arc = planar_path_start(pp, o)
    if arc is not None:  # from the planar arcs with chord steps (:mod:`.arc_start`)
        x, ok, iters, _, msg, att = continuation(pp, arc, o, reuse=PLANAR_CHORD[0])
    if arc is None or not ok:
        x, ok, it0, _, msg, att0 = continuation(pp, initial_guess(pp), o)
        iters, att = (it0, att0) if arc is None else (iters + it0, att + att0)
    nj = sum(s["jacobians"] for a in att for s in a["steps"])
    if not ok:
        return None
    xs, xf = to_spatial(pp, x, spatial_prob), None
    if o.mu > 0:
        x2, ok, it2, _, msg2, att2 = solve_friction(pp, x, o)
        iters += it2
        nj += sum(s["jacobians"] for a in att2 for s in a["steps"])
        msg = f"{msg}; {msg2}"
        xf = to_spatial(pp, x2, spatial_prob) if ok else None
    return xs, iters, f"planar solve: {msg}, {iters} iteration(s)", xf, nj
