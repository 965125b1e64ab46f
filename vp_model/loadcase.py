"""Load cases: rod tensions and gravity (the inputs of Eqs. (30)-(31), (51)), and time-varying tensions."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Mapping, Sequence

import numpy as np

from .design import RobotDesign

__all__ = ["LoadCase", "TensionInput", "STANDARD_GRAVITY_M_S2"]

#: Gravitational acceleration g (m/s^2).  Table 1's value was lost; standard gravity assumed.
STANDARD_GRAVITY_M_S2 = 9.81


@dataclass(frozen=True)
class LoadCase:
    """Rod tensions at the base T_{j,base} (N) and gravity.

    ``tensions_n`` maps rod names ("1-1", "2-2", ...) to the axial force applied at the
    rod's base (N, positive = pulled); rods not named carry none.  Gravity acts with
    magnitude ``gravity_m_s2`` along the unit vector ``gravity_direction`` given in the
    base frame (Eq. (30): -x0 for the prototype); magnitude 0 switches it off.
    """

    tensions_n: Mapping[str, float] = field(default_factory=dict)
    gravity_m_s2: float = STANDARD_GRAVITY_M_S2
    gravity_direction: tuple[float, float, float] = (-1.0, 0.0, 0.0)
    name: str = ""

    def __post_init__(self) -> None:
        t = {str(k): float(v) for k, v in dict(self.tensions_n).items()}
        for k, v in t.items():
            if not math.isfinite(v):
                raise ValueError(f"LoadCase.tensions_n[{k!r}] must be finite, got {v!r}")
        object.__setattr__(self, "tensions_n", t)
        if not (math.isfinite(self.gravity_m_s2) and self.gravity_m_s2 >= 0):
            raise ValueError(f"LoadCase.gravity_m_s2 must be >= 0 (m/s^2), got {self.gravity_m_s2!r}")
        g = np.asarray(self.gravity_direction, dtype=float)
        if g.shape != (3,) or not np.all(np.isfinite(g)) or np.linalg.norm(g) == 0:
            raise ValueError(
                f"LoadCase.gravity_direction must be a nonzero 3-vector, got {self.gravity_direction!r}"
            )
        object.__setattr__(self, "gravity_direction", tuple(float(x) for x in g / np.linalg.norm(g)))

    @property
    def gravity_vector_m_s2(self) -> np.ndarray:
        """g * direction (m/s^2) in the base frame."""
        return self.gravity_m_s2 * np.asarray(self.gravity_direction)

    def tension_vector(self, design: RobotDesign) -> np.ndarray:
        """Tensions ordered as Eq. (51) (N); unknown rod names raise ValueError."""
        names = design.rod_names
        for k in self.tensions_n:
            if k not in names:
                raise ValueError(
                    f"tension on unknown rod {k!r}; this design has rods {', '.join(names) or 'none'}"
                )
        return np.array([self.tensions_n.get(n, 0.0) for n in names])

    def label(self) -> str:
        if self.name:
            return self.name
        parts = [f"T{k}={v:g}N" for k, v in self.tensions_n.items() if v]
        return ", ".join(parts) or "zero actuation"


@dataclass(frozen=True)
class TensionInput:
    """Rod base tensions T_j(t) (N): a step, a ramp or a sampled time series.

    ``kind="step"``: ``initial_n`` before ``t_start_s``, ``tensions_n`` from it on (the
    paper's case studies: a step at t = 0 from zero).  ``kind="ramp"``: linear from
    ``initial_n`` to ``tensions_n`` over [t_start_s, t_start_s + duration_s].
    ``kind="samples"``: piecewise-linear through ``samples_n[rod]`` at ``times_s``, held
    constant outside.  Rods not named carry no tension.
    """

    kind: str = "step"
    tensions_n: Mapping[str, float] = field(default_factory=dict)
    initial_n: Mapping[str, float] = field(default_factory=dict)
    t_start_s: float = 0.0
    duration_s: float = 0.0
    times_s: tuple = ()
    samples_n: Mapping[str, tuple] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.kind not in ("step", "ramp", "samples"):
            raise ValueError(f"TensionInput.kind must be 'step', 'ramp' or 'samples', got {self.kind!r}")
        if not (np.isfinite(self.t_start_s) and self.t_start_s >= 0):
            raise ValueError(f"TensionInput.t_start_s must be >= 0 (s), got {self.t_start_s!r}")
        if self.kind == "ramp" and not (self.duration_s > 0):
            raise ValueError(f"TensionInput.duration_s must be > 0 (s) for a ramp, got {self.duration_s!r}")
        if self.kind == "samples":
            t = np.asarray(self.times_s, dtype=float)
            if t.ndim != 1 or t.size < 2 or np.any(np.diff(t) <= 0):
                raise ValueError("TensionInput.times_s must be at least two increasing times (s)")
            for rod, vals in self.samples_n.items():
                if np.asarray(vals).shape != t.shape:
                    raise ValueError(f"TensionInput.samples_n[{rod!r}] must have one value per time "
                                     f"({t.size}), got shape {np.asarray(vals).shape}")

    @classmethod
    def step(cls, tensions_n: Mapping[str, float], t_start_s: float = 0.0,
             initial_n: Mapping[str, float] | None = None) -> "TensionInput":
        return cls("step", dict(tensions_n), dict(initial_n or {}), t_start_s)

    @classmethod
    def ramp(cls, tensions_n: Mapping[str, float], duration_s: float, t_start_s: float = 0.0,
             initial_n: Mapping[str, float] | None = None) -> "TensionInput":
        return cls("ramp", dict(tensions_n), dict(initial_n or {}), t_start_s, duration_s)

    @classmethod
    def sampled(cls, times_s: Sequence[float], samples_n: Mapping[str, Sequence[float]]) -> "TensionInput":
        return cls("samples", times_s=tuple(float(t) for t in times_s),
                   samples_n={k: tuple(float(v) for v in vals) for k, vals in samples_n.items()})

    def rods(self) -> set[str]:
        return set(self.tensions_n) | set(self.initial_n) | set(self.samples_n)

    def compile(self, design: RobotDesign) -> tuple[Callable[[float], np.ndarray], list[float], np.ndarray]:
        """(T(t) -> (R,) in Eq. (51) order, breakpoints in time (s), max |T| per rod)."""
        names = design.rod_names
        for k in self.rods():
            if k not in names:
                raise ValueError(f"tension on unknown rod {k!r}; this design has rods {', '.join(names)}")

        def vec(mapping):
            return np.array([float(mapping.get(n, 0.0)) for n in names])

        if self.kind == "samples":
            t = np.asarray(self.times_s, dtype=float)
            vals = np.array([np.asarray(self.samples_n.get(n, np.zeros(t.size)), dtype=float) for n in names])

            def fun(tt: float) -> np.ndarray:
                return np.array([np.interp(tt, t, v) for v in vals])
            return fun, [], np.max(np.abs(vals), axis=1)
        T0, T1 = vec(self.initial_n), vec(self.tensions_n)
        t0 = float(self.t_start_s)
        if self.kind == "step":
            def fun(tt: float) -> np.ndarray:
                return T1 if tt >= t0 else T0
            return fun, ([t0] if t0 > 0 else []), np.maximum(np.abs(T0), np.abs(T1))
        t1 = t0 + float(self.duration_s)

        def fun(tt: float) -> np.ndarray:
            lam = min(max((tt - t0) / (t1 - t0), 0.0), 1.0)
            return T0 + lam * (T1 - T0)
        return fun, [b for b in (t0, t1) if b > 0], np.maximum(np.abs(T0), np.abs(T1))

    def describe(self) -> dict:
        out = {"kind": self.kind}
        if self.kind == "samples":
            out.update(times_s=list(self.times_s), samples_n={k: list(v) for k, v in self.samples_n.items()})
        else:
            out.update(tensions_n=dict(self.tensions_n), initial_n=dict(self.initial_n), t_start_s=self.t_start_s)
            if self.kind == "ramp":
                out["duration_s"] = self.duration_s
        return out

