"""The model contract's call forms for the FE models, with the deprecated one still accepted.

Every model of the suite is called as ``solve_modes(design, load=None, n_modes=6,
options=None)``.  Before the contract the FE models took ``solve_modes(design, n_modes,
options, ...)``; :func:`modes_call` keeps that order working during the transition: when
the second positional argument is an integer (a load case never is) the positional
arguments are read in the old order.  Nothing is emitted.  Deprecated: call with the
contract's order (or by keyword).
"""

from __future__ import annotations

import functools
import numbers

__all__ = ["modes_call", "small_deflection_warnings", "SMALL_DEFLECTION_LIMIT"]


def _is_count(x) -> bool:
    return isinstance(x, numbers.Integral) and not isinstance(x, bool)


def modes_call(legacy_positional: tuple[str, ...]):
    """Decorate ``solve_modes(design, load, n_modes, options, ...)`` to accept the old order.

    ``legacy_positional`` names the old positional parameters after ``design``, e.g.
    ``("n_modes", "options", "load")``.  The decorated function keeps its signature
    (``inspect.signature`` follows ``__wrapped__``).
    """

    def decorate(fn):
        @functools.wraps(fn)
        def wrapper(design, *args, **kwargs):
            if args and _is_count(args[0]):
                if len(args) > len(legacy_positional):
                    raise TypeError(
                        f"{fn.__name__}() takes at most {len(legacy_positional) + 1} positional "
                        f"arguments in the (deprecated) form {fn.__name__}(design, "
                        f"{', '.join(legacy_positional)})"
                    )
                for name, value in zip(legacy_positional, args):
                    if name in kwargs:
                        raise TypeError(f"{fn.__name__}() got multiple values for argument {name!r}")
                    kwargs[name] = value
                args = ()
            return fn(design, *args, **kwargs)

        return wrapper

    return decorate


#: a linear (small-deflection) model is flagged when a disk moves more than this fraction of
#: the robot's length (rotations ~ 0.05 rad and beyond: the omitted geometric nonlinearity shows)
SMALL_DEFLECTION_LIMIT = 0.05


def small_deflection_warnings(design, disk_displacements_m, model: str) -> list[str]:
    """Warnings for a linear model whose answer is outside its validity (large deflection)."""
    import numpy as np

    u = np.asarray(disk_displacements_m, float)
    worst = float(np.max(np.linalg.norm(u, axis=-1))) if u.size else 0.0
    ratio = worst / design.length_m
    if ratio <= SMALL_DEFLECTION_LIMIT:
        return []
    return [
        f"{model} is a linear (small-deflection) model and its largest disk displacement is "
        f"{worst * 1e3:.3g} mm, {ratio * 100:.3g} % of the robot's length {design.length_m * 1e3:.4g} mm "
        f"(validity ~ {SMALL_DEFLECTION_LIMIT * 100:g} %): the geometric nonlinearity it omits matters here; "
        "use a geometrically exact model (vp, rods)"
    ]
