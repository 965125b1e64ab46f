"""Shared pieces of the ``vpfea`` command line: argument types, design loading, output."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from vp_model.results import to_strict_json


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
    parser.add_argument(
        "--tension",
        metavar="ROD=N",
        type=tension_pair,
        action="append",
        default=[],
        help="rod tension at the base in newtons (repeatable), rods named 1-1, 2-2, ...",
    )
    parser.add_argument(
        "--gravity",
        metavar="M_PER_S2",
        type=nonneg_float,
        default=None,
        help="gravitational acceleration (m/s^2, default 9.81; 0 switches gravity off)",
    )


def load_robot(args: argparse.Namespace):
    from vp_model.design import prototype
    from vp_model.design_io import load_design

    if getattr(args, "robot", None):
        from .limits import check_design

        try:
            design = load_design(args.robot)
        except ValueError as exc:
            raise CLIError(f"--robot {args.robot}: {exc}") from None
        except OSError as exc:
            raise CLIError(f"--robot {args.robot}: {exc.strerror or exc}") from None
        check_design(design, f"--robot {args.robot}")
        return design
    return prototype()


def named_case(args: argparse.Namespace, dynamic: bool = False):
    """The :class:`validation.cases.Case` named by ``--case`` (``vpfea dynamic`` without ``--case``,
    ``--tension`` or ``--tension-csv``: zero-actuation), or None."""
    from validation.cases import get_case

    name = args.case
    if dynamic and not name and not (args.tension or getattr(args, "tension_csv", None)):
        name = "zero-actuation"
    if not name:
        return None
    try:
        return get_case(name, dynamic=dynamic)
    except KeyError as exc:
        raise CLIError(f"--case: {exc.args[0]}") from None


def load_case_from_args(args: argparse.Namespace, design, dynamic: bool = False):
    """The load named by --case / --tension / --gravity, bound to the design: the one check of the
    rod names on the way from the command line to the models (a
    :class:`vp_model.loadcase.BoundLoad`, which every model takes without looking names up again)."""
    from vp_model.loadcase import LoadCase

    case = named_case(args, dynamic)
    default = LoadCase()
    if case is not None:
        tensions, gravity, name = dict(case.load.tensions_n), case.load.gravity_m_s2, case.name
    else:
        tensions, gravity, name = {}, default.gravity_m_s2, ""
    seen = set()
    for rod, val in args.tension:
        if rod in seen:
            raise CLIError(f"--tension: rod {rod} given more than once")
        seen.add(rod)
        if tensions.get(rod) != val:
            name = ""  # the case's tensions were changed: not the named case any more
        tensions[rod] = val
    if args.gravity is not None:
        if args.gravity != gravity:
            name = ""
        gravity = args.gravity
    try:
        return LoadCase(tensions_n=tensions, gravity_m_s2=gravity, name=name).bind(design)
    except ValueError as exc:
        raise CLIError(f"--tension: {exc}") from None


def emit(args: argparse.Namespace, payload: dict[str, Any], human: str) -> None:
    """With ``--json`` one standard JSON object on stdout (non-finite numbers become null and
    are listed under ``"nulls"`` with what they were), else the human-readable text."""
    if getattr(args, "json", False):
        nulls: dict = {}
        data = to_strict_json(payload, "", nulls)
        if nulls:
            data["nulls"] = {"why": "standard JSON has no NaN/Infinity: these values were not finite", "values": nulls}
        json.dump(data, sys.stdout, allow_nan=False)
        sys.stdout.write("\n")
    else:
        print(human)


def progress_enabled(args: argparse.Namespace) -> bool:
    return not getattr(args, "json", False)


# --- output paths: checked before the computation, not after it -----------------------------------


def _probe_dir(d, flag: str, what: str) -> None:
    import os
    import tempfile

    try:
        fd, tmp = tempfile.mkstemp(dir=d, prefix=".vpfea-probe-")
    except OSError as exc:
        raise CLIError(f"{flag} {what}: cannot write in {d} ({exc.strerror})") from None
    os.close(fd)
    os.unlink(tmp)


def check_output_file(path, flag: str, suffixes: tuple[str, ...] = ()) -> None:
    """Refuse, before any work, an output file that cannot be written: a directory, a missing
    or non-directory parent, a read-only place, a wrong suffix."""
    from pathlib import Path

    if path is None:
        return
    p = Path(path)
    if suffixes and p.suffix.lower() not in suffixes:
        raise CLIError(f"{flag} {path}: expected a file ending in {' or '.join(suffixes)}")
    if p.is_dir():
        raise CLIError(f"{flag} {path}: is a directory, expected a file")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.exists():
        raise CLIError(f"{flag} {path}: directory {parent} does not exist")
    if not parent.is_dir():
        raise CLIError(f"{flag} {path}: {parent} is not a directory")
    _probe_dir(parent, flag, str(path))


def check_output_dir(path, flag: str, create: bool = True) -> None:
    """Refuse, before any work, an output directory that cannot be made or written."""
    from pathlib import Path

    if path is None:
        return
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise CLIError(f"{flag} {path}: exists and is not a directory")
    if not p.exists():
        if not create:
            raise CLIError(f"{flag} {path}: directory does not exist")
        try:
            p.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise CLIError(f"{flag} {path}: cannot create it ({exc.strerror})") from None
    _probe_dir(p, flag, str(path))


def check_cache_dir(explicit) -> None:
    """The grid-point cache: ``--cache DIR`` if given, else ``$VPFEA_CACHE/validation`` (the
    variable named in the message) or ``~/.cache/vpfea/validation``: writable, before any work."""
    import os

    from validation.execution.cache import default_cache_dir

    if explicit:
        check_output_dir(explicit, "--cache")
    elif os.environ.get("VPFEA_CACHE"):
        check_output_dir(default_cache_dir(), "VPFEA_CACHE")
    else:
        check_output_dir(default_cache_dir(), "the default cache")


def emit_cases(args: argparse.Namespace, dynamic: bool = False) -> None:
    """``--list-cases``: text, or with ``--json`` one JSON object {name: {tensions_n, gravity_m_s2, source}}."""
    from validation.cases import DYNAMIC_CASES, STATIC_CASES, list_cases

    table = DYNAMIC_CASES if dynamic else STATIC_CASES
    payload = {
        "cases": {
            c.name: {
                "tensions_n": dict(c.load.tensions_n),
                "gravity_m_s2": c.load.gravity_m_s2,
                "source": c.source,
                "description": c.description,
            }
            for c in table.values()
        }
    }
    emit(args, payload, list_cases(dynamic=dynamic))
