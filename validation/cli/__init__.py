"""The ``vpfea`` command line: one subcommand per module, ``main(argv)`` callable in-process."""

from __future__ import annotations

import argparse
import importlib
import sys

import numpy as np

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
}


def flag_for(field: str | None, parser: argparse.ArgumentParser, args: argparse.Namespace) -> str | None:
    """The command-line flag that sets the library field ``field`` (None if there is none)."""
    if not field:
        return None
    flag = FIELD_FLAGS.get(field, "--" + field.replace("_", "-"))
    sub = getattr(args, "_parser", None)
    known = sub._option_string_actions if sub is not None else {}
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
}


def build_parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
    """The ``vpfea`` parser.  Given ``argv`` that starts with a command, only that command's
    module is imported (the others get empty stubs, so the choices stay complete): a one-off
    ``vpfea static`` does not pay for importing the dynamics, meshing and study modules that
    the other commands' options name.  Without a command (``vpfea --help``, a typo) every
    command is built."""
    parser = argparse.ArgumentParser(
        prog="vpfea",
        description="Virtual-power model and FEA reference of rod-driven continuum robots.",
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
    and residual), 130 for an interrupt; finished cache entries are kept for a rerun."""
    import warnings

    from meshes._gmsh import MeshingError
    from vp_model.results import ConvergenceError

    from . import extras

    try:
        argv = sys.argv[1:] if argv is None else list(argv)
        parser = build_parser(argv)
        args = parser.parse_args(argv)
    except KeyboardInterrupt:
        sys.stderr.write("vpfea: interrupted\n")
        return 130
    except ModuleNotFoundError as exc:  # an optional package that a command's flags import
        command = argv[0] if argv and argv[0] in COMMANDS else None
        missing = extras.from_import_error(exc, command)
        if missing is None:
            raise
        sys.stderr.write(f"vpfea{' ' + command if command else ''}: error: {missing}\n")
        return 2
    prog = f"vpfea {args.command}"

    def one_line(message, category, filename, lineno, file=None, line=None):
        sys.stderr.write(f"{prog}: warning: {message}\n")

    old_show, warnings.showwarning = warnings.showwarning, one_line
    try:
        extras.check(args)  # a missing extra is refused before any work
        return int(args.handler(args) or 0)
    except CLIError as exc:
        parser.exit(2, f"{prog}: error: {exc}\n")
    except ModuleNotFoundError as exc:
        missing = extras.from_import_error(exc, args.command)
        if missing is None:
            raise
        parser.exit(2, f"{prog}: error: {missing}\n")
    except InputError as exc:
        flag = flag_for(exc.field, parser, args)
        where = f"{flag}: " if flag else ""
        parser.exit(2, f"{prog}: error: {where}{exc}\n")
    except ValueError as exc:
        parser.exit(2, f"{prog}: error: {exc}\n")
    except (ConvergenceError, ComputationFailed) as exc:
        parser.exit(1, f"{prog}: failed: {exc}\n")
    except MeshingError as exc:
        parser.exit(1, f"{prog}: meshing failed: {exc}\n")
    except np.linalg.LinAlgError as exc:
        parser.exit(1, f"{prog}: failed: linear algebra: {exc}\n")
    except OSError as exc:
        where = f" {exc.filename}" if exc.filename else ""
        parser.exit(1, f"{prog}: failed: cannot use{where}: {exc.strerror or exc}\n")
    except MemoryError:
        parser.exit(1, f"{prog}: failed: out of memory (coarsen the discretisation)\n")
    except KeyboardInterrupt:
        parser.exit(130, f"{prog}: interrupted; finished results are cached, rerun to resume\n")
    finally:
        warnings.showwarning = old_show
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
