"""Load cases: rod tensions and gravity (the inputs of Eqs. (30)-(31), (51))."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from .design import RobotDesign

__all__ = ["LoadCase", "STANDARD_GRAVITY_M_S2"]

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
