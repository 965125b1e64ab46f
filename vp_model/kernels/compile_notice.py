"""A visible line while numba compiles the kernels: the first use on a fresh install says so.

On a fresh install (or after the kernels' sources changed) the first command that needs a
compiled kernel compiles it once, 10-90 s on a 2-core machine, and caches it on disk for every
later run (:mod:`vp_model.kernels.jit`).  Without a word that looks like a hang.  :func:`install`
registers a numba event listener (``numba:compile``, which fires on a real compilation only, not
on a load from the cache) that writes to ``stream``::

    vpfea static: compiling the VP's numba kernels once for this install (cached for later
    runs; `vpfea warmup` compiles them all ahead)
      static_newton.newton: 14.2 s

(the first line is one line on the stream)

one line per top-level kernel of :mod:`vp_model` (its callees compile inside it).  The command
line installs it when its progress output is on (not with ``--json``); a library call stays
silent unless the caller installs it (:data:`vp_model.backend.COMPILE_NOTICE`).
"""

from __future__ import annotations

import time

from numba.core import event as _event

__all__ = ["CompileNotice", "install", "uninstall"]

_ACTIVE: list = []


def _kernel_name(dispatcher) -> str | None:
    fn = getattr(dispatcher, "py_func", None)
    mod = getattr(fn, "__module__", "") or ""
    if not mod.startswith("vp_model."):
        return None
    return f"{mod.rsplit('.', 1)[-1]}.{fn.__name__}"


class CompileNotice(_event.Listener):
    """Writes the announcement once, then one line per top-level kernel compiled (with seconds)."""

    def __init__(self, stream, command: str = "vpfea"):
        self.stream = stream
        self.command = command
        self.depth = 0
        self.started = 0.0
        self.current = ""
        self.announced = False
        self.compiled: list = []

    def _write(self, text: str) -> None:
        try:
            self.stream.write(text)
            self.stream.flush()
        except (OSError, ValueError):  # a closed or broken stream never stops a computation
            pass

    def on_start(self, event) -> None:
        name = _kernel_name(event.data.get("dispatcher"))
        if name is None:
            return
        if self.depth == 0:
            if not self.announced:
                self._write(
                    f"{self.command}: compiling the VP's numba kernels once for this install (cached for later "
                    "runs; `vpfea warmup` compiles them all ahead)\n"
                )
                self.announced = True
            self.started = time.perf_counter()
            self.current = name
        self.depth += 1

    def on_end(self, event) -> None:
        if _kernel_name(event.data.get("dispatcher")) is None:
            return
        self.depth = max(self.depth - 1, 0)
        if self.depth == 0:
            dt = time.perf_counter() - self.started
            self.compiled.append((self.current, dt))
            self._write(f"  {self.current}: {dt:.1f} s\n")


def install(stream, command: str = "vpfea") -> CompileNotice:
    """Register a :class:`CompileNotice` writing to ``stream`` (one per process; returns it)."""
    if _ACTIVE:
        _ACTIVE[0].stream = stream
        return _ACTIVE[0]
    notice = CompileNotice(stream, command)
    _event.register("numba:compile", notice)
    _ACTIVE.append(notice)
    return notice


def uninstall() -> None:
    """Remove the listener (tests)."""
    while _ACTIVE:
        _event.unregister("numba:compile", _ACTIVE.pop())
