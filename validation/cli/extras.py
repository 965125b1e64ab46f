"""Which optional extra of ``vpfea`` a command needs, and the one-line refusal when it is missing.

``pip install vpfea`` installs numpy and scipy only: enough for the VP model (:mod:`vp_model`,
statics, modes, dynamics; the numpy path) and the rods reference.  Everything else is an
extra of ``pyproject.toml`` (``pip install 'vpfea[fea,mesh]'``, ``-e '.[test]'`` for all):

==============  ==========================================  =====================================
extra           packages                                    for
==============  ==========================================  =====================================
``kernels``     numba                                       the VP's compiled kernels (faster)
``fea``         scikit-fem, meshio, pyamg, kvxopt           ``--model beam``, ``--model solid``
``mesh``        gmsh, meshio, scikit-fem                    ``vpfea mesh``, the solid's meshes
``render``      pyvista, matplotlib                         the report's figures and renders
``cluster``     dask[distributed]                           ``--executor dask``, ``--scheduler``
``validation``  all of the above and tqdm                   ``vpfea validate``, ``sweep``, ``select``
==============  ==========================================  =====================================

Before a command runs, :func:`check` looks (without importing anything) for the packages
its flags need and raises :class:`MissingExtra`, a :class:`~validation.cli.common.CLIError`
(exit 2), naming them and the extra to install.  A package imported deeper than the table
foresees reaches :func:`from_import_error` in :func:`validation.cli.main` instead (same line).
"""

from __future__ import annotations

import argparse
import importlib.util

from .common import CLIError

__all__ = ["PROVIDERS", "MissingExtra", "installed", "needs", "check", "from_import_error"]

#: import name -> (pip package, the extra that installs it)
PROVIDERS: dict[str, tuple[str, str]] = {
    "numba": ("numba", "kernels"),
    "skfem": ("scikit-fem", "fea"),
    "pyamg": ("pyamg", "fea"),
    "kvxopt": ("kvxopt", "fea"),
    "meshio": ("meshio", "mesh"),
    "gmsh": ("gmsh", "mesh"),
    "pyvista": ("pyvista", "render"),
    "vtk": ("pyvista", "render"),
    "vtkmodules": ("pyvista", "render"),
    "matplotlib": ("matplotlib", "render"),
    "dask": ("dask[distributed]", "cluster"),
    "distributed": ("dask[distributed]", "cluster"),
    "tqdm": ("tqdm", "validation"),
}

#: what ``--model NAME`` needs beyond numpy and scipy (kvxopt is optional: SuperLU without it)
MODEL_NEEDS: dict[str, tuple[str, ...]] = {
    "vp": (),
    "rods": (),
    "beam": ("skfem",),
    "solid": ("skfem", "gmsh", "meshio", "pyamg"),  # gmsh meshes even the structured cross-section
}

#: the commands that run the studies name the one extra that has all they need
STUDY_COMMANDS = ("validate", "sweep", "select")
#: a command whose needs one extra covers names that extra
COMMAND_EXTRA = {"mesh": "mesh", **dict.fromkeys(STUDY_COMMANDS, "validation")}


class MissingExtra(CLIError):
    """A package the command needs is not installed; the message names the extra to install."""

    def __init__(self, modules, command: str | None = None):
        self.modules = tuple(dict.fromkeys(modules))
        packages = list(dict.fromkeys(PROVIDERS.get(m, (m, ""))[0] for m in self.modules))
        if command in COMMAND_EXTRA:
            extras = [COMMAND_EXTRA[command]]
        else:
            extras = sorted({PROVIDERS[m][1] for m in self.modules if m in PROVIDERS})
        self.extras = tuple(extras)
        super().__init__(f"needs {', '.join(packages)} (not installed): pip install 'vpfea[{','.join(extras)}]'")


def installed(module: str) -> bool:
    """Whether ``module`` can be found, without importing it."""
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):  # a finder that refuses it, or a module without __spec__
        return False


def needs(args: argparse.Namespace) -> list[str]:
    """The optional modules that the parsed command ``args`` will import (in order)."""
    cmd = getattr(args, "command", None)
    out: list[str] = []
    if cmd in ("static", "modes", "dynamic"):
        out += MODEL_NEEDS.get(getattr(args, "model", "vp") or "vp", ())
    elif cmd == "mesh":
        out += ["gmsh", "meshio", "skfem"]
    elif cmd in STUDY_COMMANDS:
        if not getattr(args, "json", False) and cmd != "select":
            out.append("tqdm")  # the progress bars
        quick = bool(getattr(args, "quick", False))
        solid = {
            "validate": not quick,
            "select": bool(getattr(args, "full", False)),
            "sweep": not quick and getattr(args, "solid", None) != 0,
        }[cmd]  # --quick: no solid points
        if not (cmd == "select" and getattr(args, "map", None)):  # a map answers without a model
            out += ["skfem"] + (["gmsh", "meshio", "pyamg"] if solid else [])
        if cmd == "validate" or (cmd == "sweep" and not getattr(args, "no_figures", False)):
            out.append("matplotlib")
        if cmd == "validate" and not getattr(args, "no_render", False):
            out.append("pyvista")
    if getattr(args, "scheduler", None) or getattr(args, "executor", None) == "dask":
        out.append("distributed")
    return list(dict.fromkeys(out))


def check(args: argparse.Namespace) -> None:
    """Raise :class:`MissingExtra` if a module that ``args`` needs is not installed."""
    missing = [m for m in needs(args) if not installed(m)]
    if missing:
        raise MissingExtra(missing, getattr(args, "command", None))


def from_import_error(exc: ImportError, command: str | None = None) -> MissingExtra | None:
    """:class:`MissingExtra` for an ``ImportError`` of an optional package, else None (a bug)."""
    name = getattr(exc, "name", None) or ""
    root = name.split(".")[0]
    if not isinstance(exc, ModuleNotFoundError) or root not in PROVIDERS:
        return None
    return MissingExtra([root], command)
