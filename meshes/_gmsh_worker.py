"""Child-process entry point of :func:`meshes._gmsh.run_gmsh_job` (reads JSON on stdin)."""

from __future__ import annotations

import json
import sys
import traceback


def main() -> int:
    request = json.loads(sys.stdin.read())
    import gmsh

    from meshes import _gmsh_jobs

    job = getattr(_gmsh_jobs, request["job"], None)
    if job is None or request["job"].startswith("_"):
        print(json.dumps({"ok": False, "error": f"unknown gmsh job {request['job']!r}"}))
        return 1
    gmsh.initialize(["-noenv"], readConfigFiles=False, interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 1 if request.get("verbose") else 0)
        gmsh.option.setNumber("General.NumThreads", 1)
        gmsh.logger.start()
        try:
            result = job(gmsh, request["payload"])
        except Exception as exc:  # gmsh raises plain Exception
            log = [ln for ln in gmsh.logger.get() if ln.startswith(("Error", "Warning"))][-5:]
            msg = f"{type(exc).__name__}: {exc}"
            if log:
                msg += " | gmsh log: " + " / ".join(log)
            if request.get("verbose"):
                traceback.print_exc()
            print(json.dumps({"ok": False, "error": msg}))
            return 1
        print(json.dumps({"ok": True, "result": result}))
        return 0
    finally:
        gmsh.finalize()


if __name__ == "__main__":
    sys.exit(main())
