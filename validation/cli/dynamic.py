"""``vpfea dynamic``: time response of the VP model (Secs. 6.1, 6.3): fixed-step Newmark or solve_ivp;
of the rods reference (``--model rods``, :func:`validation.cli._rods.run_dynamic`: its own fixed-step
implicit integrator, step ``--dt``; the VP's integrator flags are refused there)."""

from __future__ import annotations

import argparse
import csv
import sys

from . import limits
from .common import (
    CLIError,
    add_common,
    check_output_file,
    emit,
    emit_cases,
    load_robot,
    nonneg_float,
    positive_float,
    positive_int,
    tension_pair,
)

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
        metavar="ROD=N",
        type=tension_pair,
        action="append",
        default=[],
        help="rod tension step at t=0 in newtons (repeatable; adds to / overrides the case)",
    )
    p.add_argument(
        "--tension-csv",
        metavar="FILE",
        default=None,
        help="sampled tensions: CSV with a header 't_s,<rod>,...' (s, N), linear in between",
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
        type=float,
        default=None,
        metavar="R",
        help=f"newmark: spectral radius at infinite step, 1 = no numerical dissipation (default {d['rho_inf']:g})",
    )
    p.add_argument(
        "--period-tol",
        type=positive_float,
        default=None,
        metavar="E",
        help=f"newmark: period error of the lowest mode that sets the step (default {d['period_tol']:g})",
    )
    p.add_argument(
        "--rtol",
        type=positive_float,
        default=None,
        help=f"relative tolerance (default {d['rtol']:g}, as ode45; solve_ivp methods only)",
    )
    p.add_argument(
        "--atol",
        type=positive_float,
        default=None,
        help="absolute tolerance on curvatures (1/m) and rates (1/(m s)) (default rtol x 1e-3 = 1e-6, as ode45)",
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
    p.add_argument("--out", metavar="FILE", default=None, help="write the response to FILE.npz or FILE.csv")
    add_model_args(p, "dynamics")
    p.set_defaults(handler=run)


def _read_tension_csv(path: str):
    from vp_model.dynamics.simulation import TensionInput

    try:
        with open(path, newline="") as fh:
            rows = list(csv.reader(fh))
    except OSError as exc:
        raise CLIError(f"--tension-csv {path}: {exc.strerror}") from None
    if len(rows) < 3 or not rows[0] or rows[0][0].strip() != "t_s":
        raise CLIError(f"--tension-csv {path}: expected a header 't_s,<rod>,...' and at least two rows")
    head = [h.strip() for h in rows[0]]
    try:
        data = [[float(v) for v in r] for r in rows[1:] if r]
    except ValueError as exc:
        raise CLIError(f"--tension-csv {path}: {exc}") from None
    if any(len(r) != len(head) for r in data):
        raise CLIError(f"--tension-csv {path}: every row needs {len(head)} values")
    try:
        return TensionInput.sampled([r[0] for r in data], {h: [r[i] for r in data] for i, h in enumerate(head) if i})
    except ValueError as exc:
        raise CLIError(f"--tension-csv {path}: {exc}") from None


#: fewer output samples per period of the lowest mode than this and the summary statistics
#: (mean, peak-to-peak, FFT peak) are flagged as unreliable
MIN_SAMPLES_PER_PERIOD = 10


def _lowest_frequency_hz(spec, design, load, opts) -> float:
    """The linearised lowest natural frequency (Hz) about the rest state (a few ms), or NaN."""
    try:
        m = spec.solve_modes(design, load, 1, opts)
    except Exception:  # the estimate only guards the inputs; the run reports its own failures
        return float("nan")
    return float(m.frequencies_hz[0]) if len(m.frequencies_hz) else float("nan")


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
    """The tension input bound to the design (:class:`vp_model.loadcase.BoundTension`)."""
    from vp_model.loadcase import BoundTension

    if args.tension_csv:
        if load.tensions_n:
            raise CLIError("--tension-csv replaces the case's and --tension's step; give one of them")
        try:
            return _read_tension_csv(args.tension_csv).bind(design)
        except ValueError as exc:
            raise CLIError(f"--tension-csv {args.tension_csv}: {exc}") from None
    if args.ramp > 0:
        return BoundTension.ramp_of(load, args.ramp)
    return BoundTension.step_of(load)


def run(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from vp_model.dynamics.simulation import NewtonConvergenceError, SingularMassError

    from .common import load_case_from_args, named_case
    from .models import check_resources, model_adapter

    if args.list_cases:
        emit_cases(args, dynamic=True)
        return 0
    check_output_file(args.out, "--out", (".npz", ".csv"))
    design = load_robot(args)
    load = load_case_from_args(args, design, dynamic=True)  # the one check of the rod names
    case = named_case(args, dynamic=True)
    start = args.start or (case.start if case is not None else "equilibrium")
    tension = _tension_input(args, design, load)
    spec, opts = model_adapter(args)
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
    if not (0.0 <= run_kw["rho_inf"] <= 1.0):
        raise CLIError(f"--rho-inf must be in [0, 1], got {run_kw['rho_inf']!r}")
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
    payload["warnings"] = sampling_warnings(args.dt_out, f1)
    payload["defaults"] = spec.cli_adapter().defaults_used(args, opts)
    payload["defaults"].update(integrator_defaults(args, run_kw))
    if args.out:
        payload["out"] = {"path": str(args.out), "format": res.save(args.out)}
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
