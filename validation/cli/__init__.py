"""The ``vpfea`` command line: one subcommand per module, ``main(argv)`` callable in-process."""

from __future__ import annotations

import argparse
import importlib
import sys

from vp_model.results import InputError

from .common import CLIError

#: library field names whose command-line flag is not ``--`` + the name with dashes
FIELD_FLAGS = {
    "element_length_m": "--mesh-size",
    "disk_size_m": "--disk-size",
    "contact_method": "--contact-solver",
    "contact": "--contact-model",
    "n_modes": "--n-modes",
    "tensions_n": "--tension",
    "gravity_m_s2": "--gravity",
    "load": "--tension",
    "route": "--structured",
    "mass": "--lumped-mass",
    "friction": "--mu",
    "robot": "--robot",
    "tip_force_n": ("--tip-force", "--tip-moment"),
    "tip_moment_n_m": "--tip-moment",
}


def flag_for(field: str | None, parser: argparse.ArgumentParser, args: argparse.Namespace) -> str | None:
    """The command-line flag that sets the library field ``field`` (None if there is none)."""
    if not field:
        return None
    flag = FIELD_FLAGS.get(field, "--" + field.replace("_", "-"))
    sub = getattr(args, "_parser", None)
    known = sub._option_string_actions if sub is not None else {}
    if isinstance(flag, tuple):  # a field of several flags: those given (a tip force and/or moment)
        given = [f for f in flag if f in known and getattr(args, known[f].dest, None) is not None]
        return " / ".join(given) or None
    return flag if flag in known else None


#: subcommand -> module (lazy: heavy dependencies load only when a command runs)
COMMANDS = {
    "static": "validation.cli.static",
    "dynamic": "validation.cli.dynamic",
    "modes": "validation.cli.modes",
    "mesh": "validation.cli.mesh",
    "validate": "validation.cli.validate",
    "select": "validation.cli.select",
    "sweep": "validation.cli.sweep",
    "robots": "validation.cli.robots",
    "warmup": "validation.cli.warmup",
}


def build_parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
    """The ``vpfea`` parser.  Given ``argv`` that starts with a command, only that command's
    module is imported (the others get empty stubs, so the choices stay complete): a one-off
    ``vpfea static`` does not pay for importing the dynamics, meshing and study modules that
    the other commands' options name.  Without a command (``vpfea --help``, a typo) every
    command is built."""
    parser = argparse.ArgumentParser(
        prog="vpfea",
        description="Virtual-power model and FEA reference of rod- and tendon-driven continuum robots.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    only = argv[0] if argv and argv[0] in COMMANDS else None
    for name, modname in COMMANDS.items():
        if only is not None and name != only:
            sub.add_parser(name)
            continue
        try:
            mod = importlib.import_module(modname)
        except ModuleNotFoundError as exc:
            if exc.name == modname:
                continue  # command not built yet
            raise
        mod.add_parser(sub)
    for p in sub.choices.values():
        p.set_defaults(_parser=p)
    return parser


class ComputationFailed(Exception):
    """A computation that did not succeed; the message gives iterations and residual (exit 1)."""


def main(argv: list[str] | None = None) -> int:
    """Run ``vpfea ARGV``.  Every failure ends in one line on stderr: exit 2 for bad input
    (naming the flag, file or variable), 1 for a computation that failed (with its iterations
    and residual), 130 for Ctrl-C (SIGINT) and 143 for SIGTERM, whatever the work was doing when
    the signal came (compiling, loading a cache, waiting for Dask); finished cache entries are
    kept for a rerun.  As the process's entry point (``argv`` None) a further signal during the
    exit is recorded and ignored, so the exit code stays 130/143."""
    from validation.execution import interrupts

    prog = "vpfea"
    with interrupts.handle_signals(keep_quiet=argv is None):
        try:
            argv = sys.argv[1:] if argv is None else list(argv)
            _blas_default()
            parsed = _parse(argv)
            if isinstance(parsed, int):
                code = parsed
            else:
                parser, args = parsed
                prog = f"vpfea {args.command}"
                code = _dispatch(parser, args, prog)
            interrupts.check()  # an interrupt whose exception was swallowed on the way up
            return code
        except SystemExit:
            if interrupts.requested() is None:
                raise
            exc: BaseException = interrupts.requested()  # an error exit after a signal: still an interrupt
        except BaseException as caught:  # noqa: BLE001 -- only interrupts are handled here
            if not interrupts.interrupted(caught):
                raise
            exc = caught
        sig = interrupts.requested() or exc
        interrupts.quiet()
        interrupts.clear_unhandled_flag()
        code = getattr(sig, "exit_code", 130)
        word = getattr(sig, "word", "interrupted")
        sys.stderr.write(f"{prog}: {word}; finished results are cached, rerun to resume\n")
        sys.stderr.flush()
        raise SystemExit(code)


def _blas_default() -> None:
    """One OpenBLAS thread per ``vpfea`` process unless the user chose (:mod:`vp_model.blas_threads`:
    small dense blocks; threads that spin on a busy 2-core machine cost 30x)."""
    from vp_model.blas_threads import default_for_cli
    from vp_model.results import InputError

    try:
        default_for_cli()
    except InputError as exc:  # a bad VPFEA_BLAS_THREADS: bad input, exit 2 before any work
        sys.stderr.write(f"vpfea: error: {exc}\n")
        raise SystemExit(2) from None


def _parse(argv: list[str]):
    """(parser, args), or the exit code of a missing extra that a command's flags import."""
    from . import extras

    try:
        parser = build_parser(argv)
        return parser, parser.parse_args(argv)
    except ModuleNotFoundError as exc:  # an optional package that a command's flags import
        command = argv[0] if argv and argv[0] in COMMANDS else None
        missing = extras.from_import_error(exc, command)
        if missing is None:
            raise
        sys.stderr.write(f"vpfea{' ' + command if command else ''}: error: {missing}\n")
        return 2


def _dispatch(parser: argparse.ArgumentParser, args: argparse.Namespace, prog: str) -> int:
    import warnings

    from validation.execution.interrupts import interrupted

    from . import extras, limits

    def one_line(message, category, filename, lineno, file=None, line=None):
        sys.stderr.write(f"{prog}: warning: {message}\n")

    old_show, warnings.showwarning = warnings.showwarning, one_line
    try:
        extras.check(args)  # a missing extra is refused before any work
        limits.preflight(args)  # cost estimates that need the design: refused or announced first
        _announce_compilation(args, prog)
        return int(args.handler(args) or 0)
    except Exception as exc:
        if interrupted(exc):  # a Ctrl-C that came back wrapped (numba), or after a signal
            raise KeyboardInterrupt from exc
        _failure(parser, args, prog, exc)
        raise
    finally:
        warnings.showwarning = old_show
        if "vp_model.backend" in sys.modules:  # a one-off command's backend rule ends with it
            sys.modules["vp_model.backend"].end_one_off()


def _announce_compilation(args: argparse.Namespace, prog: str) -> None:
    """A line on a terminal's stderr while numba compiles (a fresh install's first use): not with
    ``--json``, not for ``vpfea warmup`` (which reports its own steps), not when stderr is no terminal
    (a log or a test capture; ``VPFEA_COMPILE_NOTICE=1`` forces it there)."""
    import os

    from .common import progress_enabled

    forced = os.environ.get("VPFEA_COMPILE_NOTICE", "").strip() == "1"
    if getattr(args, "command", "") == "warmup" or not progress_enabled(args):
        return
    if not (forced or sys.stderr.isatty()):
        return
    from vp_model.backend import announce_compilation

    announce_compilation(sys.stderr, prog)


def _failure(parser: argparse.ArgumentParser, args: argparse.Namespace, prog: str, exc: Exception) -> None:
    """Exit with the one line of a known failure (returns for an unknown one: a bug, re-raised)."""
    import numpy as np

    from meshes._gmsh import MeshingError
    from vp_model.results import ConvergenceError

    from . import extras

    if isinstance(exc, CLIError):
        parser.exit(2, f"{prog}: error: {exc}\n")
    if isinstance(exc, ModuleNotFoundError):
        missing = extras.from_import_error(exc, args.command)
        if missing is not None:
            parser.exit(2, f"{prog}: error: {missing}\n")
        return
    if isinstance(exc, InputError):
        flag = flag_for(exc.field, parser, args)
        where = f"{flag}: " if flag else ""
        parser.exit(2, f"{prog}: error: {where}{exc}\n")
    if isinstance(exc, ValueError):
        parser.exit(2, f"{prog}: error: {exc}\n")
    if isinstance(exc, (ConvergenceError, ComputationFailed)):
        parser.exit(1, f"{prog}: failed: {exc}\n")
    if isinstance(exc, MeshingError):
        parser.exit(1, f"{prog}: meshing failed: {exc}\n")
    if isinstance(exc, np.linalg.LinAlgError):
        parser.exit(1, f"{prog}: failed: linear algebra: {exc}\n")
    if isinstance(exc, OSError):
        where = f" {exc.filename}" if exc.filename else ""
        parser.exit(1, f"{prog}: failed: cannot use{where}: {exc.strerror or exc}\n")
    if isinstance(exc, MemoryError):
        parser.exit(1, f"{prog}: failed: out of memory (coarsen the discretisation)\n")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
