"""Where a time response starts and what it samples: the initial state and the output times of
:func:`vp_model.dynamics.simulation.simulate`.

Initial states (:data:`vp_model.dynamics.drivers.START_RULES`): released from straight (q = 0,
exact here), from the zero-actuation static equilibrium (Sec. 6.1), or given (``q0``,
``qdot0``).  With torsion (:meth:`vp_model.options.VPOptions.torsion_for`) the coordinates are
(S, 3) = (beta, gamma, tau): a given (S, 2) state has zero twist, and the equilibrium start takes
the statics' twist (``details["twist_per_m"]``, rad/m) where it reports one, else zero.
"""

from __future__ import annotations

import numpy as np

from ..kinematics import as_coordinates
from ..results import InputError
from ..statics.solve import solve_static

__all__ = ["output_times", "initial_state"]


def output_times(t_end_s: float, dt_out: float) -> np.ndarray:
    """k dt_out up to t_end_s, and t_end_s itself (s)."""
    t_out = np.arange(0.0, t_end_s + 0.5 * dt_out, dt_out)
    t_out = t_out[t_out <= t_end_s + 1e-12 * t_end_s]
    if t_out[-1] < t_end_s * (1 - 1e-12):
        t_out = np.append(t_out, t_end_s)
    return t_out


def _coordinates(value, S: int, nc: int, name: str) -> np.ndarray:
    """A given state as (S, nc): (S, 2) padded with zero twist when nc = 3; a twist refused when nc = 2."""
    try:
        q = np.array(as_coordinates(np.asarray(value, dtype=float), S), dtype=float)
    except ValueError as exc:
        raise InputError(f"{name}: {exc}", field=name) from None
    if q.shape[-1] == 3 and nc == 2:
        raise InputError(
            f"{name} of shape (S, 3) carries a twist, but this run is torsion-free (S, 2): "
            "torsion=False or a planar run",
            field=name,
        )
    if q.shape[-1] == 2 and nc == 3:
        q = np.concatenate([q, np.zeros((S, 1))], -1)
    return q


def initial_state(design, load, opts, planar: bool, S: int, start, q0, qdot0, torsion: bool = False):
    """(q (S, nc), q-dot (S, nc), start rule) for :func:`~vp_model.dynamics.simulation.simulate`;
    nc = 3 with ``torsion`` (beta, gamma, tau), else 2 (1/m, rad/m and their rates)."""
    nc = 3 if torsion else 2
    if q0 is not None:
        q_init = _coordinates(q0, S, nc, "q0")
        start_rule = "given"
    elif start == "equilibrium":
        st = solve_static(design, load.without_tensions(), opts, planar=planar, torsion=torsion)
        if not st.converged:
            raise RuntimeError(f"zero-actuation equilibrium for the initial state failed: {st.message}")
        q_init = np.array(st.curvatures_per_m, dtype=float)
        if torsion:
            from .modes_twist import twist_of

            q_init = np.concatenate([q_init[:, :2], twist_of(st, S)[0][:, None]], -1)
        start_rule = "equilibrium"
    else:
        q_init = np.zeros((S, nc))
        start_rule = "straight"
    qd_init = np.zeros((S, nc)) if qdot0 is None else _coordinates(qdot0, S, nc, "qdot0")
    if planar and (np.any(q_init[:, 1] != 0) or np.any(qd_init[:, 1] != 0)):
        raise ValueError("planar=True needs gamma = 0 and gamma-dot = 0 initially")
    return q_init, qd_init, start_rule
