"""Where the VP model's code runs: the one backend decision of the suite.

Every model and driver of :mod:`vp_model` (statics, coupled contact, modes, dynamics and
their integrators) asks :func:`resolve` which backend to use, and nothing else decides:

``"numba"``
    the compiled kernels of :mod:`vp_model.kernels` (numba is imported, the kernels are
    compiled on first use or loaded from their on-disk cache);
``"numpy"``
    the numpy reference path the kernels are tested against (numpy and scipy only);
``"auto"`` (the default of :class:`vp_model.VPOptions` and of every command)
    a deterministic rule that does not depend on what was imported before:

    1. the environment variable :data:`ENV_VAR` (``VPFEA_BACKEND``) if it is set to
       ``numba`` or ``numpy``; it is read once per process, here, at the first decision
       (the 0.1 spelling ``VPFEA_KERNELS=0|1`` is still read, with a deprecation warning);
    2. a process the command line declared one-off (:func:`declare_one_off`: ``vpfea static``
       and ``vpfea modes``, one solve of a small model, then exit) runs ``numpy``: numba is not
       even imported, which is what such a process would mostly spend its time on (importing
       numba ~0.9 s and loading the cached kernels ~0.5-1.5 s; on a fresh install compiling them,
       10-40 s), against a numpy solve of tens to hundreds of milliseconds at these sizes;
    3. otherwise ``numba`` if numba can be imported, else ``numpy`` (with the reason).

An explicit ``"numba"`` or ``"numpy"`` option is never overridden (the environment variable
only steers ``"auto"``); asking for ``"numba"`` where numba cannot be imported is an
:class:`~vp_model.results.InputError` naming ``backend``.

Where the compiled kernels do not cover a case (for example tolerance-mode friction,
``Friction.tol``, or the paper's iterative contact route) a ``numba`` run takes the numpy
path for that part and says so: every result records what ran in ``result.backend``
(:meth:`Backend.as_dict`: requested, ran, why, and per kernel whether numba compiled it in
this process or loaded it from the cache).
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass, field

from .results import InputError

__all__ = [
    "BACKENDS",
    "ENV_VAR",
    "Backend",
    "resolve",
    "decide",
    "numba_importable",
    "record",
    "record_reference",
    "announce_compilation",
    "declare_one_off",
    "end_one_off",
    "one_off_arcs",
    "ONE_OFF_ARCS",
]

#: The values of ``VPOptions.backend``.
BACKENDS = ("auto", "numba", "numpy")
#: The one environment variable of the backend rule (an override of ``"auto"`` only).
ENV_VAR = "VPFEA_BACKEND"
_LEGACY_VAR = "VPFEA_KERNELS"  # deprecated spelling (0 / 1), read only when ENV_VAR is unset

_ENV: list = []  # [value or None], read once
_NUMBA: list = []  # [(importable, reason)], probed once
_ONE_OFF: list = []  # [reason] once the command line declared the process one-off (rule 2)

#: The largest one-off job (:func:`one_off_arcs`: the core's arcs plus the rods' arcs) rule 2 runs
#: on numpy, per command.  Measured whole ``vpfea`` processes on the prototype (8 disks, 6 rods;
#: quiet 2-core x86_64, kernels cached, numpy path against auto = numba):
#: static, coupled contact, rod 2-1 10 N out of plane: 80 arcs (1 subsegment) 0.78 s against
#: 2.07 s, 160 arcs (2) 1.05 against 2.41 s, 320 arcs (4) 3.24 against 2.21 s; the paper's contact
#: (core arcs only) 0.47-1.28 s against 0.76-1.75 s up to 64 arcs (8 subsegments).  modes, coupled
#: contact: 80 arcs 1.4 s against 2.9 s, 160 arcs 2.1 against 2.2 s.
ONE_OFF_ARCS = {"static": 200, "modes": 120}


def announce_compilation(stream, command: str = "vpfea") -> None:
    """Write a line to ``stream`` whenever numba compiles a kernel of :mod:`vp_model` in this
    process (a fresh install's first use: :mod:`vp_model.kernels.compile_notice`), not when it loads
    one from the cache.  Numba is not imported here: the listener goes in when the kernels are first
    imported (at once if they already are).  The command line calls this when its progress output
    is on."""
    import sys

    from .kernels.notice_request import REQUEST

    REQUEST[:] = [(stream, command)]
    if "vp_model.kernels.jit" in sys.modules:
        from .kernels.compile_notice import install

        install(stream, command)


def one_off_arcs(design, subsegments: int, rod_subsegments: int | None, contact_model: str = "coupled") -> int:
    """The size rule 2 looks at: the core's arcs (``design.n_disks * subsegments``) plus, for the
    coupled contact (``contact_model``), every rod's arcs up to its end disk (``rod_subsegments``
    per spacing, default twice ``subsegments`` as the coupled contact's).  A count, no unit."""
    arcs = int(design.n_disks) * int(subsegments)
    if contact_model == "coupled":
        rs = int(rod_subsegments) if rod_subsegments is not None else 2 * int(subsegments)
        arcs += sum(int(r.termination_disk) for r in design.rods) * rs
    return arcs


def declare_one_off(command: str, arcs: int) -> bool:
    """Declare this process one-off (rule 2 of the module text): ``command`` (``"static"`` or
    ``"modes"``, a key of :data:`ONE_OFF_ARCS`) solves once a model of ``arcs``
    (:func:`one_off_arcs`) and exits.  Where ``arcs`` is at most the command's limit, ``"auto"``
    decides ``numpy`` from now on in this process (the environment variable still comes first);
    returns whether it does.  Called by the command line only, before its solve; the library's
    ``"auto"`` is unchanged, and :func:`end_one_off` ends the declaration."""
    limit = ONE_OFF_ARCS.get(command)
    if limit is None:
        raise InputError(f"command must be one of {', '.join(ONE_OFF_ARCS)}, got {command!r}", field="command")
    if int(arcs) > limit:
        _ONE_OFF[:] = []
        return False
    _ONE_OFF[:] = [
        f"auto: a one-off vpfea {command} of {int(arcs)} arcs (at most {limit}): numpy, faster than "
        "importing numba and loading or compiling the kernels"
    ]
    return True


def end_one_off() -> None:
    """Undo :func:`declare_one_off` (the command line calls it when the command returns, so a
    process that runs several commands, such as a test session, gets rule 3 again)."""
    _ONE_OFF[:] = []


def _env_choice() -> str | None:
    """``VPFEA_BACKEND`` as read at the first decision of this process (None if unset/auto)."""
    if not _ENV:
        raw = os.environ.get(ENV_VAR, "").strip().lower()
        legacy = os.environ.get(_LEGACY_VAR)
        if not raw and legacy is not None:  # the 0.1 switch: 0 -> numpy, 1 -> numba
            warnings.warn(
                f"{_LEGACY_VAR} is deprecated: use {ENV_VAR}=numba|numpy|auto", DeprecationWarning, stacklevel=3
            )
            raw = {"0": "numpy", "1": "numba"}.get(legacy.strip(), legacy.strip().lower())
        if raw in ("", "auto"):
            _ENV.append(None)
        elif raw in ("numba", "numpy"):
            _ENV.append(raw)
        else:
            raise InputError(f"{ENV_VAR}={raw!r}: must be one of auto, numba, numpy", field=ENV_VAR)
    return _ENV[0]


def numba_importable() -> tuple[bool, str]:
    """(can numba be imported here, why not); probed once per process by importing it."""
    if not _NUMBA:
        try:
            import numba  # noqa: F401
        except Exception as exc:  # pragma: no cover - depends on the environment
            _NUMBA.append((False, f"numba cannot be imported ({type(exc).__name__}: {exc})"))
        else:
            _NUMBA.append((True, ""))
    return _NUMBA[0]


def check(requested) -> str:
    """``requested`` validated (one of :data:`BACKENDS`), or :class:`InputError` naming ``backend``."""
    if not isinstance(requested, str) or requested not in BACKENDS:
        raise InputError(f"backend must be one of {', '.join(BACKENDS)}, got {requested!r}", field="backend")
    return requested


def decide(requested: str = "auto") -> tuple[str, str]:
    """(``"numba"`` or ``"numpy"``, the reason) for a requested backend (the rule of the module text)."""
    check(requested)
    if requested == "numpy":
        return "numpy", "requested"
    if requested == "numba":
        ok, why = numba_importable()
        if not ok:
            raise InputError(
                f"backend='numba' was requested but {why}; install the extra 'vpfea[kernels]' or use backend='numpy'",
                field="backend",
            )
        return "numba", "requested"
    env = _env_choice()
    if env == "numpy":
        return "numpy", f"{ENV_VAR}=numpy"
    if env is None and _ONE_OFF:
        return "numpy", _ONE_OFF[0]
    ok, why = numba_importable()
    if env == "numba":
        if not ok:
            raise InputError(f"{ENV_VAR}=numba but {why}", field=ENV_VAR)
        return "numba", f"{ENV_VAR}=numba"
    if ok:
        return "numba", "auto: numba is importable"
    return "numpy", f"auto: {why}"


def resolve(requested: str = "auto") -> str:
    """``"numba"`` or ``"numpy"``: the backend a solve with option ``requested`` runs on."""
    return decide(requested)[0]


@dataclass(frozen=True)
class Backend:
    """What ran: recorded in every VP result (``result.backend``).

    ``requested``: the option (auto, numba, numpy); ``ran``: numba or numpy; ``reason``: why
    (the rule that decided, or why a numba run fell back to numpy for this solve);
    ``kernels``: kernel name -> ``"compiled"`` (numba compiled it in this process),
    ``"loaded"`` (from the on-disk cache) or ``"in memory"`` (already loaded earlier in
    this process).
    """

    requested: str
    ran: str
    reason: str = ""
    kernels: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        return {"requested": self.requested, "ran": self.ran, "reason": self.reason, "kernels": dict(self.kernels)}


def record(requested: str, ran: str, reason: str = "", kernels=None) -> dict:
    """The ``backend`` dict of a result: ``ran`` with ``reason`` and the compile/load status of
    ``kernels`` (names of :func:`vp_model.kernels.jit.status` entries; ``None``: every kernel
    the process has run so far; only asked for on numba).

    The same dict as :func:`record_reference` (the previous code), with the reason of an
    unchanged backend rule and the steady status of every kernel run so far memoised
    (:func:`_status_all`): a warm solve does not scan the registered kernels' statistics."""
    status = {}
    if ran == "numba":
        status = _status_all() if kernels is None else _jit().status(kernels)
    if not reason:
        key = (requested, ran, tuple(_ENV), tuple(_NUMBA), tuple(_ONE_OFF))
        reason = _REASONS.get(key)
        if reason is None:
            reason = decide(requested)[1] if ran == resolve(requested) else "kernel does not cover this case"
            key = (requested, ran, tuple(_ENV), tuple(_NUMBA), tuple(_ONE_OFF))  # the rule's inputs, once read
            _REASONS[key] = reason
    return {"requested": requested, "ran": ran, "reason": reason, "kernels": status}


def record_reference(requested: str, ran: str, reason: str = "", kernels=None) -> dict:
    """:func:`record` as it was (no memo): the tests hold :func:`record` to it."""
    status = {}
    if ran == "numba":
        from .kernels import jit

        status = jit.status(kernels)
    if not reason:
        reason = decide(requested)[1] if ran == resolve(requested) else "kernel does not cover this case"
    return Backend(requested, ran, reason, status).as_dict()


#: (requested, ran, the environment choice and numba probe as read) -> reason (:func:`record`)
_REASONS: dict = {}
#: [(key, the steady status dict, the unseen kernels' overload dicts)] of :func:`_status_all`
_STATUS: list = []


def _jit():
    """:mod:`vp_model.kernels.jit`, imported once (it imports numba: not at this module's import)."""
    if not _JIT:
        from .kernels import jit

        _JIT.append(jit)
    return _JIT[0]


_JIT: list = []


def _status_all() -> dict:
    """``jit.status(None)`` (a new dict), memoised: after a call every kernel it lists is in
    ``jit._SEEN`` (its later status "in memory"), so the answer stands while no kernel is
    registered, no kernel is added to ``_SEEN`` and no unlisted kernel has been run (compiled or
    loaded: its dispatcher has an overload) since (:func:`vp_model.kernels.jit.register` names each
    kernel once, at import: a dispatcher put in place of a registered one is not looked at)."""
    jit = _jit()
    seen = jit._SEEN
    if _STATUS:
        key, steady, unseen = _STATUS[0]
        if (
            key[0] is jit.KERNELS
            and key[1] is seen
            and key[2:] == (len(jit.KERNELS), len(seen))
            and not any(map(len, unseen))
        ):
            return dict(steady)
    out = jit.status(None)
    steady = {n: "in memory" for n in out}  # what status(None) answers from now on
    if all(n in seen for n in out):
        unseen = [d.overloads for n, d in jit.KERNELS.items() if n not in seen]  # their overloads' dicts
        _STATUS[:] = [((jit.KERNELS, seen, len(jit.KERNELS), len(seen)), steady, unseen)]
    return out
