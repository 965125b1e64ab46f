"""What every design of the sweep runs, and the measure its subsegment ladders climb by.

Every design runs the paper's kind of load cases (:func:`load_cases`; tau the design's sampled
``tension_fraction``, T_E :func:`~validation.sweep.space.euler_load_n`):

* ``zero``: gravity only (the outputs tip sag and f1);
* ``proximal``: rod 1-1 (ends at segment 1's last disk) at tau T_E, gravity on;
* ``distal``: the rod of the last segment whose hole is most nearly opposite to 1-1 (2-2 on
  two segments, in the gravity plane as in the paper; on one segment 1-3: the 120 and 240 deg
  holes tie and round-off picks 1-3, out of the gravity plane) at tau T_E;
* ``mixed``: rod 1-1 at tau T_E and the distal rod at tau T_E / 3 (the paper's 25 N + 5-15 N).

Each VP output is computed on a ladder of subsegment counts (:data:`LADDER`, :data:`QUICK_LADDER`)
and compared with its reference by :func:`tip_error_pct` against :data:`TOL_PCT`; a record
counts only if it converged and carries no error.
"""

from __future__ import annotations

import math

import numpy as np

from .space import euler_load_n

__all__ = [
    "LADDER",
    "QUICK_LADDER",
    "ACTUATED_CASES",
    "TOL_PCT",
    "REFINE_GAIN",
    "distal_rod",
    "load_cases",
    "tip_error_pct",
]

#: the subsegment ladders (tip sag, f1, actuated coupled) of the full and the quick run.  The
#: coupled ladder is climbed per case only while the coarser level misses TOL_PCT against the
#: reference (the map needs the smallest level that meets it; a level above it is not computed)
#: and the last step cut the error by at least REFINE_GAIN (an error refinement does not reduce
#: is the model's -- lumping, the contact model -- not its discretisation: a finer level would
#: not meet the tolerance either, and costs ~ n^3; the row says ``stalled``).
#: f1 stays at n = 1: the VP's f1 error is its lumping, which refinement barely moves (the
#: convergence study), and its modes cost ~ n^3 (2.3 s at n = 4 for the prototype).
LADDER = {"sag": (1, 2, 4), "f1": (1,), "coupled": (1, 2, 4)}
QUICK_LADDER = {"sag": (1, 2), "f1": (1,), "coupled": (1, 2)}
ACTUATED_CASES = ("proximal", "distal", "mixed")
TOL_PCT = 1.0
#: a refinement step must cut the error to this fraction of the previous level's to go on
REFINE_GAIN = 0.8


def distal_rod(design) -> str:
    """The last segment's rod whose hole is most nearly opposite rod 1-1 (angle closest to pi)."""
    last = design.n_segments
    rods = [r for r in design.rods if r.segment == last and r.name != "1-1"]
    best = min(rods, key=lambda r: abs(abs(math.remainder(r.angle_rad, 2 * math.pi)) - math.pi))
    return best.name


def load_cases(design, tau: float) -> dict:
    """case name -> LoadCase (gravity 9.81 m/s^2 along -x0 in all of them)."""
    from vp_model.loadcase import LoadCase

    t = tau * euler_load_n(design)
    dist = distal_rod(design)
    return {
        "zero": LoadCase(tensions_n={}, name="zero"),
        "proximal": LoadCase(tensions_n={"1-1": t}, name="proximal"),
        "distal": LoadCase(tensions_n={dist: t}, name="distal"),
        "mixed": LoadCase(tensions_n={"1-1": t, dist: t / 3.0}, name="mixed"),
    }


def _ok(rec) -> bool:
    return bool(rec) and bool(rec.get("converged")) and "error" not in rec


def tip_error_pct(design_len_m: float, rec: dict, ref: dict) -> float | None:
    """|tip - tip_ref| / |tip_ref - straight tip| x 100 (the actuated study's measure)."""
    if not (_ok(rec) and _ok(ref)):
        return None
    tip, rtip = np.asarray(rec["tip_m"]), np.asarray(ref["tip_m"])
    scale = float(np.linalg.norm(rtip - np.array([0.0, 0.0, design_len_m])))
    if scale <= 0:
        return None
    return float(np.linalg.norm(tip - rtip)) / scale * 100.0
