"""The coupled unknowns along a monolithic Newmark run: warm starts for the output's rod solves.

:class:`vp_model.coupled.newmark.MonolithicNewmark` solves the rods' unknowns together with the
core at every step, so after a run the rods are known at every step point.  The energies of
:func:`vp_model.dynamics.simulation.simulate` (:mod:`vp_model.dynamics.energy`) re-solve the
rods at every output sample and step point (to the rods' own tolerance, 1e-9); :class:`JointPath`
gives those at a step point (every step point, and every output sample of a run whose step is
aligned to the output spacing) the recorded unknowns as their start.  Only a start: the solve
itself, and so every energy, is the same as from any other start, to the rods' tolerance.
Units: SI (t in s; the unknowns in their own units, :mod:`vp_model.coupled.system`).
"""

from __future__ import annotations

import numpy as np

__all__ = ["JointPath"]


class JointPath:
    """(t, X) of a run's accepted steps, in order; :meth:`start` the rods' start at any t."""

    def __init__(self, t0_s: float | None = None, X0=None):
        self._t: list[float] = []
        self._X: list[np.ndarray] = []
        self._arrays = None
        if t0_s is not None:  # the run's start
            self.record(t0_s, X0)

    def __len__(self) -> int:
        return len(self._t)

    def record(self, t_s: float, X) -> None:
        """Keep the coupled unknowns X (n,) at step time ``t_s`` (s); times must increase."""
        t_s = float(t_s)
        if self._t and not t_s > self._t[-1]:
            return
        self._t.append(t_s)
        self._X.append(np.array(X, dtype=float))
        self._arrays = None

    def start(self, t_s: float):
        """X (n,) recorded at the step time ``t_s`` (s), or None if no step ended there.

        Between step points the rods' own predictor from the previous solve (the exact dy/dq of
        :class:`~vp_model.coupled.condensed_rods.CondensedRods`) is the better start: measured on
        the 2.56 s rod 1-1 10 N run (tied, mu 0), the linear interpolation of the recorded X
        took 8.8 chord iterations per output sample against the predictor's 7.3, while a
        recorded step point took 4.3 against 7.6."""
        if not self._t:
            return None
        if self._arrays is None:
            self._arrays = (np.array(self._t), np.array(self._X))
        T, X = self._arrays
        k = int(np.searchsorted(T, t_s))
        if k < T.size and T[k] == t_s:
            return X[k].copy()
        return None
