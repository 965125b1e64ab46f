"""Static equilibrium of the coupled contact model (``VPOptions(contact="coupled")``).

Newton on the KKT system of :mod:`vp_model.coupled.system` with its exact Jacobian (block
solve, backtracking on the scaled residual).  Start: the core from the continuum tendon
estimate (each arc a tensioned rod passes bent by sum T r_h / (E_c J_c + sum E_r J_r); with
tied holes instead the concentric rods' equilibrium with
the moment of the frames' weights, :func:`vp_model.coupled.start.tied_start`: 1-2 Newton
iterations with tied holes, 3-4 free, on the paper's cases), or, if Newton
fails from it and ``two_step`` is set, the paper model's first step (Sec. 6.1: no contact
forces, rods lumped into the core); every rod starts concentric with the core (arc
curvature k / (1 - k delta), length L (1 - k delta), so every compatibility condition holds
exactly when the core arcs are circular); the multipliers start at the least-squares
solution of the stationarity rows.  If Newton fails
the tensions are ramped from zero with adaptive increments, each step from the previous
equilibrium.

Friction: the paper's iteration (Eqs. (41), (46)) on the multipliers.  From the frictionless
equilibrium, each hole's friction phi_k = mu |f_n,k| sgn(d_k) opposes the rod's sliding
there (the signs taken again once from the first friction-loaded equilibrium), f_n the part of the multiplier
(the contact force) normal to the rod, d_k the rod's sliding
displacement at the disk (Eq. (46)); it enters as virtual work on the span lengths beyond
the hole (:mod:`.system`), so the hole multiplier carries it as its axial part; the equilibrium
is re-solved with phi fixed (Newton, warm start; if Newton fails on a large change of phi, phi
is ramped from the last converged friction forces with adaptive increments) and phi updated,
until the relative change of
the contact magnitudes is below ``Friction.tol`` (default 1e-10 here) or
``Friction.max_iterations``.  The end tension T_end = T - sum phi (Eq. (41)) follows from the
rod's own equilibrium (the end-disk multiplier).
"""

from __future__ import annotations

import time

import numpy as np

from .. import backend
from ..design import RobotDesign
from ..loadcase import BoundLoad, LoadCase, bind
from ..model import cached_model, is_planar
from ..newton import newton_solve
from ..options import VPOptions
from ..results import ConvergenceError, StaticResult
from ..statics import checks
from ..tendon_loads import planar_known
from ..tendons import external_loads, has_external
from .result import LEAN, assemble_result, planar_record, sliding_displacements
from .result_reference import assemble_result_reference
from .start import _tendon_layout, tendon_start, tied_start
from .static_newton import _fast, _fast_spatial, fast_planar, newton_kkt
from .system import CoupledSystem

__all__ = [
    "solve_static_coupled",
    "coupled_system",
    "fast_planar",
    "newton_kkt",
    "rod_subsegments_of",
    "tendon_start",
    "tied_start",
]

_SYSTEMS: dict = {}
_SYSTEMS_ID: dict = {}
#: the tied holes' start (:func:`vp_model.coupled.start.tied_start`); False: the continuum estimate
#: (the previous start, :func:`~vp_model.coupled.start.tendon_start`), the benchmark's comparison
TIED_START = {"on": True}


_FRAMES: dict = {}
_PLANAR: dict = {}


def _frames(design: RobotDesign, subsegments: int, lumping):
    """``cached_model(...).frames`` memoised on the objects' identity (the design and lumping
    are frozen; hashing a design costs microseconds per solve); the entry keeps them alive, so
    an id is never reused while its entry stands."""
    key = (id(design), subsegments, id(lumping))
    hit = _FRAMES.get(key)
    if hit is not None and hit[0] is design and hit[1] is lumping:
        return hit[2]
    fr = cached_model(design, subsegments, lumping).frames
    if len(_FRAMES) > 64:
        _FRAMES.clear()
    _FRAMES[key] = (design, lumping, fr)
    return fr


def _is_planar(fr, tensions, g) -> bool:
    """:func:`vp_model.model.is_planar` memoised on (the frames, the tensions' and gravity's bytes)."""
    key = (id(fr), np.asarray(tensions, dtype=float).tobytes(), np.asarray(g, dtype=float).tobytes())
    hit = _PLANAR.get(key)
    if hit is not None and hit[0] is fr:
        return hit[1]
    out = is_planar(fr, tensions, g)
    if len(_PLANAR) > 256:
        _PLANAR.clear()
    _PLANAR[key] = (fr, out)
    return out


def rod_subsegments_of(opts: VPOptions) -> int:
    return int(opts.rod_subsegments) if opts.rod_subsegments is not None else 2 * int(opts.subsegments)


def coupled_system(design: RobotDesign, opts: VPOptions, planar: bool) -> CoupledSystem:
    """The (cached) KKT system of a design for these options (with the core's twist when
    ``opts.torsion_for(planar)``, :mod:`vp_model.statics.twist`); looked up first on the design's
    and lumping's identity (:data:`_SYSTEMS_ID`, as :func:`_frames`: hashing a design costs
    microseconds), then on their value."""
    torsion = opts.torsion_for(planar)
    ran = backend.resolve(opts.backend)
    rs = rod_subsegments_of(opts)
    lump = opts.lumping
    ikey = (id(design), id(lump), opts.subsegments, bool(planar), opts.holes, rs, ran, torsion)
    hit = _SYSTEMS_ID.get(ikey)
    if hit is not None and hit[0] is design and hit[1] is lump:
        return hit[2]
    sysm = _coupled_system(design, opts, planar, torsion)
    if len(_SYSTEMS_ID) > 64:
        _SYSTEMS_ID.clear()
    _SYSTEMS_ID[ikey] = (design, lump, sysm)  # the entry keeps both alive: an id is not reused
    return sysm


def _coupled_system(design: RobotDesign, opts: VPOptions, planar: bool, torsion: bool) -> CoupledSystem:
    """:func:`coupled_system` keyed on the design's value."""
    key = (
        design,
        opts.subsegments,
        opts.lumping,
        bool(planar),
        opts.holes,
        rod_subsegments_of(opts),
        backend.resolve(opts.backend),
        torsion,
    )
    sysm = _SYSTEMS.get(key)
    if sysm is None:
        fr = cached_model(design, opts.subsegments, opts.lumping).frames
        sysm = CoupledSystem(
            fr,
            planar=planar,
            tied=opts.holes == "tied",
            rod_subsegments=rod_subsegments_of(opts),
            backend=opts.backend,
            torsion=torsion,
        )
        if len(_SYSTEMS) > 64:
            _SYSTEMS.clear()
        _SYSTEMS[key] = sysm
    return sysm


def concentric_rods(sysm: CoupledSystem, q_core: np.ndarray, x: np.ndarray | None = None) -> np.ndarray:
    """x (n,) with the core q (S, 2) (or (S, 3) with its twist: a missing twist is zero) and every
    rod concentric with it (its arcs parallel to the core's: curvature k/(1 - k delta), span
    lengths L (1 - k delta)); the multipliers of ``x`` are kept (zero without it).  Exact
    compatibility for tied holes and an untwisted core; the coupled dynamics' predictor moves the
    rods by the change of this map."""
    qc = np.zeros((sysm.S, sysm.nq))
    k = min(sysm.nq, q_core.shape[-1])
    qc[:, :k] = q_core[:, :k]
    q_core = q_core[:, :2]
    if sysm.R == 0:  # no rods: only the core
        x = np.zeros(sysm.n) if x is None else x.copy()
        x[sysm.core_idx.ravel()] = qc.ravel()
        return x
    maps = getattr(sysm, "_concentric_maps", None)
    if maps is None:  # flat index maps, once per system
        n = sysm.frames.subsegments
        cc, ca, cr, cm, lc, lr, la = [], [], [], [], [], [], []
        for j in range(sysm.R):
            e = sysm.end_disk[j]
            # rod arc a of span k (m arcs) follows core arc k*n + (a*n)//m
            a = np.arange(e * sysm.m)
            core_arc = (a // sysm.m) * n + ((a % sysm.m) * n) // sysm.m
            for c in range(sysm.nc):
                cc.append(sysm.curv_idx[j, : e * sysm.m, c])
                ca.append(core_arc)
                cr.append(np.full(a.size, j))
                cm.append(np.full(a.size, c))
            lc.append(sysm.len_idx[j, :e])
            lr.append(np.full(e, j))
            la.append(np.arange(e * n).reshape(e, n))
        maps = tuple(np.concatenate(v) for v in (cc, ca, cr, cm, lc, lr, la))
        sysm._concentric_maps = maps
    cc, ca, cr, cm, lc, lr, la = maps
    x = np.zeros(sysm.n) if x is None else x.copy()
    x[sysm.core_idx.ravel()] = qc.ravel()
    one = 1.0 - q_core @ sysm.r_loc[:, :2].T  # 1 - k delta per core arc and rod (S, R)
    x[cc] = q_core[ca, cm] / one[ca, cr]  # rod arc curvature k / (1 - k delta)
    Lr = sysm.frames.lengths_m[:, None] * one  # rod arc length L (1 - k delta) (S, R)
    x[lc] = Lr[la, lr[:, None]].sum(-1)
    return x


def initial_guess(sysm: CoupledSystem, q_core: np.ndarray, tensions, gravity, ext=None) -> np.ndarray:
    """Core q (S, 2) or (S, 3); rods concentric with it; multipliers by least squares."""
    x = concentric_rods(sysm, q_core)
    if sysm.R == 0:
        return x
    k = _fast(sysm, ext if ext is not None and ext.active else None)
    if k is not None:  # compiled: the same least squares on the rods' compatibility rows alone
        xm = k.multipliers(x, tensions, gravity)
        if xm is not None:
            return xm
    ks = _fast_spatial(sysm, ext)
    if ks is not None:  # compiled spatial: the compatibility rows only, each rod's QR
        xm = ks.start_multipliers(sysm, x, tensions, gravity)
        if xm is not None:
            return xm
    r, J = sysm.residual_and_jacobian(x, tensions, gravity, None, ext)
    for j in range(sysm.R):  # each rod's multipliers: least squares of its stationarity rows
        rows, mult = sysm.rod_cols[j], sysm.rod_rows_c[j]
        lam, *_ = np.linalg.lstsq(J[np.ix_(rows, mult)], -r[rows], rcond=None)
        x[mult] = lam
    return x


def clear_caches() -> None:
    """Empty this module's memos (the tests' fresh, uncached computation)."""
    for c in (_SYSTEMS, _SYSTEMS_ID, _FRAMES, _PLANAR):
        c.clear()
    _tendon_layout.cache_clear()


def _first_step(design, load: BoundLoad, opts: VPOptions, planar: bool) -> np.ndarray:
    """The paper model's first step (no contact forces): core coordinates (S, 2)."""
    model = cached_model(design, opts.subsegments, opts.lumping)
    S = model.frames.n_frames
    scale = float(np.min(model.frames.lengths_m * model.frames.core_ej))

    def fun(X):
        if planar:
            Q = np.zeros(X.shape[:-1] + (S, 2), dtype=X.dtype)
            Q[..., 0] = X
        else:
            Q = X.reshape(X.shape[:-1] + (S, 2))
        out = model.generalised_forces(Q, load, opts.friction, planar=planar, contacts=False, tendon_mu=opts.tendon_mu)
        return out[..., 0] if planar else out.reshape(out.shape[:-2] + (2 * S,))

    x0 = np.zeros(S if planar else 2 * S)
    rep = newton_solve(fun, x0, scale=scale, tol=1e-6, max_iterations=30)
    X = rep.x
    q = np.zeros((S, 2))
    if planar:
        q[:, 0] = X
    else:
        q[:] = X.reshape(S, 2)
    return q if np.all(np.isfinite(q)) else np.zeros((S, 2))


def contact_state(sysm: CoupledSystem, x, tensions, gravity, phi=None, ext=None) -> dict:
    rec = planar_record(sysm, x) if ext is None or not ext.active else None
    if rec is None:
        _, rec = sysm.residual(x[None, :], tensions, gravity, phi, record=True, ext=ext)
    mu = np.real(rec["mu"][0])
    t = np.real(rec["t_rod"][0])
    fn = np.linalg.norm(mu - np.sum(mu * t, -1, keepdims=True) * t, axis=-1)  # (R, e): normal to the rod
    ell = np.real(rec["ell"][0])
    return {"rec": rec, "normal_n": fn, "ell": ell, "d": sliding_displacements(sysm, ell), "dz": np.real(rec["dz"][0])}


def solve_static_coupled(
    design: RobotDesign, load: BoundLoad | LoadCase | None, opts: VPOptions, q0: np.ndarray | None = None
) -> StaticResult:
    """The coupled contact's static equilibrium; ``q0`` (S, 2) or (S, 3) core curvatures (1/m) and
    twist (rad/m): a start tried first (rods concentric with it, multipliers by least squares),
    the usual starts after it if Newton fails from there."""
    t0 = time.perf_counter()
    load = bind(load, design)  # a no-op on the bound load of solve_static
    tensions = load.tensions
    g = np.asarray(load.gravity, dtype=float)
    fr = _frames(design, opts.subsegments, opts.lumping)
    external = has_external(load)
    if opts.planar is False:
        planar = False
    else:  # planar_known is the rods' decision itself without tendon tension or a tip load
        known = _is_planar(fr, tensions, g)
        known = planar_known(opts.planar, fr, load, known) if external else known
        planar = bool(known) if opts.planar is None else opts.planar_for(fr, tensions, g, known=known)
    ext = external_loads(load, opts.tendon_mu) if external else None
    sysm = coupled_system(design, opts, planar)
    tensions = sysm.backbone_tensions(tensions)
    tol, maxit = opts.tol, opts.max_iterations
    steps = []
    total = 0

    def attempt(x_start, ten, phi, label, rJ=None, ext_=ext, chords=False):
        nonlocal total
        x, ok, it, res, msg = newton_kkt(
            sysm, x_start, ten, g, phi, tol=tol, max_iterations=maxit, rJ=rJ, ext=ext_, chords=chords
        )
        total += it
        steps.append({"step": label, "iterations": it, "residual": res, "converged": ok})
        return x, ok, res, msg

    ok = False
    if q0 is not None:
        q_start = np.array(q0, dtype=float).reshape(fr.n_frames, -1)
        if planar:
            q_start[:, 1:] = 0.0
        if q_start.shape[1] == 3 and not sysm.torsion:
            q_start = q_start[:, :2]
        x0 = initial_guess(sysm, q_start, tensions, g, ext)
        x, ok, res, msg = attempt(x0, tensions, None, "coupled KKT from the given start (q0)")
    if not ok:
        tied = sysm.tied and TIED_START["on"]
        if tied:  # the concentric rods' equilibrium with the weights' moment
            q_t = tied_start(fr, load.tensions, g, planar, load.tendon_tensions)
        else:  # free holes: the rods' own shapes carry the start's residual
            q_t = tendon_start(fr, load.tensions, planar, load.tendon_tensions)
        x0 = initial_guess(sysm, q_t, tensions, g, ext)
        how = "the tied rods' concentric equilibrium" if tied else "the tendon-continuum start"
        x, ok, res, msg = attempt(x0, tensions, None, f"coupled KKT from {how}", chords=tied)
    loaded = bool(np.any(tensions)) or ext is not None
    if not ok and opts.two_step and loaded:
        x0 = initial_guess(sysm, _first_step(design, load, opts, planar), tensions, g, ext)
        x, ok, res, msg = attempt(x0, tensions, None, "coupled KKT from the two-step start")
    if not ok and opts.continuation and loaded:
        lam, dlam = 0.0, 0.25
        xc = initial_guess(sysm, np.zeros((fr.n_frames, 2)), 0 * tensions, g)
        xc, okc, _, _ = attempt(xc, 0 * tensions, None, "continuation at zero tension", ext_=None)
        if okc:
            while lam < 1.0 and dlam >= 1.0 / 1024:
                trial = min(1.0, lam + dlam)
                xt, okt, rt, mt = attempt(
                    xc,
                    trial * tensions,
                    None,
                    f"continuation to {trial:.4f} of the tensions",
                    ext_=None if ext is None else ext.scaled(trial),
                )
                if okt:
                    lam, xc, dlam = trial, xt, dlam * 1.5
                else:
                    dlam *= 0.5
            if lam == 1.0:
                x, ok, res, msg = xc, True, rt, mt
    # friction: the paper's iteration on the multipliers
    fric = opts.friction
    phi = None
    fric_info = {
        "mu": fric.mu,
        "rule": "paper iteration (Eqs. (41), (46)) on the multipliers",
        "iterations": 0,
        "history_n": [],
        "converged": True,
    }
    if ok and fric.mu > 0 and np.any(tensions):
        ftol = fric.tol if fric.tol is not None else 1e-10
        st = contact_state(sysm, x, tensions, g, None, ext)
        sigma = np.sign(st["d"])
        fprev = st["normal_n"]
        fric_info["history_n"].append(fprev.tolist())
        conv = False
        sign_updates = 1  # friction iterations after which the direction is re-taken
        fric_info["sign_flips"] = 0
        phi_ok = np.zeros_like(fprev)  # the friction forces of the last converged equilibrium
        for k in range(1, fric.max_iterations + 1):
            phi = fric.mu * fprev * sigma
            # from the last equilibrium: chord steps (measured: the same iterations on 64 solves)
            xk, ok, res, msg = attempt(x, tensions, phi, f"friction iteration {k}", chords=True)
            if not ok:  # too large a change of the friction forces for Newton: ramp them
                s_, ds, xs = 0.0, 0.25, x
                while s_ < 1.0 and ds >= 1.0 / 1024:
                    trial = min(1.0, s_ + ds)
                    xt, okt, res, msg = attempt(
                        xs, tensions, phi_ok + trial * (phi - phi_ok), f"friction iteration {k}: ramp to {trial:.4f}",
                        chords=True,
                    )  # fmt: skip
                    if okt:
                        s_, xs, ds = trial, xt, ds * 1.5
                    else:
                        ds *= 0.5
                ok = s_ == 1.0
                xk = xs
            if not ok:
                break
            x, phi_ok = xk, phi
            st = contact_state(sysm, x, tensions, g, phi, ext)
            fnew = st["normal_n"]
            fric_info["history_n"].append(fnew.tolist())
            change = float(np.max(np.abs(fnew - fprev)))
            fric_info["iterations"] = k
            fprev = fnew
            # the sliding direction of the friction-loaded equilibrium: a hole where the
            # frictionless rod barely slid (an unloaded rod in free holes: |d| ~ 1e-5 m, signs
            # alternating along it) may slide the other way once friction acts.  The direction is
            # taken once more from the first friction-loaded equilibrium, then kept: updating it
            # again makes such near-stick holes chatter (measured: the signs flip back and forth).
            # rod 1-1 10 N / 30 N, mu 0.22, free holes: 1.24 / 2.97 mm -> 0.62 / 1.27 mm from the
            # free rods reference (whose tanh law resolves stick); tied holes unchanged.
            flips = 0
            if k <= sign_updates:
                new_sigma = np.where(st["d"] != 0, np.sign(st["d"]), sigma)
                flips = int(np.sum(new_sigma != sigma))
                sigma = new_sigma
                fric_info["sign_flips"] += flips
            if flips == 0 and change <= ftol * max(float(np.max(fnew)), 1e-300):
                conv = True
                break
        fric_info["converged"] = conv
        fric_info["sigma"] = sigma.tolist()
        if ok and not conv:
            msg = (
                "VP coupled static solve: the friction iteration did not reach its tolerance "
                f"({fric_info['iterations']} iterations, last relative change "
                f"{checks.relative_change(fric_info['history_n']):.3g} > tol {ftol:g}; Newton converged, "
                f"{total} iterations in all, residual {res:.3e} 1/m)"
            )
    wall = time.perf_counter() - t0
    if not ok:
        msg = (
            f"VP coupled static solve failed: {msg} after {total} Newton iterations, residual {res:.3e} 1/m "
            f"(tol {tol:g})"
        )
        if opts.raise_on_failure:
            raise ConvergenceError(msg, total, res)
    elif not fric_info["converged"] and opts.raise_on_failure:
        raise ConvergenceError(f"VP coupled static solve: {msg}", total, res)
    if not LEAN["on"]:  # the previous result assembly
        return assemble_result_reference(
            design, load, opts, sysm, x, tensions, g, phi, ok and fric_info["converged"], total, res, msg, steps,
            fric_info, wall, planar,
        )  # fmt: skip
    return assemble_result(
        design,
        load,
        opts,
        sysm,
        x,
        tensions,
        g,
        phi,
        ok and fric_info["converged"],
        total,
        res,
        msg,
        steps,
        fric_info,
        wall,
        planar,
        external,
    )
