"""The ``vpfea`` command line: one subcommand per module, ``main(argv)`` callable in-process."""

from __future__ import annotations

import argparse
import importlib
import sys

from .common import CLIError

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
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args) or 0)
    except CLIError as exc:
        parser.exit(2, f"vpfea {args.command}: error: {exc}\n")
    except ValueError as exc:
        parser.exit(2, f"vpfea {args.command}: error: {exc}\n")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
