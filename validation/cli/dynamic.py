"""``vpfea dynamic``: time response of the VP model (Secs. 6.1, 6.3): fixed-step Newmark or solve_ivp;
of the rods reference (``--model rods``, :func:`validation.cli._rods.run_dynamic`: its own fixed-step
implicit integrator, step ``--dt``; the VP's integrator flags are refused there)."""

from __future__ import annotations

import argparse
import sys

from . import limits
from .common import (
    CLIError,
    add_common,
    add_force_arg,
    check_output_file,
    check_overwrite,
    emit,
    load_robot,
    nonneg_float,
    number_in,
    positive_float,
    positive_int,
    write_atomic,
)
from .loads import emit_cases, tension_pair
from .tension_csv import read_tension_csv

#: --period-tol above this leaves fewer than about 8 Newmark steps per period of mode 1, where
#: h = sqrt(12 tol) / omega_1 (the small-step period error of the trapezoidal rule) no longer holds
MAX_PERIOD_TOL = 0.05
#: --rtol: scipy raises a tolerance below 100 machine epsilons to it with a warning; above 0.1
#: the "solution" is not one
RTOL_RANGE = (1e-12, 0.1)
#: --atol (1/m, 1/(m s)): the prototype's curvatures are 0.1-10 1/m
MAX_ATOL = 1e-2

#: why each integrator default is what it is (the README's defaults table says the same)
INTEGRATOR_REASONS = {
    "method": "fixed-step trapezoidal rule (generalised-alpha), step from the period error of the lowest mode; "
    "higher modes alias (they keep amplitude but at wrong frequencies); error-controlled solve_ivp "
    "methods are 10-50x slower here",
    "rho_inf": "no numerical dissipation: the model has no damping and the integrator adds none",
    "period_tol": "a 1e-3 period error of mode 1 sets the step (about 2 ms for the prototype): Fig. 8's mean and "
    "peak-to-peak tip x within 0.1 % of a tight reference",
}


def integrator_defaults(args, run_kw: dict) -> dict:
    """The integrator defaults left in place (value, flag, reason) for the ``"defaults"`` block."""
    out = {}
    keys = ("method", "rho_inf", "period_tol") if run_kw["method"] == "newmark" else ("method",)
    for k in keys:
        if getattr(args, k) is None:
            out[k] = {"value": run_kw[k], "flag": "--" + k.replace("_", "-"), "reason": INTEGRATOR_REASONS[k]}
    return out


def _run_defaults() -> dict:
    """The integrator defaults: those of :func:`vp_model.dynamics.simulation.simulate`'s signature
    (:data:`vp_model.dynamics.simulation.RUN_DEFAULTS`)."""
    from vp_model.dynamics.simulation import RUN_DEFAULTS

    return dict(RUN_DEFAULTS)


def add_parser(sub) -> None:
    from vp_model.dynamics.simulation import METHODS, START_RULES

    from .models import add_model_args

    d = _run_defaults()
    p = sub.add_parser(
        "dynamic",
        help="time response (steps, ramps or sampled tensions): VP or rods reference",
        description="Time response of the virtual-power model, Eqs. (53)-(58), integrated "
        "with the fixed-step Newmark / generalised-alpha solver (default) or "
        "scipy.integrate.solve_ivp; with --model rods, of the rods reference (its implicit "
        "fixed-step integrator, step --dt).",
    )
    add_common(p)
    p.add_argument(
        "--case",
        metavar="NAME",
        default=None,
        help="a dynamic case of Sec. 6.3 (zero-actuation, rod11-10N, rod22-10N; see --list-cases); "
        "default zero-actuation unless --tension is given",
    )
    p.add_argument("--list-cases", action="store_true", help="list the dynamic cases and exit")
    p.add_argument(
        "--tension",
        metavar="NAME=N",
        type=tension_pair,
        action="append",
        default=[],
        help="rod or tendon tension step at t=0 in newtons (repeatable; adds to / overrides the case)",
    )
    p.add_argument(
        "--tension-csv",
        metavar="FILE",
        default=None,
        help="sampled tensions: CSV with a header 't_s,<rod>,...' (s, N), comma-separated, times from 0 "
        "increasing, each rod once, linear in between and held outside; an all-zero file is the "
        "zero-actuation run (as no tension at all)",
    )
    p.add_argument(
        "--ramp",
        metavar="SECONDS",
        type=nonneg_float,
        default=0.0,
        help="ramp the tensions from 0 over this time instead of a step (default 0: step)",
    )
    p.add_argument(
        "--gravity",
        metavar="M_PER_S2",
        type=nonneg_float,
        default=None,
        help="gravitational acceleration (m/s^2, default 9.81; 0 switches gravity off)",
    )
    p.add_argument(
        "--t-end",
        type=positive_float,
        default=d["t_end_s"],
        metavar="S",
        help=f"end time (s, default {d['t_end_s']:g}: the paper's FFT record)",
    )
    p.add_argument(
        "--method",
        choices=list(METHODS),
        default=None,
        help=f"integrator (default {d['method']}): 'newmark', the fixed-step implicit trapezoidal / "
        "generalised-alpha, step from mode 1's period error (Fig. 8's mean and peak-to-peak tip x "
        "within 0.1 %% of a tight reference), or a solve_ivp method (RK45 is the paper's ode45 "
        "analogue; Radau for stiff settings)",
    )
    p.add_argument(
        "--rho-inf",
        type=number_in(0.0, 1.0),
        default=None,
        metavar="R",
        help=f"newmark: spectral radius at infinite step, 1 = no numerical dissipation (default {d['rho_inf']:g})",
    )
    p.add_argument(
        "--period-tol",
        type=number_in(0.0, MAX_PERIOD_TOL, lo_open=True),
        default=None,
        metavar="E",
        help=f"newmark: period error of the lowest mode that sets the step (default {d['period_tol']:g}, "
        f"at most {MAX_PERIOD_TOL:g}: about 8 steps per period of mode 1)",
    )
    p.add_argument(
        "--rtol",
        type=number_in(*RTOL_RANGE),
        default=None,
        help=f"relative tolerance (default {d['rtol']:g}, as ode45; solve_ivp methods only; "
        f"{RTOL_RANGE[0]:g} to {RTOL_RANGE[1]:g})",
    )
    p.add_argument(
        "--atol",
        type=number_in(0.0, MAX_ATOL, lo_open=True),
        default=None,
        help="absolute tolerance on curvatures (1/m) and rates (1/(m s)) (default rtol x 1e-3 = 1e-6, as ode45; "
        f"at most {MAX_ATOL:g})",
    )
    p.add_argument(
        "--start",
        choices=list(START_RULES),
        default=None,
        help="initial state: straight, or the zero-actuation equilibrium (default: the case's)",
    )
    p.add_argument(
        "--dt",
        type=positive_float,
        default=None,
        metavar="S",
        help="rods: the fixed time step (s, default fea_reference.rods.simulate's, 1 ms); the VP's "
        "Newmark step comes from --period-tol",
    )
    p.add_argument(
        "--dt-out",
        type=positive_float,
        default=d["dt_out"],
        metavar="S",
        help=f"output sample spacing (s, default {d['dt_out']:g})",
    )
    p.add_argument(
        "--d-sat",
        type=positive_float,
        default=None,
        metavar="M_PER_S",
        help="saturation velocity of the friction law, Eq. (45) (m/s, default 0.05)",
    )
    p.add_argument(
        "--fft-disk",
        type=positive_int,
        default=None,
        metavar="N",
        help="disk whose x displacement is Fourier transformed (default the tip disk)",
    )
    p.add_argument(
        "--no-jac",
        action="store_true",
        help="let solve_ivp estimate the Jacobian by finite differences (implicit methods)",
    )
    p.add_argument(
        "--out",
        metavar="FILE",
        default=None,
        help="write the response to FILE.npz or FILE.csv (exactly that name; an existing file is replaced only "
        "if vpfea wrote it, else give --force)",
    )
    add_force_arg(p, "--out file")
    add_model_args(p, "dynamics")
    p.set_defaults(handler=run)


#: fewer output samples per period of the lowest mode than this and the summary statistics
#: (mean, peak-to-peak, FFT peak) are flagged as unreliable
MIN_SAMPLES_PER_PERIOD = 10


def _lowest_frequency_hz(spec, design, load, opts) -> float:
    """The linearised lowest natural frequency (Hz) about the rest state (a few ms), or NaN.

    A load that keeps the robot in its plane gets the in-plane modes only (``planar=True``; a
    spatial load refuses it and gets both planes): on a fresh install the spatial modes would
    compile the spatial coupled kernel (36-64 s measured) for a number that only guards the
    sampling and the Newmark step count, and the out-of-plane twin of the lowest mode lies within
    1 % of the in-plane one (9.11 against 9.17 Hz on rod 1-1 10 N)."""
    from dataclasses import replace

    tries = (replace(opts, planar=True), opts) if getattr(opts, "planar", False) is None else (opts,)
    for o in tries:
        try:
            m = spec.solve_modes(design, load, 1, o)
        except Exception:  # noqa: BLE001 -- the estimate only guards the inputs; the run reports its own failures
            continue
        return float(m.frequencies_hz[0]) if len(m.frequencies_hz) else float("nan")
    return float("nan")


def sampling_warnings(dt_out: float, f1_hz: float) -> list[str]:
    """Say so when the output is too coarse for the motion (aliased mean, peak-to-peak, FFT)."""
    if not (f1_hz > 0):
        return []
    per = 1.0 / (f1_hz * dt_out)
    if per >= MIN_SAMPLES_PER_PERIOD:
        return []
    return [
        f"--dt-out {dt_out:g} s gives {per:.2g} samples per period of the lowest mode ({f1_hz:.3g} Hz; "
        f"fewer than {MIN_SAMPLES_PER_PERIOD}): the mean, peak-to-peak and FFT peak of the output are "
        "aliased, not the motion's"
    ]


def _tension_input(args, design, load):
    """(the tension input bound to the design, a :class:`vp_model.tension_input.BoundTension`; its label)."""
    from vp_model.tension_input import BoundTension

    if args.tension_csv:
        if load.tensions_n:
            raise CLIError("--tension-csv replaces the case's and --tension's step; give one of them")
        if args.ramp > 0:
            raise CLIError(f"--ramp {args.ramp:g} applies to a step (--case, --tension), not to --tension-csv")
        bound = read_tension_csv(args.tension_csv, design).bind(design)
        peaks = [f"{r} up to {m:g} N" for r, m in zip(design.rod_names, bound.max_abs) if m]
        if not peaks:
            return bound, f"zero actuation (all-zero --tension-csv {args.tension_csv})"
        return bound, f"tensions sampled from {args.tension_csv} ({', '.join(peaks)})"
    if args.ramp > 0:
        return BoundTension.ramp_of(load, args.ramp), load.label()
    return BoundTension.step_of(load), load.label()


def _labelled(load, label: str):
    """The bound load under ``label`` (what the text, the JSON and the rods path print as the case)."""
    from dataclasses import replace

    from vp_model.loadcase import BoundLoad

    return BoundLoad(load.design, replace(load.case, name=label), load.tensions, load.gravity, load.tendon_tensions)


def input_warnings(args, tension) -> list[str]:
    """Inputs accepted as given but worth a sentence."""
    out = []
    if args.ramp > args.t_end:
        out.append(
            f"--ramp {args.ramp:g} s is longer than --t-end {args.t_end:g} s: the tensions reach only "
            f"{100 * args.t_end / args.ramp:.3g} % of their value"
        )
    if (
        tension.kind == "samples"
        and tension.source.times_s[0] > 0
        and any(v[0] for v in tension.source.samples_n.values())
    ):
        out.append(
            f"--tension-csv starts at {tension.source.times_s[0]:g} s with nonzero tensions: they are held from "
            "t = 0 (a step at t = 0)"
        )
    return out


def run(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from vp_model.dynamics.simulation import NewtonConvergenceError, SingularMassError

    from .common import rodless_contact
    from .loads import load_case_from_args, named_case
    from .models import check_resources, model_adapter

    if args.list_cases:
        emit_cases(args, dynamic=True)
        return 0
    check_output_file(args.out, "--out", (".npz", ".csv"))
    check_overwrite(args.out, "--out", args.force)
    if args.dt_out > args.t_end:
        raise CLIError(f"--dt-out {args.dt_out:g} s must be <= --t-end {args.t_end:g} s (one output sample otherwise)")
    design = load_robot(args)
    load = load_case_from_args(args, design, dynamic=True)  # the one check of the rod names
    tension, label = _tension_input(args, design, load)
    load = _labelled(load, label)
    case = named_case(args, dynamic=True)
    if case is None and not tension.max_abs.any():  # an all-zero CSV: the zero-actuation run
        from validation.cases import get_case

        case = get_case("zero-actuation", dynamic=True)
    start = args.start or (case.start if case is not None else "equilibrium")
    spec, opts = model_adapter(args)
    spec.check_load(load, design)  # tendons or a tip load the model cannot take: refused before any work
    spec, opts, notes = rodless_contact(spec, design, opts)
    notes += input_warnings(args, tension)
    fft_disk = args.fft_disk or design.n_disks
    if fft_disk > design.n_disks:
        raise CLIError(f"--fft-disk must be between 1 and {design.n_disks}, got {fft_disk}")
    if spec.name == "rods":
        from . import _rods

        _rods.refuse_vp_dynamic_flags(args)
        return _rods.run_dynamic(args, design, load, tension, start, spec, opts, fft_disk)
    if args.dt is not None:
        raise CLIError("--dt applies to --model rods (the VP's Newmark step comes from --period-tol)")
    if opts.contact_method != "direct":
        raise CLIError(
            "--contact-solver iterative is a statics option; dynamics uses the closed-form contact solve "
            "(it must be complex-step differentiable for the Jacobian)"
        )
    if args.d_sat is not None:
        opts = replace(opts, friction=replace(opts.friction, d_sat_m_s=args.d_sat))
    d = _run_defaults()
    run_kw = {
        k: (d[k] if getattr(args, k) is None else getattr(args, k))
        for k in ("method", "rho_inf", "period_tol", "rtol", "atol")
    }
    method = run_kw["method"]
    check_resources(spec, opts, design)
    limits.check_dynamic(args.t_end, args.dt_out, design.n_disks, 2 * opts.subsegments * design.n_disks)
    f1 = _lowest_frequency_hz(spec, design, load, opts)
    if method == "newmark":
        limits.check_newmark_steps(args.t_end, f1, run_kw["period_tol"])
    if not args.json:
        print(
            f"vpfea dynamic: {load.label()} ({tension.kind}), start {start}, {method} rtol={run_kw['rtol']:g}, "
            f"t_end={args.t_end:g} s ...",
            file=sys.stderr,
        )
    try:
        res = spec.simulate(
            design,
            load,
            args.t_end,
            options=opts,
            tension=tension,
            start=start,
            dt_out=args.dt_out,
            jac=not args.no_jac,
            **run_kw,
        )
    except SingularMassError as exc:
        raise CLIError(f"--wire: {exc}") from None
    except NewtonConvergenceError as exc:
        print(f"vpfea dynamic: {exc}", file=sys.stderr)
        return 1
    payload = res.summary(fft_disk=fft_disk)
    payload["case"] = load.label()
    payload["warnings"] = list(payload.get("warnings", [])) + notes + sampling_warnings(args.dt_out, f1)
    payload["defaults"] = spec.cli_adapter().defaults_used(args, opts)
    payload["defaults"].update(integrator_defaults(args, run_kw))
    if args.out:
        payload["out"] = {"path": str(args.out), "format": write_atomic(args.out, res.save)}
    tip = res.tip_x_stats()
    ss = res.steady_state_disk_positions_m()[-1] * 1e3
    human = (
        f"vp dynamic, {load.label()}: success={res.success} method={res.method} "
        f"steps={res.steps} nfev={res.nfev} njev={res.njev} nlu={res.nlu}\n"
        f"wall time {res.wall_time_s:.3f} s for {res.t_end_s:g} s simulated "
        f"(real-time factor {res.real_time_factor:.3f}); states {res.states}\n"
        f"tip x: mean {tip['mean_m'] * 1e3:.4f} mm, peak-to-peak {tip['peak_to_peak_m'] * 1e3:.4f} mm; "
        f"steady-state tip (mm) x={ss[0]:.4f} y={ss[1]:.4f} z={ss[2]:.4f}"
    )
    if "fft_peak_hz" in payload:
        human += (
            f"\nFFT of disk {fft_disk} x: peak {payload['fft_peak_hz']:.4f} Hz +- "
            f"{payload['fft_uncertainty_hz']:.4f} Hz (bin {payload['fft_bin_hz']:.6f} Hz, record "
            f"{payload['fft_record_s']:g} s); sine fit {payload['fft_refined_hz']:.4f} Hz "
            f"(parabolic {payload['fft_parabolic_hz']:.4f} Hz, biased off the grid)"
        )
    if args.out:
        human += f"\nwrote {args.out}"
    for w in payload["warnings"]:
        human += f"\nwarning: {w}"
    for k, v in payload["defaults"].items():
        human += f"\ndefault {k} = {v['value']} ({v['flag']}): {v['reason']}"
    if not res.success:
        human += f"\n{res.message}"
    emit(args, payload, human)
    return 0 if res.success else 1
