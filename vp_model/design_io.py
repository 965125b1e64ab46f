"""The robot description as TOML: :func:`save_design` / :func:`load_design` round trip.

A :class:`vp_model.design.RobotDesign` written by :func:`save_design` reads back equal with
:func:`load_design`; :func:`design_to_dict` / :func:`design_from_dict` are the plain nested
dict form between the two (unknown keys are errors; the dataclasses validate every field on
construction).  :func:`_toml_table` writes nested tables (also used by
:meth:`vp_model.options.VPOptions.to_toml`).  All public names are importable from
:mod:`vp_model.design`; SI units as in the dataclasses.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np

from .design import Disk, Material, RobotDesign, Segment, Wire, design_to_dict

__all__ = ["design_from_dict", "design_to_dict", "load_design", "save_design"]


def design_from_dict(data: dict) -> RobotDesign:
    """Build a design from a nested dict (as read from TOML); unknown keys are errors."""

    def build(cls: type, d: Any, where: str) -> Any:
        if not isinstance(d, dict):
            raise ValueError(f"{where} must be a table, got {type(d).__name__}")
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = set(d) - names
        if unknown:
            raise ValueError(f"{where}: unknown key(s) {sorted(unknown)}; allowed: {sorted(names)}")
        kw = dict(d)
        if cls is Wire or cls is Disk:
            kw["material"] = build(Material, d.get("material"), f"{where}.material")
        if cls is Segment:
            for key in ("core", "rod"):
                kw[key] = build(Wire, d.get(key), f"{where}.{key}")
            kw["disk"] = build(Disk, d["disk"], f"{where}.disk") if "disk" in d else None
            if "hole_angles_rad" in d:
                kw["hole_angles_rad"] = tuple(d["hole_angles_rad"])
        if cls is RobotDesign:
            segs = d.get("segments", [])
            kw["segments"] = tuple(build(Segment, sd, f"segments[{i}]") for i, sd in enumerate(segs))
        try:
            return cls(**kw)
        except TypeError as exc:
            raise ValueError(f"{where}: {exc}") from None

    return build(RobotDesign, data, "design")


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, float):
        return repr(float(v))
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def _toml_table(d: dict, prefix: str, lines: list[str]) -> None:
    scalars = {
        k: v
        for k, v in d.items()
        if not isinstance(v, dict) and not (isinstance(v, list) and v and isinstance(v[0], dict))
    }
    for k, v in scalars.items():
        lines.append(f"{k} = {_toml_value(v)}")
    for k, v in d.items():
        if isinstance(v, dict):
            lines.append("")
            lines.append(f"[{prefix}{k}]")
            _toml_table(v, f"{prefix}{k}.", lines)
        elif isinstance(v, list) and v and isinstance(v[0], dict):
            for item in v:
                lines.append("")
                lines.append(f"[[{prefix}{k}]]")
                _toml_table(item, f"{prefix}{k}.", lines)


def save_design(design: RobotDesign, path: str | Path) -> Path:
    """Write the design as TOML (atomically); :func:`load_design` reads it back equal."""
    lines = ["# RobotDesign (SI units) written by vp_model.design_io.save_design"]
    _toml_table(design_to_dict(design), "", lines)
    path = Path(path)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text("\n".join(lines) + "\n")
    tmp.replace(path)
    return path


def load_design(path: str | Path) -> RobotDesign:
    """Read a design from a TOML file."""
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib  # type: ignore[no-redef]
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"--robot: no such file {str(path)!r}")
    with path.open("rb") as fh:
        data = tomllib.load(fh)
    return design_from_dict(data)
