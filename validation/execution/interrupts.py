"""Ctrl-C and SIGTERM during a command: one exception type, one flag, deterministic exit codes.

* :func:`handle_signals` (entered by ``vpfea``'s ``main``) installs handlers for SIGINT and
  SIGTERM that record the signal and raise :class:`Interrupted` (exit 130) or
  :class:`Terminated` (exit 143).  Both subclass :class:`KeyboardInterrupt`, so every
  ``except KeyboardInterrupt`` of the suite and of its libraries treats them alike.
* The record survives the exception: a :class:`KeyboardInterrupt` can be *swallowed* on the
  way up (a C routine that clears errors, such as a dict look-up calling a Python ``__eq__``
  inside numba's dispatcher, or a ctypes callback of LLVM during compilation), or come back as
  another error (numba's "SystemError: ... returned a result with an exception set", a
  "RuntimeError: no compiled object yet" of a compilation cut short).  :func:`requested` and
  :func:`check` read the record, so the grid runner refuses to cache a point computed while an
  interrupt was pending and ``main`` exits 130/143 whatever exception (or none) came back.
* Why a subclass: CPython (3.8 to at least 3.12) sets its "unhandled KeyboardInterrupt" flag
  when an ``exec()`` of a source string (numba's generated code, a dataclass) ends with an
  exception whose type *is* ``KeyboardInterrupt``, even if the caller catches it later; a
  process started with ``python -m`` then kills itself with SIGINT at exit (return code -2)
  instead of exiting 130.  The flag compares the exact type, so a subclass never sets it;
  :func:`clear_unhandled_flag` resets it for a plain one raised by a library.
* An interrupt raised inside a callback from C code cannot propagate (CPython reports it as
  "Exception ignored ..." through :data:`sys.unraisablehook`); under :func:`handle_signals` it is
  recorded already and that report is dropped.
* :func:`sigint_deferred` holds both signals back while a blocking call (a Dask fetch, a
  cluster start or close, a cache write) finishes, then delivers them.
* :func:`interrupted` tells a wrapped interrupt from a failed point.
"""

from __future__ import annotations

import contextlib
import signal
import threading

__all__ = [
    "Interrupted",
    "Terminated",
    "handle_signals",
    "requested",
    "check",
    "interrupted",
    "sigint_deferred",
    "clear_unhandled_flag",
]


class Interrupted(KeyboardInterrupt):
    """SIGINT (Ctrl-C) received while a ``vpfea`` command ran: exit 130."""

    exit_code = 130
    word = "interrupted"


class Terminated(Interrupted):
    """SIGTERM received while a ``vpfea`` command ran: exit 143."""

    exit_code = 128 + int(getattr(signal, "SIGTERM", 15))
    word = "terminated"


_SIGNALS = tuple(s for s in (getattr(signal, "SIGINT", None), getattr(signal, "SIGTERM", None)) if s is not None)
#: signals received by the handlers of :func:`handle_signals` (in order)
_received: list[int] = []
#: after the first interrupt was handled: record further signals, do not raise (the exit path)
_quiet = [False]


def _exception(signum: int) -> Interrupted:
    return Terminated() if signum == getattr(signal, "SIGTERM", None) else Interrupted()


def _handler(signum, frame):
    _received.append(signum)
    if _quiet[0]:
        return
    raise _exception(signum)


def requested() -> Interrupted | None:
    """The exception of the first signal received under :func:`handle_signals` (None: none)."""
    return _exception(_received[0]) if _received else None


def check() -> None:
    """Raise the pending interrupt, if a signal was received (its first exception may have been
    swallowed on the way up)."""
    exc = requested()
    if exc is not None:
        raise exc


def clear_unhandled_flag() -> None:
    """Reset CPython's "unhandled KeyboardInterrupt" flag (see the module docstring): every
    ``exec`` of a string resets it before it runs, so an empty one clears it."""
    exec("", {})


@contextlib.contextmanager
def handle_signals(keep_quiet: bool = False):
    """Handle SIGINT and SIGTERM as :class:`Interrupted` / :class:`Terminated` inside the block
    (main thread only; elsewhere nothing changes).  The record of received signals is cleared on
    entry.  :func:`quiet` (the exit path) stops raising; with ``keep_quiet`` the handlers stay
    installed, recording only, after an interrupted block (the process is exiting: a second
    Ctrl-C must not cut its clean-up short), else the previous handlers come back."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    import sys

    del _received[:]
    _quiet[0] = False
    old = {s: signal.signal(s, _handler) for s in _SIGNALS}
    old_hook = sys.unraisablehook

    def unraisable(info):
        # an interrupt raised inside a callback from C (LLVM's object cache calling numba) cannot
        # propagate; it is recorded already, so its "Exception ignored" traceback is not printed
        if isinstance(info.exc_value, KeyboardInterrupt) and _received:
            return
        old_hook(info)

    sys.unraisablehook = unraisable
    try:
        yield
    finally:
        if keep_quiet and _received:
            _quiet[0] = True
        else:
            for s, h in old.items():
                signal.signal(s, h if h is not None else signal.SIG_DFL)
            sys.unraisablehook = old_hook
            _quiet[0] = False
            del _received[:]  # a later library call (no command running) starts clean


def quiet() -> None:
    """From now on the handlers of :func:`handle_signals` record signals without raising."""
    _quiet[0] = True


def interrupted(exc: BaseException) -> bool:
    """Is a Ctrl-C behind ``exc``?  A KeyboardInterrupt raised inside a callback of compiled code
    comes back wrapped: numba's dispatcher reports "SystemError: ... returned a result with an
    exception set" with the interrupt as its context (a Ctrl-C while a cached kernel unpickles
    its constants).  Recording that as a failed point would swallow the Ctrl-C.  A signal
    recorded by :func:`handle_signals` counts too (its exception may have been lost)."""
    if _received:
        return True
    seen = set()
    e: BaseException | None = exc
    while e is not None and id(e) not in seen:
        if isinstance(e, KeyboardInterrupt):
            return True
        seen.add(id(e))
        e = e.__cause__ or e.__context__
    return False


@contextlib.contextmanager
def sigint_deferred(mask: bool = False):
    """Hold Ctrl-C and SIGTERM back during a blocking call (a result fetch, a cluster start or
    close, a cache write): an interrupt inside one leaves half-done state that distributed
    reports with a traceback.  A signal meanwhile is delivered to the previous handler when the
    block ends (under :func:`handle_signals`: :class:`Interrupted` / :class:`Terminated`; else a
    :class:`KeyboardInterrupt` for SIGINT and the default action for SIGTERM).  With ``mask``
    SIGINT is also blocked at the thread level, so the processes and threads started meanwhile
    (a LocalCluster's workers) inherit the blocked signal and a terminal's Ctrl-C, which reaches
    the whole process group, does not kill them: the client shuts them down.  (SIGTERM is not
    masked: a nanny stops its worker with it.)"""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list = []

    def record(signum, frame):
        caught.append(signum)

    old = {s: signal.signal(s, record) for s in _SIGNALS}
    old_mask = None
    if mask and hasattr(signal, "pthread_sigmask"):
        old_mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        if old_mask is not None:
            signal.pthread_sigmask(signal.SIG_SETMASK, old_mask)  # a pending SIGINT lands in `caught`
        for s, h in old.items():
            signal.signal(s, h if h is not None else signal.SIG_DFL)
    if caught:
        _deliver(caught[0], old.get(caught[0]))


def _deliver(signum: int, handler) -> None:
    """Run ``handler`` (the one in place before a deferral) for a held-back signal."""
    if callable(handler):
        handler(signum, None)
        return
    if handler == signal.SIG_IGN:
        return
    if signum == getattr(signal, "SIGINT", None):
        raise KeyboardInterrupt
    signal.raise_signal(signum)  # SIG_DFL of SIGTERM: the default action, as without the deferral
