"""Run gmsh safely: in a child process, without GUI, with a time limit, errors as exceptions.

gmsh is a C++ library: a failed call can leave its global state "busy" and a meshing
call cannot be interrupted from Python.  Every gmsh job therefore runs in a fresh child
process (``python -m meshes._gmsh_worker``) that initialises gmsh, runs one job of
:mod:`meshes._gmsh_jobs` inside ``try/finally: gmsh.finalize()``, and reports JSON.  The
parent enforces ``timeout_s`` (killing the child), and turns a nonzero exit, a gmsh
exception or an empty mesh into :class:`MeshingError` with gmsh's last messages.
gmsh is never imported by the parent process.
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


def run_gmsh_job(job: str, payload: dict, timeout_s: float | None = None, verbose: bool = False) -> dict:
    """Run ``meshes._gmsh_jobs.<job>(payload)`` in a child process; return its JSON result."""
    if timeout_s is None:
        timeout_s = float(os.environ.get("VPFEA_GMSH_TIMEOUT", DEFAULT_TIMEOUT_S))
    request = json.dumps({"job": job, "payload": payload, "verbose": bool(verbose)})
    root = str(Path(__file__).resolve().parent.parent)
    env = dict(os.environ)
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env.setdefault("OMP_NUM_THREADS", "1")
    try:
        proc = subprocess.run([sys.executable, "-m", "meshes._gmsh_worker"], input=request,
                              capture_output=True, text=True, timeout=timeout_s, env=env)
    except subprocess.TimeoutExpired:
        raise MeshingError(f"gmsh job {job!r} exceeded its time limit of {timeout_s:g} s "
                           "(coarsen the mesh or raise VPFEA_GMSH_TIMEOUT)") from None
    if verbose and proc.stderr:
        sys.stderr.write(proc.stderr)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    reply = json.loads(lines[-1]) if lines else None
    if proc.returncode != 0 or reply is None or not reply.get("ok"):
        detail = (reply or {}).get("error") or proc.stderr.strip()[-2000:] or f"exit code {proc.returncode}"
        raise MeshingError(f"gmsh job {job!r} failed: {detail}")
    return reply["result"]
