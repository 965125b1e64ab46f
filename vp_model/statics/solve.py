"""Static equilibrium of the VP model: Eq. (4) with zero inertia, two-step Newton (Sec. 6.1).

The residual is the virtual-power sum Q(q) = Q_el + Q_gr + Q_act (N m^2).  It is solved
by damped Newton iterations with a Jacobian from the complex step
(J e_k = Im Q(q + i h e_k) / h, exact to round-off: every function in the model is
analytic in q, see :mod:`vp_model.kinematics`), all lanes evaluated in one batched call.

Two steps, as the paper (Sec. 6.1): first without contact forces (elastic, gravity and the
rods' end forces only), then from that solution with contact and friction.  Frictionless rod loads
(no ``q0``, tendons or tip load) first try the coupled contact's tied start
(:func:`vp_model.coupled.start.tied_start`): 3-6 iterations against 7-12, and 61-66 on rod 2-2
30 / 35 N where the second step failed (measured, the same equilibria to 3.4e-13 m).  With friction
the paper's fixed friction iterations make the answer depend on the path (Table 2's reproduction
follows the two steps), so friction keeps them.

Planar cases (Sec. 6.1) solve only the n in-plane unknowns beta; spatial cases solve 2n, or 3n
with the core's twist (``VPOptions.torsion``, on by default for spatial solves; numpy path:
:mod:`vp_model.statics.twist`).

Residuals are reported as an equivalent curvature, |Q|_inf / min_m(L_m E_c J_c) (1/m).
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from .. import backend as _backend
from ..design import RobotDesign
from ..loadcase import BoundLoad, LoadCase, bind
from ..model import VPModel, cached_model, is_planar
from ..newton import NewtonReport, newton_solve
from ..options import VPOptions
from ..results import ConvergenceError, StaticResult
from ..tendon_loads import planar_known, scaled_load
from ..tendons import continuum_start, has_external, tendon_details
from . import checks, twist

# cached_model, NewtonReport and newton_solve live in vp_model.model / vp_model.newton; the
# names stay importable from here for existing callers
__all__ = ["solve_static", "cached_model", "NewtonReport", "newton_solve"]


def solve_static(
    design: RobotDesign,
    load: LoadCase | None = None,
    options: VPOptions | None = None,
    *,
    q0: np.ndarray | None = None,
    **overrides,
) -> StaticResult:
    """Static equilibrium of the VP model (Secs. 4-6.1).

    Parameters
    ----------
    design, load
        The robot and the load case (tensions in N, gravity in m/s^2).
    options
        :class:`vp_model.options.VPOptions`: subsegments, lumping, friction, contact method
        (``"direct"`` closed-form least squares or ``"iterative"``, the paper's lsqnonlin
        route with the Jacobian of Eq. (59); the Newton Jacobian always uses the direct
        solver, both give the same contact forces), planar (``None`` decides from the load,
        :func:`is_planar`), Newton tolerance (1/m, an equivalent curvature) and iterations,
        two-step start, continuation and ``raise_on_failure``.
    **overrides
        Any :class:`VPOptions` field as a keyword (``friction=Friction(mu=0.2)``); overrides
        ``options``.
    q0
        Initial coordinates (S, 2) in 1/m, or (S, 3) with the twist rate (rad/m, used by a torsion
        solve, zero when (S, 2) is given); default straight (a regular point here).

    Continuation: if Newton fails from the two-step start, the tensions are ramped from zero
    with adaptive increments (each from the previous equilibrium); every attempt is listed in
    ``details['steps']``.

    Returns a :class:`~vp_model.results.StaticResult` with the arc curvatures
    ``curvatures_per_m`` (S, 2) = (beta, gamma) (the twist rates in ``details["twist_per_m"]``,
    :func:`vp_model.statics.twist.twist_details`) and ``contact_forces_n``: for every rod of the
    design, the forces of the disks on it (N, base frame), rows = disks 1 .. the rod's end
    disk: -(f_c f_hat_c - f_fr,c z_c) at the contact disks and, in the end disk's row, its
    reaction T_end z_n (zeros for an untensioned rod).  ``converged`` False (or
    :class:`ConvergenceError` with ``raise_on_failure``) when Newton fails, when a tolerance-mode
    friction iteration stops at its cap, or when the answer leaves the arc model (k delta >= 1,
    Eq. (26)); ``planar=True`` on a load leaving the x-z plane is refused before any work
    (:meth:`VPOptions.planar_for`).  ``warnings``: what was accepted but is suspicious
    (:mod:`vp_model.statics.checks`): the Newton round-off floor, the fixed friction iterations'
    tip distance from their fixed point, arcs near the model's limit, overlapping disks, lumped
    masses that do not carry the design's weight, a large ``contact_regularization`` or an
    unbalanced rod equilibrium, a pushing rod beyond its span's Euler load.

    Pushing rods: a negative tension is a compressive rod force (the paper's rods transmit
    compression); every rod in compression has its spans checked against Euler buckling in
    ``details["rod_buckling"]`` (:mod:`vp_model.buckling`), with a warning where a span's
    compressive force exceeds its critical load.
    """
    opts = VPOptions.resolve(options, **overrides)
    load = bind(load, design)  # the one check of the load against the design
    if opts.contact == "coupled":
        from ..coupled import solve_static_coupled

        return solve_static_coupled(design, load, opts, q0=q0)
    return _solve(design, load, opts, q0)


def _contact_forces_on_rods(model: VPModel, info) -> dict:
    """rod name -> (end disk, 3) forces of the disks on the rod (see :func:`solve_static`)."""
    fr = model.frames
    out = {}
    solved = {r.name: r for r in (info.rods if info is not None else ())}
    for j, rod in enumerate(fr.design.rods):
        end_disk = int(np.searchsorted(fr.disk_frames, fr.rod_end_frames[j]) + 1)
        arr = np.zeros((end_disk, 3))
        rc = solved.get(rod.name)
        if rc is not None:
            if rc.disks.size:
                arr[rc.disks - 1] = rc.forces_on_rod_n[:-1]
            arr[rc.end_disk - 1] = rc.forces_on_rod_n[-1]
        out[rod.name] = arr
    return out


_MODELS: dict = {}
_PLANAR: dict = {}


def _model(design, subsegments, lumping) -> VPModel:
    """:func:`cached_model` memoised on object identity (hashing a design costs ~5 us per solve)."""
    key = (id(design), subsegments, id(lumping))
    hit = _MODELS.get(key)
    if hit is not None and hit[0] is design and hit[1] is lumping:
        return hit[2]
    model = cached_model(design, subsegments, lumping)
    if len(_MODELS) > 64:
        _MODELS.clear()
    _MODELS[key] = (design, lumping, model)
    return model


def _is_planar(frames, tensions, g) -> bool:
    """:func:`is_planar` memoised on (frames, tensions, gravity)."""
    key = (id(frames), tensions.tobytes(), g.tobytes())
    hit = _PLANAR.get(key)
    if hit is not None and hit[0] is frames:
        return hit[1]
    out = is_planar(frames, tensions, g)
    if len(_PLANAR) > 256:
        _PLANAR.clear()
    _PLANAR[key] = (frames, out)
    return out


def _static_kernel(
    frames, friction, tensions, planar: bool, method: str, backend: str, load=None, tendon_mu=0.0, torsion=False
):
    """(the compiled static kernel for this solve or None for the numpy path, why numpy).

    The kernel covers the direct contact solve with fixed-iteration friction (planar:
    tensioned rods in the x-z plane) on the ``numba`` backend (:mod:`vp_model.backend`), and
    tendons and tip loads (:mod:`vp_model.tendons`) in the spatial kernel; numba is imported
    only then.  Outside that the numpy path runs (which has every term) and the reason is
    recorded (``result.backend``, and ``details["backend_note"]`` for tendon and tip loads).
    """
    if backend == "numpy":
        return None, ""
    if torsion:  # the kernels implement the torsion-free model
        return None, twist.NUMPY_NOTE
    if method != "direct":
        return None, "the compiled kernel covers contact_method='direct' only"
    if friction.tol is not None:
        return None, "the compiled kernel covers fixed-iteration friction only (Friction.tol is set)"
    from ..kernels import static as kernels_static

    external = load is not None and has_external(load)
    if external and planar:
        return (
            None,
            "tendon or tip loads on a planar solve: numpy path (the compiled planar kernel has no tendon terms)",
        )
    k = kernels_static.static_kernel(frames, friction, spatial=not planar)
    if external and not k.supports_external(tendon_mu):
        return None, "tendon or tip loads: numpy path (this compiled kernel has no tendon terms)"
    return (k, "") if k.supports(tensions) else (None, "the compiled kernel does not cover this load")


def _solve(design: RobotDesign, load: BoundLoad, opts: VPOptions, q0) -> StaticResult:
    t0 = time.perf_counter()
    friction = opts.friction
    contact_method, planar, tol = opts.contact_method, opts.planar, opts.tol
    model = _model(design, opts.subsegments, opts.lumping)
    fr = model.frames
    S = fr.n_frames
    tensions = load.tensions
    g = load.gravity
    external = has_external(load)  # tendon tensions or a tip load (vp_model.tendons)
    if planar is not False:  # None: decided from the load; True: refused on a load leaving the plane
        known = planar_known(planar, fr, load, _is_planar(fr, tensions, g))
        planar = opts.planar_for(fr, tensions, g, known=known)
    torsion = opts.torsion_for(planar)
    nc = 3 if torsion else 2  # coordinates per subsegment: (beta, gamma[, tau])
    q_init = np.zeros((S, nc)) if q0 is None else twist.coordinates(q0, S, nc)
    q_ramp = q_init  # where a continuation starts
    if q0 is None and load.has_tendon_tension:  # the tendons' continuum arcs: a near start
        q_init = twist.coordinates(continuum_start(fr, load.tendon_tensions), S, nc)
        if planar:
            q_init[:, 1] = 0.0
    scale = float(np.min(fr.lengths_m * fr.core_ej))

    def to_q(X):
        if planar:
            Q = np.zeros(X.shape[:-1] + (S, 2), dtype=X.dtype)
            Q[..., 0] = X
            return Q
        return X.reshape(X.shape[:-1] + (S, nc))

    def from_q(Q):
        return Q[..., 0] if planar else Q.reshape(Q.shape[:-2] + (nc * S,))

    tendon_mu = opts.tendon_mu

    def make(load: BoundLoad, contacts: bool, method: str):
        def fun(X):
            return from_q(
                model.generalised_forces(
                    to_q(X), load, friction, planar=planar, contacts=contacts, method="direct", tendon_mu=tendon_mu
                )
            )

        if method == "direct":
            return fun

        def fun_iter(X):  # residual from the paper's route, Jacobian (imaginary parts) from direct
            out = fun(X)
            r_it = from_q(
                model.generalised_forces(
                    to_q(np.real(X[:1])),
                    load,
                    friction,
                    planar=planar,
                    contacts=contacts,
                    method="iterative",
                    tendon_mu=tendon_mu,
                )
            )[0]
            return out + (r_it - np.real(out[0]))[None, :]

        return fun_iter

    x = from_q(q_init)
    total_it = 0
    steps = []
    actuated = bool(np.any(tensions))  # rods: the two-step start (their contact forces)
    loaded = actuated or external  # anything to ramp in a continuation
    ran = _backend.resolve(opts.backend)
    kern, why_numpy = _static_kernel(fr, friction, tensions, planar, contact_method, ran, load, tendon_mu, torsion)
    g2 = kern.g2(g) if kern is not None else None

    def attempt(x_start, ld, contacts, method, label):
        nonlocal total_it
        if kern is not None:  # the compiled residual, Jacobian and Newton loop (vp_model.kernels.static)
            T_k, g_k = (ld.tensions, g2) if not external else kern.external_arguments(ld, g2, tendon_mu)
            rep_ = kern.newton(x_start, T_k, g_k, contacts, scale=scale, tol=tol, max_iterations=opts.max_iterations)
        else:
            rep_ = newton_solve(
                make(ld, contacts, method), x_start, scale=scale, tol=tol, max_iterations=opts.max_iterations
            )
        steps.append(
            {"step": label, "iterations": rep_.iterations, "residual": rep_.residual, "converged": rep_.converged}
        )
        total_it += rep_.iterations
        return rep_

    rep = None
    if q0 is None and actuated and not external and friction.mu == 0:  # the tendon start (module text)
        from ..coupled.start import tied_start  # (the coupled package: imported only here)

        x_t = from_q(twist.coordinates(tied_start(fr, tensions, g, planar), S, nc))
        rep = attempt(x_t, load, True, contact_method, "with contact and friction from the tendon start")
    if rep is None or not rep.converged:
        if opts.two_step and actuated:
            rep1 = attempt(x, load, False, "direct", "without contact forces")
            if rep1.converged:
                x = rep1.x
        rep = attempt(x, load, True, contact_method, "with contact and friction" if actuated else "single step")
    if not rep.converged and loaded and opts.continuation:
        # adaptive load continuation: ramp the tensions from zero, halving the increment
        # after a failed step and growing it after a success
        lam, dlam, xc = 0.0, 0.25, from_q(q_ramp)
        rc = rep
        while lam < 1.0 and dlam >= 1.0 / 1024:
            trial = min(1.0, lam + dlam)
            ld = scaled_load(load, trial) if external else load.scaled(trial)
            rc = attempt(xc, ld, True, contact_method, f"continuation to {trial:.4f} of the tensions")
            if rc.converged:
                lam, xc, dlam = trial, rc.x, dlam * 1.5
            else:
                dlam *= 0.5
        if lam == 1.0:
            rep = rc
    q = to_q(rep.x)
    kin = None
    if kern is not None:
        T_k, g_k = (tensions, g2) if not external else kern.external_arguments(load, g2, tendon_mu)
        pos, info = kern.record(rep.x, T_k, g_k, rep)
        disk_p = pos[fr.disk_frames]
        kin = kern.pose(rep.x)
    else:
        kin = model.kinematics(q, planar)
        _, info = model.generalised_forces(
            q, load, friction, planar=planar, method=contact_method, record=True, kin=kin, tendon_mu=tendon_mu
        )
        disk_p = kin.p[fr.disk_frames]
    contact_dict = info.to_dict() if info is not None else {}
    converged = bool(rep.converged and (info is None or info.converged))
    message = rep.message
    if info is not None and not info.converged:
        message = (
            "VP static solve: the friction iteration did not reach its tolerance "
            f"({checks.friction_shortfall(info, friction)}; Newton converged in {total_it} iterations, "
            f"residual {rep.residual:.3e} 1/m)"
        )
    bad, warns = checks.answer_checks(
        fr, q[:, :2], newton_ok=rep.converged, residual=rep.residual, tol=tol, gravity=g, subsegments=opts.subsegments
    )
    if bad is not None and converged:
        converged, message = False, f"VP static solve left the model: {bad}"
    if actuated:
        warns += checks.regularization_warnings(friction, "paper")
        warns += checks.equilibrium_warnings(contact_dict)
    buckling: dict = {}
    warns += checks.pushing_rods(design, tensions, checks.friction_at_disks(fr, info), buckling)
    fixed_point, fw = ({}, [])
    if converged and actuated:
        fixed_point, fw = _fixed_point_check(design, load, opts, q, disk_p[-1], info)
        warns += fw
    if not rep.converged:
        message = (
            f"VP static solve failed: {rep.message} after {total_it} Newton iterations, "
            f"residual {rep.residual:.3e} 1/m (tol {tol:g})"
        )
    if not converged and opts.raise_on_failure:
        raise ConvergenceError(message, total_it, rep.residual)
    wall = time.perf_counter() - t0
    details = {
        "planar": bool(planar),
        "residual_unit": "1/m (|Q|_inf / min L E_c J_c)",
        "contact_forces": contact_dict,
        "friction": {
            "mu": friction.mu,
            "iterations": friction.iterations,
            "tol": friction.tol,
            **({"fixed_point": fixed_point} if fixed_point else {}),
        },
        "contact_method": contact_method,
        "steps": steps,
        "load_case": load.label(),
        "tensions_n": dict(load.tensions_n),
        "gravity_m_s2": load.gravity_m_s2,
    }
    details.update(buckling)
    details.update(twist.twist_details(q, fr.lengths_m, kin.R[-1], torsion))
    if external or design.tendons:
        details["tendons"] = tendon_details(model, load, q, planar, tendon_mu, kin)
    if why_numpy and external:
        details["backend_note"] = why_numpy
    details.update(fr.describe())
    return StaticResult(
        model="vp",
        converged=converged,
        disk_positions_m=disk_p,
        dofs=rep.x.size,
        wall_time_s=wall,
        iterations=total_it,
        residual=rep.residual,
        message=message,
        curvatures_per_m=np.array(q[:, :2], dtype=float),
        contact_forces_n=(
            kern.contact_forces_on_rods(info) if kern is not None else _contact_forces_on_rods(model, info)
        ),
        details=details,
        backend=_backend.record(opts.backend, "numba" if kern is not None else "numpy", why_numpy),
        warnings=tuple(warns),
    )


#: Relative change of the contact magnitudes in the last of the fixed friction iterations above
#: which the statics measure the distance to the friction fixed point (a re-solve in tolerance
#: mode).  The paper's 6 iterations stay below it on the paper's cases up to mu = 0.5 (largest
#: measured: 8.7e-5, rod 2-2 30 N, mu 0.5, a 0.001 mm tip gap).
FIXED_POINT_RECHECK = 1e-4
#: Tip distance (mm) from the friction fixed point above which the fixed iterations warn.
FIXED_POINT_WARN_MM = 1e-3


def _fixed_point_check(design, load: BoundLoad, opts: VPOptions, q, tip_m, info) -> tuple[dict, list[str]]:
    """How far the paper's fixed friction iterations (``Friction.tol`` None: the documented
    semantics, 6 in the paper) stopped from the friction fixed point.  The relative change of the
    contact magnitudes in the last iteration (infinite after a single one: friction never acted);
    above :data:`FIXED_POINT_RECHECK`, the tolerance-mode solve from this answer gives the tip
    distance (mm) and a warning above :data:`FIXED_POINT_WARN_MM`."""
    fric = opts.friction
    if fric.tol is not None or fric.mu == 0 or info is None:
        return {}, []
    rel = 0.0
    for r in info.rods:
        if r.disks.size == 0:
            continue
        rel = max(rel, checks.relative_change(r.history_n))
    out = {"iterations": fric.iterations, "last_relative_change": rel, "checked": bool(rel > FIXED_POINT_RECHECK)}
    if rel <= FIXED_POINT_RECHECK:
        return out, []
    ref_opts = dataclasses.replace(
        opts, friction=dataclasses.replace(fric, tol=1e-10), two_step=False, raise_on_failure=False
    )
    ref = _solve(design, load, ref_opts, q)
    its = f"the {fric.iterations} fixed friction iteration(s) (Friction.iterations, Sec. 6.2)"
    if not ref.converged:
        out["reference"] = ref.message
        return out, [
            f"{its} changed the contact forces by {rel:.3g} (relative) in the last one, and the solve to the "
            f"friction fixed point (Friction.tol = 1e-10) failed: {ref.message}"
        ]
    gap = float(np.linalg.norm(np.asarray(tip_m) - ref.tip_position_m)) * 1e3
    n_ref = max((v["iterations"] for v in ref.details["contact_forces"].values()), default=0)
    out["tip_gap_mm"] = gap
    out["fixed_point_iterations"] = n_ref
    if gap <= FIXED_POINT_WARN_MM:
        return out, []
    return out, [
        f"{its} stopped {gap:.3g} mm (tip) from the friction fixed point (last relative change of the contact "
        f"forces {rel:.3g}; Friction.tol = 1e-10 reaches it in {n_ref} iterations): this answer is not a "
        "friction equilibrium; set Friction.tol or more iterations"
    ]
