"""``vpfea dynamic``: time response of the VP model (Secs. 6.1, 6.3): fixed-step Newmark or solve_ivp."""

from __future__ import annotations

import argparse
import csv
import sys

from . import limits
from .common import (CLIError, add_common, check_output_file, emit, emit_cases, load_robot, nonneg_float,
                     positive_float, positive_int, tension_pair)


def add_parser(sub) -> None:
    from vp_model.dynamics.simulation import METHODS, START_RULES

    from . import _vp

    p = sub.add_parser("dynamic", help="VP time response (steps, ramps or sampled tensions)",
                       description="Time response of the virtual-power model, Eqs. (53)-(58), integrated "
                                   "with the fixed-step Newmark / generalised-alpha solver (default) or "
                                   "scipy.integrate.solve_ivp.")
    add_common(p)
    p.add_argument("--case", metavar="NAME", default=None,
                   help="a dynamic case of Sec. 6.3 (zero-actuation, rod11-10N, rod22-10N; see --list-cases); "
                        "default zero-actuation unless --tension is given")
    p.add_argument("--list-cases", action="store_true", help="list the dynamic cases and exit")
    p.add_argument("--tension", metavar="ROD=N", type=tension_pair, action="append", default=[],
                   help="rod tension step at t=0 in newtons (repeatable; adds to / overrides the case)")
    p.add_argument("--tension-csv", metavar="FILE", default=None,
                   help="sampled tensions: CSV with a header 't_s,<rod>,...' (s, N), linear in between")
    p.add_argument("--ramp", metavar="SECONDS", type=nonneg_float, default=0.0,
                   help="ramp the tensions from 0 over this time instead of a step (default 0: step)")
    p.add_argument("--gravity", metavar="M_PER_S2", type=nonneg_float, default=None,
                   help="gravitational acceleration (m/s^2, default 9.81; 0 switches gravity off)")
    p.add_argument("--t-end", type=positive_float, default=2.56, metavar="S",
                   help="end time (s, default 2.56: the paper's FFT record)")
    p.add_argument("--method", choices=list(METHODS), default="newmark",
                   help="'newmark' (default: fixed-step implicit trapezoidal / generalised-alpha, step from mode "
                        "1's period error; Fig. 8's mean and peak-to-peak tip x within 0.1 %% of a tight reference) "
                        "or a solve_ivp method (RK45 is the paper's ode45 analogue; Radau for stiff settings)")
    p.add_argument("--rho-inf", type=float, default=1.0, metavar="R",
                   help="newmark: spectral radius at infinite step, 1 = no numerical dissipation (default 1)")
    p.add_argument("--period-tol", type=positive_float, default=1e-3, metavar="E",
                   help="newmark: period error of the lowest mode that sets the step (default 1e-3)")
    p.add_argument("--rtol", type=positive_float, default=1e-3, help="relative tolerance (default 1e-3, as ode45; solve_ivp methods only)")
    p.add_argument("--atol", type=positive_float, default=1e-6,
                   help="absolute tolerance on curvatures (1/m) and rates (1/(m s)) (default 1e-6, as ode45)")
    p.add_argument("--start", choices=list(START_RULES), default=None,
                   help="initial state: straight, or the zero-actuation equilibrium (default: the case's)")
    p.add_argument("--dt-out", type=positive_float, default=1e-3, metavar="S",
                   help="output sample spacing (s, default 1e-3)")
    p.add_argument("--d-sat", type=positive_float, default=None, metavar="M_PER_S",
                   help="saturation velocity of the friction law, Eq. (45) (m/s, default 0.05)")
    p.add_argument("--fft-disk", type=positive_int, default=None, metavar="N",
                   help="disk whose x displacement is Fourier transformed (default the tip disk)")
    p.add_argument("--no-jac", action="store_true",
                   help="let solve_ivp estimate the Jacobian by finite differences (implicit methods)")
    p.add_argument("--out", metavar="FILE", default=None, help="write the response to FILE.npz or FILE.csv")
    _vp.add_args(p.add_argument_group("vp model options"))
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


def _lowest_frequency_hz(design, load, opts) -> float:
    """The linearised lowest natural frequency (Hz) about the rest state (a few ms), or NaN."""
    from vp_model import solve_modes

    try:
        m = solve_modes(design, load, 1, opts)
    except Exception:          # the estimate only guards the inputs; the run reports its own failures
        return float("nan")
    return float(m.frequencies_hz[0]) if len(m.frequencies_hz) else float("nan")


def sampling_warnings(dt_out: float, f1_hz: float) -> list[str]:
    """Say so when the output is too coarse for the motion (aliased mean, peak-to-peak, FFT)."""
    if not (f1_hz > 0):
        return []
    per = 1.0 / (f1_hz * dt_out)
    if per >= MIN_SAMPLES_PER_PERIOD:
        return []
    return [f"--dt-out {dt_out:g} s gives {per:.2g} samples per period of the lowest mode ({f1_hz:.3g} Hz; "
            f"fewer than {MIN_SAMPLES_PER_PERIOD}): the mean, peak-to-peak and FFT peak of the output are "
            "aliased, not the motion's"]


def run(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from vp_model.dynamics.simulation import NewtonConvergenceError, SingularMassError, TensionInput, simulate
    from vp_model.loadcase import LoadCase

    from validation.cases import get_case, list_cases

    from . import _vp

    if args.list_cases:
        emit_cases(args, dynamic=True)
        return 0
    check_output_file(args.out, "--out", (".npz", ".csv"))
    design = load_robot(args)
    name = args.case or ("zero-actuation" if not (args.tension or args.tension_csv) else "")
    if name:
        try:
            case = get_case(name, dynamic=True)
        except KeyError as exc:
            raise CLIError(f"--case: {exc.args[0]}") from None
        tensions, start = dict(case.load.tensions_n), case.start
    else:
        tensions, start = {}, "equilibrium"
    seen = set()
    for rod, val in args.tension:
        if rod in seen:
            raise CLIError(f"--tension: rod {rod} given more than once")
        seen.add(rod)
        if tensions.get(rod) != val:
            name = ""              # the case's tensions changed: not the named case any more
        tensions[rod] = val
    if args.gravity is not None and args.gravity != 9.81:
        name = ""
    if args.start:
        start = args.start
    gravity = 9.81 if args.gravity is None else args.gravity
    try:
        load = LoadCase(tensions_n=tensions, gravity_m_s2=gravity, name=name)
        load.tension_vector(design)
    except ValueError as exc:
        raise CLIError(f"--tension: {exc}") from None
    if args.tension_csv:
        if tensions:
            raise CLIError("--tension-csv replaces the case's and --tension's step; give one of them")
        tension = _read_tension_csv(args.tension_csv)
    elif args.ramp > 0:
        tension = TensionInput.ramp(tensions, args.ramp)
    else:
        tension = TensionInput.step(tensions)
    if args.contact != "direct":
        raise CLIError("--contact iterative is a statics option; dynamics uses the closed-form contact solve "
                       "(it must be complex-step differentiable for the Jacobian)")
    opts = _vp.options_from_args(args)
    if args.d_sat is not None:
        opts = replace(opts, friction=replace(opts.friction, d_sat_m_s=args.d_sat))
    fft_disk = args.fft_disk or design.n_disks
    if fft_disk > design.n_disks:
        raise CLIError(f"--fft-disk must be between 1 and {design.n_disks}, got {fft_disk}")
    if not (0.0 <= args.rho_inf <= 1.0):
        raise CLIError(f"--rho-inf must be in [0, 1], got {args.rho_inf!r}")
    limits.check_vp(design, opts.subsegments)
    limits.check_dynamic(args.t_end, args.dt_out, design.n_disks, 2 * opts.subsegments * design.n_disks)
    f1 = _lowest_frequency_hz(design, load, opts)
    if args.method == "newmark":
        limits.check_newmark_steps(args.t_end, f1, args.period_tol)
    if not args.json:
        print(f"vpfea dynamic: {load.label()} ({tension.kind}), start {start}, {args.method} rtol={args.rtol:g}, "
              f"t_end={args.t_end:g} s ...", file=sys.stderr)
    try:
        res = simulate(design, load, args.t_end, tension=tension, method=args.method, rtol=args.rtol,
                       atol=args.atol, options=opts, start=start, dt_out=args.dt_out,
                       jac=not args.no_jac, rho_inf=args.rho_inf, period_tol=args.period_tol)
    except SingularMassError as exc:
        raise CLIError(f"--wire: {exc}") from None
    except NewtonConvergenceError as exc:
        print(f"vpfea dynamic: {exc}", file=sys.stderr)
        return 1
    payload = res.summary(fft_disk=fft_disk)
    payload["case"] = load.label()
    payload["warnings"] = sampling_warnings(args.dt_out, f1)
    payload["defaults"] = _vp.defaults_used(args)
    if args.method == "newmark":
        payload["defaults"]["method"] = {
            "value": "newmark", "flag": "--method",
            "reason": f"fixed-step trapezoidal rule, step from a {args.period_tol:g} period error of the lowest mode; "
                      "higher modes alias (they keep amplitude but at wrong frequencies); error-controlled "
                      "solve_ivp methods are 10-50x slower here"}
    if args.out:
        payload["out"] = {"path": str(args.out), "format": res.save(args.out)}
    tip = res.tip_x_stats()
    ss = res.steady_state_disk_positions_m()[-1] * 1e3
    human = (f"vp dynamic, {load.label()}: success={res.success} method={res.method} "
             f"steps={res.steps} nfev={res.nfev} njev={res.njev} nlu={res.nlu}\n"
             f"wall time {res.wall_time_s:.3f} s for {res.t_end_s:g} s simulated "
             f"(real-time factor {res.real_time_factor:.3f}); states {res.states}\n"
             f"tip x: mean {tip['mean_m'] * 1e3:.4f} mm, peak-to-peak {tip['peak_to_peak_m'] * 1e3:.4f} mm; "
             f"steady-state tip (mm) x={ss[0]:.4f} y={ss[1]:.4f} z={ss[2]:.4f}")
    if "fft_peak_hz" in payload:
        human += (f"\nFFT of disk {fft_disk} x: peak {payload['fft_peak_hz']:.4f} Hz +- "
                  f"{payload['fft_uncertainty_hz']:.4f} Hz (bin {payload['fft_bin_hz']:.6f} Hz, record "
                  f"{payload['fft_record_s']:g} s); sine fit {payload['fft_refined_hz']:.4f} Hz (parabolic {payload['fft_parabolic_hz']:.4f} Hz, biased off the grid)")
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
