"""The thread count of the OpenBLAS that numpy and scipy bundle, read and set at run time.

The suite's dense linear algebra is small blocks (a rod's KKT block of tens to a few hundred
unknowns, batched over the rods; the VP's Jacobians of up to a few hundred coordinates), where
OpenBLAS's threads buy little and, on a machine whose cores are busy (two ``vpfea validate``
worker processes, two pytest-xdist workers, a user's other work), cost a great deal: its threads
spin while they wait.  Measured on this project's 2-core machine under load (load average 6):
a batched ``numpy.linalg.solve`` of 6 x 320 x 320 took 254 ms with 2 OpenBLAS threads against
7.8 ms with 1; 8 x 40 x 40 took 0.27 ms against 0.14 ms.

:func:`set_threads` calls the libraries' own ``openblas_set_num_threads`` (through ctypes, so it
works after numpy is imported); :func:`default_for_cli` is what the ``vpfea`` command does at start:
one thread unless the user chose (``VPFEA_BLAS_THREADS``, or the standard ``OPENBLAS_NUM_THREADS``
/ ``OMP_NUM_THREADS``), and the same choice exported to the worker processes it starts.  The
library itself never changes the thread count on import.
"""

from __future__ import annotations

import ctypes
import glob
import os

__all__ = ["set_threads", "threads", "default_for_cli", "ENV", "STANDARD_ENV"]

#: the suite's own variable: BLAS threads of ``vpfea`` (a positive integer)
ENV = "VPFEA_BLAS_THREADS"
#: variables through which a user already chose a thread count (honoured as they are)
STANDARD_ENV = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")

_SET = tuple(f"{p}set_num_threads{s}" for p in ("scipy_openblas_", "openblas_") for s in ("64_", ""))
_GET = tuple(f"{p}get_num_threads{s}" for p in ("scipy_openblas_", "openblas_") for s in ("64_", ""))


def _libraries() -> list:
    """(name, handle) of every OpenBLAS bundled with numpy and scipy (``numpy.libs``, ``scipy.libs``)."""
    import numpy

    out = []
    roots = [("numpy", numpy)]
    try:
        import scipy

        roots.append(("scipy", scipy))
    except ImportError:  # pragma: no cover -- scipy is a dependency
        pass
    for name, pkg in roots:
        site = os.path.dirname(os.path.dirname(pkg.__file__))
        for lib in sorted(glob.glob(os.path.join(site, f"{name}.libs", "*openblas*"))):
            try:
                out.append((os.path.basename(lib), ctypes.CDLL(lib)))
            except OSError:  # pragma: no cover -- a library that does not load is not ours to set
                continue
    return out


def _call(handle, names, *args):
    for sym in names:
        fn = getattr(handle, sym, None)
        if fn is not None:
            return fn(*args)
    return None


def set_threads(n: int) -> list[str]:
    """Set every bundled OpenBLAS to ``n`` threads (n >= 1); returns the libraries set."""
    if not isinstance(n, int) or isinstance(n, bool) or n < 1:
        from .results import InputError

        raise InputError(f"BLAS threads: {n!r} is not allowed; a positive integer (1, 2, ...) is")
    done = []
    for name, h in _libraries():
        fn = next((getattr(h, s) for s in _SET if hasattr(h, s)), None)
        if fn is not None:
            fn(ctypes.c_int(n))
            done.append(name)
    return done


def threads() -> dict:
    """{library: its current OpenBLAS thread count} for every bundled OpenBLAS found."""
    out = {}
    for name, h in _libraries():
        got = _call(h, _GET)
        if got is not None:
            out[name] = int(got)
    return out


def default_for_cli(environ=None) -> str:
    """What ``vpfea`` does at start: ``VPFEA_BLAS_THREADS`` if set, else nothing when the user set
    ``OPENBLAS_NUM_THREADS`` or ``OMP_NUM_THREADS``, else one thread.  The choice is also put in
    ``OPENBLAS_NUM_THREADS`` of ``environ`` (default ``os.environ``) for worker processes started
    later.  Returns a one-line description (for the report's environment table)."""
    env = os.environ if environ is None else environ
    raw = env.get(ENV)
    if raw is None and any(env.get(v) for v in STANDARD_ENV):
        chosen = next(f"{v}={env[v]}" for v in STANDARD_ENV if env.get(v))
        return f"as set by the user ({chosen})"
    n = 1
    if raw is not None:
        try:
            n = int(raw)
        except ValueError:
            n = 0
        if n < 1:
            from .results import InputError

            raise InputError(f"{ENV}={raw!r} is not allowed; a positive integer (1, 2, ...) is")
    env["OPENBLAS_NUM_THREADS"] = str(n)
    set_threads(n)
    return f"{n} ({ENV})" if raw is not None else f"{n} (vpfea's default; {ENV}=N to change)"
