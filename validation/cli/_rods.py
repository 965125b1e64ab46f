"""``--model rods`` for ``vpfea static``, ``vpfea modes`` and ``vpfea dynamic``: the exact
multi-backbone Kirchhoff-rod reference.

Flags of every command: ``--holes free|tied``, ``--tension-at actuator|plate``, ``--mu`` (shared
with the VP; the reference's default is frictionless), ``--rod-method`` and
``--steps-per-spacing`` (shooting) / ``--rod-elements`` (energy method), which set the static
solve (and the equilibrium the modes and transients start from).

Flags of ``modes`` and ``dynamic`` only (the director model of the dynamics; ``vpfea static``
refuses them): ``--dyn-elements N`` (elements per disk spacing), ``--rod-control
force|displacement`` (the tension a dead load of the actuator, or the rod length behind the base
held), ``--rayleigh-alpha`` (1/s) and ``--rayleigh-beta`` (s) (Rayleigh damping C = alpha M +
beta K, none by default), ``--actuator-mass`` (kg, moving with each rod behind the base).

:func:`run_dynamic` is ``vpfea dynamic --model rods`` (called by :mod:`.dynamic` once the load,
the tension input and the start are read): the VP's integrator flags do not apply and are
refused there, ``--dt`` (the fixed time step, s) is the rods' own.
"""

from __future__ import annotations

import argparse
import sys

from .common import CLIError, nonneg_float, number_in, positive_int

#: flag dest -> RodsOptions field of the dynamics / modes flags (refused by ``vpfea static``)
DYNAMIC_FLAGS = {
    "dyn_elements": "dyn_elements_per_spacing",
    "rod_control": "rod_control",
    "rayleigh_alpha": "rayleigh_alpha_per_s",
    "rayleigh_beta": "rayleigh_beta_s",
    "actuator_mass": "actuator_mass_kg",
}
#: RodsOptions field -> its flag (for errors from the library)
FIELD_FLAGS = {
    "holes": "--holes",
    "tension_at": "--tension-at",
    "mu": "--mu",
    "method": "--rod-method",
    "steps_per_spacing": "--steps-per-spacing",
    "elements_per_spacing": "--rod-elements",
    "friction_regularization_m": "--friction-regularization",
    "dyn_elements_per_spacing": "--dyn-elements",
    "rod_control": "--rod-control",
    "rayleigh_alpha_per_s": "--rayleigh-alpha",
    "rayleigh_beta_s": "--rayleigh-beta",
    "actuator_mass_kg": "--actuator-mass",
    "dt_s": "--dt",
    "dt_out": "--dt-out",
    "t_end_s": "--t-end",
    "start": "--start",
    "n_modes": "--n-modes",
    "tension": "--tension",
    "tensions_n": "--tension",
}


def add_args(group) -> None:
    from validation.registry import source_defaults

    d = source_defaults("fea_reference.rods.options", "RodsOptions")  # without importing the solver
    HOLE_MODELS, METHODS, TENSION_READINGS = d.HOLE_MODELS, d.METHODS, d.TENSION_READINGS
    group.add_argument(
        "--holes",
        choices=HOLE_MODELS,
        default=None,
        help=f"rods: how a rod passes a disk hole: free slope (default {d.holes}) or tied along "
        "the disk normal (the VP's assumption)",
    )
    group.add_argument(
        "--tension-at",
        choices=TENSION_READINGS,
        default=None,
        help=f"rods: where T acts: the actuator behind the base guide (default {d.tension_at}) or "
        "the rod's axial force just in front of the plate",
    )
    group.add_argument(
        "--mu",
        type=number_in(0.0, 10.0),
        default=None,
        help="friction coefficient at the holes (rods default 0: frictionless)",
    )
    group.add_argument(
        "--rod-method", choices=METHODS, default=None, help=f"rods: solution method (default {d.method})"
    )
    group.add_argument(
        "--steps-per-spacing",
        type=positive_int,
        default=None,
        metavar="N",
        help=f"rods, shooting: integration steps per disk spacing (default {d.steps_per_spacing})",
    )
    group.add_argument(
        "--rod-elements",
        type=positive_int,
        default=None,
        metavar="N",
        help=f"rods, energy method: elements per disk spacing (default {d.elements_per_spacing})",
    )
    group.add_argument(
        "--friction-regularization",
        type=number_in(0.0, 1.0, lo_open=True, unit=" m"),
        default=None,
        metavar="M",
        help=f"rods: sliding displacement (m) of the tanh-regularised Coulomb law (default "
        f"{d.friction_regularization_m:g})",
    )
    _add_dynamic_args(group, d)


def _add_dynamic_args(group, d) -> None:
    """The director model's flags (modes and dynamics)."""
    controls = getattr(d, "ROD_CONTROLS", ("force", "displacement"))
    group.add_argument(
        "--dyn-elements",
        type=positive_int,
        default=None,
        metavar="N",
        help=f"rods, modes/dynamic: elements per disk spacing of the director model (default "
        f"{getattr(d, 'dyn_elements_per_spacing', 4)})",
    )
    group.add_argument(
        "--rod-control",
        choices=controls,
        default=None,
        help=f"rods, modes/dynamic: 'force', T a dead load of the actuator (default "
        f"{getattr(d, 'rod_control', 'force')}), or 'displacement', the rod length behind the base held "
        "(a position-controlled actuator)",
    )
    group.add_argument(
        "--rayleigh-alpha",
        type=nonneg_float,
        default=None,
        metavar="PER_S",
        help="rods, modes/dynamic: Rayleigh damping C = alpha M + beta K, alpha in 1/s (default 0: undamped)",
    )
    group.add_argument(
        "--rayleigh-beta",
        type=nonneg_float,
        default=None,
        metavar="S",
        help="rods, modes/dynamic: Rayleigh damping beta in s (default 0: undamped)",
    )
    group.add_argument(
        "--actuator-mass",
        type=nonneg_float,
        default=None,
        metavar="KG",
        help="rods, modes/dynamic: mass moving with each rod behind the base (kg, default 0)",
    )


#: the director model's defaults stated in the ``"defaults"`` block of modes and dynamic
DYNAMIC_REASONS = {
    "rod_control": "T is a dead load of the actuator (a force-controlled actuator, as the paper's); "
    "--rod-control displacement holds the rod length behind the base instead",
    "damping": "undamped, as the paper's runs: Rayleigh damping only when --rayleigh-alpha / --rayleigh-beta ask",
    "dyn_elements": "elements per disk spacing of the director model (second order): f1 within about 0.1 % of "
    "the converged value on the paper's robot (RodsOptions.dyn_elements_per_spacing)",
}


def defaults_used(args: argparse.Namespace, options=None) -> dict:
    """The consequential defaults left in place (value, flag, reason); ``options`` (the
    RodsOptions the command runs with) is accepted for the VP adapter's signature."""
    out = {}
    if args.holes is None:
        out["holes"] = {
            "value": "free",
            "flag": "--holes",
            "reason": "a 1.04 mm rod in a 1.75 mm by 2 mm hole can tilt about 0.35 rad: its slope is free",
        }
    if args.tension_at is None:
        out["tension_at"] = {
            "value": "actuator",
            "flag": "--tension-at",
            "reason": "T is the actuator force behind the base guide",
        }
    if getattr(args, "command", None) not in ("modes", "dynamic"):
        return out
    opts = options if options is not None else options_from_args(args)
    if args.rod_control is None:
        out["rod_control"] = {
            "value": getattr(opts, "rod_control", "force"),
            "flag": "--rod-control",
            "reason": DYNAMIC_REASONS["rod_control"],
        }
    if args.rayleigh_alpha is None and args.rayleigh_beta is None:
        out["damping"] = {"value": "none", "flag": "--rayleigh-alpha", "reason": DYNAMIC_REASONS["damping"]}
    if args.dyn_elements is None:
        out["dyn_elements"] = {
            "value": getattr(opts, "dyn_elements_per_spacing", None),
            "flag": "--dyn-elements",
            "reason": DYNAMIC_REASONS["dyn_elements"],
        }
    return out


def options_from_args(args: argparse.Namespace):
    from fea_reference.rods import RodsOptions
    from vp_model.results import InputError

    if getattr(args, "command", None) == "static":
        for dest in DYNAMIC_FLAGS:
            if getattr(args, dest, None) is not None:
                flag = "--" + dest.replace("_", "-")
                raise CLIError(
                    f"{flag} applies to vpfea modes and vpfea dynamic (the rods' director model), not static"
                )
    kw = {DYNAMIC_FLAGS[k]: v for k in DYNAMIC_FLAGS if (v := getattr(args, k, None)) is not None}
    for flag, field in (
        ("holes", "holes"),
        ("tension_at", "tension_at"),
        ("mu", "mu"),
        ("rod_method", "method"),
        ("steps_per_spacing", "steps_per_spacing"),
        ("rod_elements", "elements_per_spacing"),
        ("friction_regularization", "friction_regularization_m"),
    ):
        v = getattr(args, flag, None)
        if v is not None:
            kw[field] = v
    try:
        return RodsOptions(**kw)
    except InputError as exc:
        raise CLIError(_named(exc)) from None
    except (TypeError, ValueError) as exc:  # TypeError: a field this RodsOptions does not have yet
        raise CLIError(str(exc)) from None


def _named(exc) -> str:
    """An InputError's message prefixed with the flag of its field (if there is one)."""
    flag = FIELD_FLAGS.get(getattr(exc, "field", None) or "")
    return f"{flag}: {exc}" if flag and not str(exc).startswith(flag) else str(exc)


# --- vpfea dynamic --model rods -------------------------------------------------------------------

#: dest -> why: the flags of ``vpfea dynamic`` that only the VP's integrators read
VP_ONLY_DYNAMIC_FLAGS = {
    "method": "the rods integrate with their own fixed-step implicit scheme (step: --dt)",
    "rho_inf": "a Newmark (VP) setting; the rods' scheme has no numerical dissipation to set",
    "period_tol": "sets the VP's Newmark step; the rods' step is --dt",
    "rtol": "an error-controlled (solve_ivp) tolerance of the VP; the rods take a fixed step (--dt)",
    "atol": "an error-controlled (solve_ivp) tolerance of the VP; the rods take a fixed step (--dt)",
    "d_sat": "the saturation velocity of the VP's friction law, Eq. (45)",
    "no_jac": "a solve_ivp setting of the VP",
}


def refuse_vp_dynamic_flags(args: argparse.Namespace) -> None:
    """Refuse, naming it, a VP integrator flag given with ``--model rods``."""
    parser = getattr(args, "_parser", None)
    for dest, why in VP_ONLY_DYNAMIC_FLAGS.items():
        default = parser.get_default(dest) if parser is not None else None
        if getattr(args, dest, default) != default:
            flag = "--" + dest.replace("_", "-")
            raise CLIError(f"{flag} does not apply to --model rods ({why})")


def run_defaults() -> dict:
    """The defaults of :func:`fea_reference.rods.simulate`'s keywords (dt_s, dt_out, start, ...)."""
    import inspect

    from fea_reference.rods import simulate

    return {
        k: p.default
        for k, p in inspect.signature(simulate).parameters.items()
        if p.default is not inspect.Parameter.empty
    }


def run_dynamic(args: argparse.Namespace, design, load, tension, start: str, spec, opts, fft_disk: int) -> int:
    """``vpfea dynamic --model rods``: the transient, its summary (the VP's JSON fields), ``--out``."""
    from vp_model.results import InputError

    from . import limits
    from .common import emit
    from .dynamic import sampling_warnings

    dt_default = run_defaults().get("dt_s", 1e-3) if args.dt is None else None
    dt = args.dt if args.dt is not None else dt_default
    if dt > args.t_end:
        raise CLIError(f"--dt {dt:g} s is longer than --t-end {args.t_end:g} s")
    if dt > args.dt_out * (1 + 1e-12):
        raise CLIError(f"--dt {dt:g} s is longer than the output spacing --dt-out {args.dt_out:g} s")
    limits.check_dynamic(args.t_end, args.dt_out, design.n_disks, 0)
    if args.t_end / dt > limits.MAX_NEWMARK_STEPS:
        raise CLIError(
            f"--dt {dt:g}: {args.t_end / dt:.3g} time steps over {args.t_end:g} s "
            f"(limit {limits.MAX_NEWMARK_STEPS:.0e})"
        )
    if not args.json:
        print(
            f"vpfea dynamic: rods, {load.label()} ({tension.kind}), start {start}, dt={dt:g} s, "
            f"t_end={args.t_end:g} s ...",
            file=sys.stderr,
        )
    try:
        res = spec.simulate(
            design, load, args.t_end, options=opts, tension=tension, start=start, dt_s=dt, dt_out=args.dt_out
        )
    except InputError as exc:
        raise CLIError(_named(exc)) from None
    payload = res.summary(fft_disk=fft_disk)
    payload["case"] = load.label()
    payload["start"] = start
    payload["dt_s"] = dt
    payload["dt_out_s"] = args.dt_out
    f1 = payload.get("fft_refined_hz", float("nan"))
    payload["warnings"] = sampling_warnings(args.dt_out, f1) if f1 == f1 else []
    payload["defaults"] = defaults_used(args, opts)
    if args.dt is None:
        payload["defaults"]["dt"] = {
            "value": dt_default,
            "flag": "--dt",
            "reason": "the rods' fixed time step (fea_reference.rods.simulate's default)",
        }
    if args.out:
        from .common import write_atomic

        payload["out"] = {"path": str(args.out), "format": write_atomic(args.out, res.save)}
    emit(args, payload, _human(res, payload, load, fft_disk, args))
    return 0 if res.success else 1


def _human(res, payload: dict, load, fft_disk: int, args) -> str:
    tip = res.tip_x_stats()
    ss = res.steady_state_disk_positions_m()[-1] * 1e3
    en = payload["energy_j"]
    human = (
        f"rods dynamic, {load.label()}: success={res.success} method={res.method} steps={res.steps} "
        f"newton iterations={res.newton_iterations}\n"
        f"wall time {res.wall_time_s:.3f} s for {res.t_end_s:g} s simulated (real-time factor "
        f"{res.real_time_factor:.3f}); dofs {res.dofs}\n"
        f"tip x: mean {tip['mean_m'] * 1e3:.4f} mm, peak-to-peak {tip['peak_to_peak_m'] * 1e3:.4f} mm; "
        f"steady-state tip (mm) x={ss[0]:.4f} y={ss[1]:.4f} z={ss[2]:.4f}\n"
        f"energy balance: max |error| {en['max_abs_balance_error']:.3g} J, "
        f"{en['max_abs_balance_relative']:.3g} of the energy that flowed ({en['balance_scale']:.3g} J)"
    )
    if "fft_peak_hz" in payload:
        human += (
            f"\nFFT of disk {fft_disk} x: peak {payload['fft_peak_hz']:.4f} Hz +- "
            f"{payload['fft_uncertainty_hz']:.4f} Hz (bin {payload['fft_bin_hz']:.6f} Hz, record "
            f"{payload['fft_record_s']:g} s); sine fit {payload['fft_refined_hz']:.4f} Hz"
        )
    if args.out:
        human += f"\nwrote {args.out}"
    for w in payload["warnings"]:
        human += f"\nwarning: {w}"
    for k, v in payload["defaults"].items():
        human += f"\ndefault {k} = {v['value']} ({v['flag']}): {v['reason']}"
    if not res.success:
        human += f"\n{res.message}"
    return human
