"""The ``vpfea`` command line: one subcommand per module, ``main(argv)`` callable in-process."""

from __future__ import annotations

import argparse
import importlib
import sys

from vp_model.results import InputError

from .common import CLIError

#: library field names whose command-line flag is not ``--`` + the name with dashes
FIELD_FLAGS = {"element_length_m": "--mesh-size", "disk_size_m": "--disk-size", "contact_method": "--contact",
               "n_modes": "--n-modes", "tensions_n": "--tension", "gravity_m_s2": "--gravity", "load": "--tension",
               "route": "--structured", "mass": "--lumped-mass"}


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
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="vpfea",
        description="Virtual-power model and FEA reference of rod-driven continuum robots.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    for name, modname in COMMANDS.items():
        try:
            mod = importlib.import_module(modname)
        except ModuleNotFoundError as exc:
            if exc.name == modname:
                continue  # command not built yet
            raise
        mod.add_parser(sub)
    for name, p in sub.choices.items():
        p.set_defaults(_parser=p)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args) or 0)
    except CLIError as exc:
        parser.exit(2, f"vpfea {args.command}: error: {exc}\n")
    except InputError as exc:
        flag = flag_for(exc.field, parser, args)
        where = f"{flag}: " if flag else ""
        parser.exit(2, f"vpfea {args.command}: error: {where}{exc}\n")
    except ValueError as exc:
        parser.exit(2, f"vpfea {args.command}: error: {exc}\n")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
