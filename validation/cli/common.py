"""Shared pieces of the ``vpfea`` command line: argument types, design loading, output."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from vp_model.results import to_jsonable


class CLIError(Exception):
    """A user error on the command line; the message names the flag."""


def int_at_least(minimum: int, what: str = ""):
    """An argparse type: an integer >= ``minimum`` (``what`` explains it in the message)."""
    note = f" ({what})" if what else ""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer >= {minimum}, got {text!r}") from None
        if v < minimum:
            raise argparse.ArgumentTypeError(f"must be an integer >= {minimum}{note}, got {v}")
        return v

    return parse


positive_int = int_at_least(1)
nonneg_int = int_at_least(0)


def positive_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}") from None
    if not v > 0 or v != v or v == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text}")
    return v


def nonneg_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {text!r}") from None
    if not v >= 0 or v == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text}")
    return v


def tension_pair(text: str) -> tuple[str, float]:
    if "=" not in text:
        raise argparse.ArgumentTypeError(f"expected ROD=NEWTONS (e.g. 1-1=10), got {text!r}")
    rod, val = text.split("=", 1)
    try:
        return rod.strip(), float(val)
    except ValueError:
        raise argparse.ArgumentTypeError(f"tension of rod {rod!r} must be a number (N), got {val!r}") from None


def add_common(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--robot", metavar="FILE.toml", help="robot design (default: the paper's prototype)")
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout and nothing else")


def add_load_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--case", metavar="NAME", help="a named load case of the paper (see --list-cases)")
    parser.add_argument("--list-cases", action="store_true", help="list the named cases and exit")
    parser.add_argument("--tension", metavar="ROD=N", type=tension_pair, action="append", default=[],
                        help="rod tension at the base in newtons (repeatable), rods named 1-1, 2-2, ...")
    parser.add_argument("--gravity", metavar="M_PER_S2", type=nonneg_float, default=None,
                        help="gravitational acceleration (m/s^2, default 9.81; 0 switches gravity off)")


def load_robot(args: argparse.Namespace):
    from vp_model.design import load_design, prototype

    if getattr(args, "robot", None):
        try:
            return load_design(args.robot)
        except ValueError as exc:
            raise CLIError(f"--robot {args.robot}: {exc}") from None
    return prototype()


def load_case_from_args(args: argparse.Namespace, design):
    """The LoadCase named by --case / --tension / --gravity (validated against the design)."""
    from vp_model.loadcase import LoadCase

    from validation.cases import get_case

    if args.case:
        try:
            case = get_case(args.case)
        except KeyError as exc:
            raise CLIError(f"--case: {exc.args[0]}") from None
        tensions = dict(case.load.tensions_n)
        gravity = case.load.gravity_m_s2
        name = case.name
    else:
        tensions, gravity, name = {}, 9.81, ""
    for rod, val in args.tension:
        tensions[rod] = val
    if args.gravity is not None:
        gravity = args.gravity
    try:
        load = LoadCase(tensions_n=tensions, gravity_m_s2=gravity, name=name)
        load.tension_vector(design)
    except ValueError as exc:
        raise CLIError(f"--tension: {exc}") from None
    return load


def emit(args: argparse.Namespace, payload: dict[str, Any], human: str) -> None:
    if getattr(args, "json", False):
        json.dump(to_jsonable(payload), sys.stdout)
        sys.stdout.write("\n")
    else:
        print(human)


def progress_enabled(args: argparse.Namespace) -> bool:
    return not getattr(args, "json", False)
