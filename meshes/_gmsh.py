"""Run gmsh safely: in a child process, without GUI, with a time limit, errors as exceptions.

gmsh is a C++ library: a failed call can leave its global state "busy" and a meshing
call cannot be interrupted from Python.  Every gmsh job therefore runs in a fresh child
process (``python -m meshes._gmsh_worker``) that initialises gmsh, runs one job of
:mod:`meshes._gmsh_jobs` inside ``try/finally: gmsh.finalize()``, and reports JSON.  The
parent enforces ``timeout_s`` (killing the child), and turns a nonzero exit, a gmsh
exception or an empty mesh into :class:`MeshingError` with gmsh's last messages.
gmsh is never imported by the parent process.

Import safety: ``python -m`` would put the working directory first on the child's
``sys.path``, so a file ``gmsh.py`` (or ``numpy.py``, ``json.py``) where the user happens to
run a command would be executed.  The child starts isolated instead (``python -I``: no
working directory, no ``PYTHON*`` variables, no user site) and sets its ``sys.path`` to the
parent's search path with the working directory removed and this package's root appended
last (so it can find :mod:`meshes` but never shadow an installed module).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

__all__ = ["MeshingError", "run_gmsh_job", "DEFAULT_TIMEOUT_S"]

#: Default wall-time limit of one gmsh job (s); ``VPFEA_GMSH_TIMEOUT`` overrides it.
DEFAULT_TIMEOUT_S = 600.0


class MeshingError(RuntimeError):
    """gmsh failed, produced no mesh, or exceeded its time limit."""


#: environment variable carrying the child's sys.path (JSON list)
_PATH_VARIABLE = "VPFEA_GMSH_WORKER_SYS_PATH"
#: the isolated child's first statements: its search path, then the worker module
_BOOT = (
    "import json, os, sys; sys.path[:] = json.loads(os.environ['" + _PATH_VARIABLE + "']); "
    "import runpy; runpy.run_module('meshes._gmsh_worker', run_name='__main__', alter_sys=True)"
)


def worker_sys_path() -> list[str]:
    """The parent's module search path without the working directory ('' or its absolute
    path) and with this package's root last."""
    cwd = os.path.realpath(os.getcwd())
    root = str(Path(__file__).resolve().parent.parent)
    keep = [p for p in sys.path if p and os.path.realpath(p) != cwd and os.path.realpath(p) != root]
    return keep + [root]


def _require_gmsh() -> None:
    """Raise :class:`ModuleNotFoundError` (``name="gmsh"``) if the child could not import gmsh;
    looked up on the parent's path without importing it."""
    import importlib.util

    try:
        found = importlib.util.find_spec("gmsh") is not None
    except (ImportError, ValueError):
        found = False
    if not found:
        raise ModuleNotFoundError("No module named 'gmsh' (meshing needs it: pip install 'vpfea[mesh]')", name="gmsh")


def run_gmsh_job(job: str, payload: dict, timeout_s: float | None = None, verbose: bool = False) -> dict:
    """Run ``meshes._gmsh_jobs.<job>(payload)`` in a child process; return its JSON result.
    Without gmsh (the ``mesh`` extra) a :class:`ModuleNotFoundError` naming it, before any child starts."""
    _require_gmsh()
    if timeout_s is None:
        timeout_s = float(os.environ.get("VPFEA_GMSH_TIMEOUT", DEFAULT_TIMEOUT_S))
    request = json.dumps({"job": job, "payload": payload, "verbose": bool(verbose)})
    env = dict(os.environ)
    env[_PATH_VARIABLE] = json.dumps(worker_sys_path())
    env.setdefault("OMP_NUM_THREADS", "1")
    try:
        proc = subprocess.run(
            [sys.executable, "-I", "-c", _BOOT],
            input=request,
            capture_output=True,
            text=True,
            timeout=timeout_s,
            env=env,
        )
    except subprocess.TimeoutExpired:
        raise MeshingError(
            f"gmsh job {job!r} exceeded its time limit of {timeout_s:g} s "
            "(coarsen the mesh or raise VPFEA_GMSH_TIMEOUT)"
        ) from None
    if verbose and proc.stderr:
        sys.stderr.write(proc.stderr)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    reply = json.loads(lines[-1]) if lines else None
    if proc.returncode != 0 or reply is None or not reply.get("ok"):
        detail = (reply or {}).get("error") or proc.stderr.strip()[-2000:] or f"exit code {proc.returncode}"
        raise MeshingError(f"gmsh job {job!r} failed: {detail}")
    return reply["result"]
