"""Shared pieces of the ``vpfea`` command line: argument types, design loading, output."""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from typing import Any

from vp_model.results import to_strict_json


class CLIError(Exception):
    """A user error on the command line; the message names the flag."""


#: a plain decimal number: what Python's float() accepts beyond this ('1_0' = 10, 'nan', 'inf',
#: 'Infinity', non-ASCII digits such as '١٠') is refused, not read as something else
_NUMBER = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
_INTEGER = re.compile(r"[+-]?[0-9]+")


def parse_number(text: str, integer: bool = False) -> float | int:
    """``text`` as a finite number (an int with ``integer``), or ValueError saying why: only plain
    decimal digits with an optional point and exponent (10, 0.5, 1e-3), surrounding blanks
    allowed.  The one number parser of the command line and the tension CSV."""
    s = str(text).strip()
    kind = "an integer" if integer else "a number"
    if "_" in s:
        raise ValueError(f"expected {kind}, got {text!r}: no underscores (Python would read '1_0' as 10)")
    if not (_INTEGER if integer else _NUMBER).fullmatch(s):
        raise ValueError(
            f"expected {kind} in plain decimal digits (e.g. {'3' if integer else '10, 0.5, 1e-3'}), got {text!r}"
        )
    v = int(s) if integer else float(s)
    if not math.isfinite(v):
        raise ValueError(f"{text!r} is beyond the floating-point range")
    return v


def number_in(
    lo: float | None = None, hi: float | None = None, lo_open: bool = False, hi_open: bool = False, unit: str = ""
):
    """An argparse type: a finite number in the interval [lo, hi] (``lo_open``/``hi_open``: open
    ends; None: unbounded); the message gives the value and the allowed range."""
    left = "(-inf" if lo is None else ("(" if lo_open else "[") + f"{lo:g}"
    right = "inf)" if hi is None else f"{hi:g}" + (")" if hi_open else "]")
    rng = f"{left}, {right}{unit}"

    def parse(text: str) -> float:
        try:
            v = parse_number(text)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(f"{exc}; allowed {rng}") from None
        if (lo is not None and (v < lo or (lo_open and v == lo))) or (
            hi is not None and (v > hi or (hi_open and v == hi))
        ):
            raise argparse.ArgumentTypeError(f"must be a number in {rng}, got {text}")
        return v

    return parse


def int_at_least(minimum: int, what: str = ""):
    """An argparse type: an integer >= ``minimum`` (``what`` explains it in the message)."""
    note = f" ({what})" if what else ""

    def parse(text: str) -> int:
        try:
            v = parse_number(text, integer=True)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(f"{exc}; allowed >= {minimum}{note}") from None
        if v < minimum:
            raise argparse.ArgumentTypeError(f"must be an integer >= {minimum}{note}, got {v}")
        return v

    return parse


positive_int = int_at_least(1)
nonneg_int = int_at_least(0)
#: argparse types: a finite number > 0, >= 0, or any finite number
positive_float = number_in(0.0, lo_open=True)
nonneg_float = number_in(0.0)
finite_float = number_in()


def tension_pair(text: str) -> tuple[str, float]:
    if "=" not in text:
        raise argparse.ArgumentTypeError(f"expected ROD=NEWTONS (e.g. 1-1=10), got {text!r}")
    rod, val = text.split("=", 1)
    if not rod.strip():
        raise argparse.ArgumentTypeError(f"expected ROD=NEWTONS (e.g. 1-1=10), got {text!r}: no rod name")
    try:
        return rod.strip(), float(parse_number(val))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"tension of rod {rod.strip()!r} (N): {exc}") from None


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
    """``--robot FILE.toml`` (every problem with the file is one line naming the flag and the file)
    or the paper's prototype."""
    from vp_model.design import prototype
    from vp_model.design_io import load_design

    if getattr(args, "robot", None):
        from .limits import check_design

        try:
            design = load_design(args.robot)
        except ValueError as exc:
            raise CLIError(f"--robot {args.robot}: {exc}") from None
        except OSError as exc:
            raise CLIError(f"--robot {args.robot}: cannot read it ({exc.strerror or exc})") from None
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


def rodless_contact(spec, design, options):
    """(spec, options, warnings): the VP's coupled contact on a design without rods runs the
    paper's path, which is the same model there (no rod, no contact force, nothing to couple),
    with a sentence saying so; every other case is returned as it is."""
    if spec.name != "vp" or design.rods or getattr(options, "contact", None) != "coupled":
        return spec, options, []
    from vp_model.options import VPOptions

    note = (
        "this design has no rods (n_rods = 0 on every segment): the coupled and the paper contact are the "
        "same model without rods (no contact force); ran the paper path"
    )
    return spec, VPOptions.resolve(options, contact="paper", holes=None, rod_subsegments=None), [note]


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


# --- existing outputs: replaced only if vpfea wrote them, or with --force ------------------------


def add_force_arg(parser: argparse.ArgumentParser, what: str) -> None:
    parser.add_argument(
        "--force",
        action="store_true",
        help=f"overwrite an existing {what} that vpfea did not write (one it wrote is replaced without --force; "
        "the file is written whole or not at all)",
    )


def written_by_vpfea(path) -> bool:
    """Whether ``path`` is a file this tool writes, recognised by its content: a response NPZ
    (``vpfea dynamic --out``) holds ``summary_json``; a response CSV's header starts with ``t_s,``
    and ends with ``,tension_work_j``; a solid export (``--export``, VTU) names the point field
    ``displacement_m`` and the cell field ``subdomain``."""
    import zipfile
    from pathlib import Path

    p = Path(path)
    suffix = p.suffix.lower()
    try:
        if suffix == ".npz":
            with zipfile.ZipFile(p) as z:
                return "summary_json.npy" in z.namelist()
        with p.open("rb") as fh:
            head = fh.read(1 << 16)
    except (OSError, zipfile.BadZipFile):
        return False
    if suffix == ".csv":
        first = head.split(b"\n", 1)[0].strip()
        return first.startswith(b"t_s,") and first.endswith(b",tension_work_j")
    if suffix == ".vtu" and head.startswith(b"<?xml") and b"<VTKFile" in head:
        return _vtu_has_fields(p, (b'Name="displacement_m"', b'Name="subdomain"'))
    return False


def _vtu_has_fields(path, names: tuple[bytes, ...], chunk: int = 1 << 22) -> bool:
    """Whether the VTU file names every field of ``names`` (read in chunks: the fields follow the
    point and cell arrays, megabytes into a large mesh)."""
    missing, tail = set(names), b""
    with open(path, "rb") as fh:
        while missing and (block := fh.read(chunk)):
            text = tail + block
            missing = {n for n in missing if n not in text}
            tail = text[-64:]
    return not missing


def check_overwrite(path, flag: str, force: bool = False) -> None:
    """Before any work: an output path that exists is replaced only if vpfea wrote it
    (:func:`written_by_vpfea`) or with ``--force``; a symbolic link or a special file is
    refused (``--force`` replaces a link itself, never its target)."""
    from pathlib import Path

    if path is None:
        return
    p = Path(path)
    if not (p.exists() or p.is_symlink()):
        return
    if p.is_symlink():
        if force:
            return
        raise CLIError(f"{flag} {path}: is a symbolic link; give another name, or --force to replace the link")
    if not p.is_file():
        raise CLIError(f"{flag} {path}: exists and is not a regular file")
    if not (force or written_by_vpfea(p)):
        raise CLIError(
            f"{flag} {path}: exists and vpfea did not write it; give another name, or --force to overwrite it"
        )


def write_atomic(path, write):
    """``write(tmp)`` on a fresh temporary file beside ``path`` (an unpredictable name with the
    same suffix in lower case, so a writer that appends a missing suffix appends none), then
    :func:`os.replace` onto ``path``: the file written is exactly ``path`` (``x.NPZ`` stays
    ``x.NPZ``), a failed or interrupted write leaves ``path`` as it was, and a symbolic link at
    ``path`` is replaced, not written through.  Returns what ``write`` returns."""
    import os
    import tempfile
    from pathlib import Path

    p = Path(path)
    fd, tmp = tempfile.mkstemp(dir=p.parent, prefix=f".{p.name}.", suffix=p.suffix.lower())
    os.close(fd)
    try:
        out = write(tmp)
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(tmp, 0o666 & ~mask)  # as an ordinary new file, not mkstemp's 0600
        os.replace(tmp, p)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return out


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
