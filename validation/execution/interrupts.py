"""Ctrl-C during a grid: telling a wrapped interrupt from a failed point, and holding an
interrupt back while a blocking call (a Dask fetch, a cluster start, a cache write) finishes.

Used by :func:`~validation.execution.executors.call_point` (an interrupt is never recorded
as a failed point), :class:`~validation.execution.dask_executor.DaskExecutor` and
:class:`~validation.execution.runner.GridRunner` (a record is written whole or not at all).
"""

from __future__ import annotations

import contextlib

__all__ = ["interrupted", "sigint_deferred"]


def interrupted(exc: BaseException) -> bool:
    """Is a Ctrl-C behind ``exc``?  A KeyboardInterrupt raised inside a callback of compiled code
    comes back wrapped: numba's dispatcher reports "SystemError: ... returned a result with an
    exception set" with the interrupt as its context (a Ctrl-C while a cached kernel unpickles
    its constants).  Recording that as a failed point would swallow the Ctrl-C."""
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
    """Hold Ctrl-C back during a blocking Dask call (a result fetch, a cluster start): an
    interrupt inside one leaves half-done state that distributed reports with a traceback.
    A Ctrl-C meanwhile is raised as :class:`KeyboardInterrupt` when the block ends.  With
    ``mask`` SIGINT is also blocked at the thread level, so the processes and threads started
    meanwhile (a LocalCluster's workers) inherit the blocked signal and a terminal's Ctrl-C,
    which reaches the whole process group, does not kill them: the client shuts them down."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list = []
    old_handler = signal.signal(signal.SIGINT, lambda signum, frame: caught.append(signum))
    old_mask = None
    if mask and hasattr(signal, "pthread_sigmask"):
        old_mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        if old_mask is not None:
            signal.pthread_sigmask(signal.SIG_SETMASK, old_mask)  # a pending SIGINT lands in `caught`
        signal.signal(signal.SIGINT, old_handler)
    if caught:
        raise KeyboardInterrupt
