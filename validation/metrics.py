"""Error measures, FFT peaks, convergence orders and Pareto fronts (numpy only).

Disk position errors come in three measures, because the paper's one hides how large
an error is against the deflection it describes:

* **paper %** (Secs. 6.4-6.6, Table 3): |p - p_ref| / |p_ref| * 100, the error relative
  to the disk's distance from the base.  Table 3's "2.2165 %, or 5.3 mm" at disk 8
  (about 239 mm from the base) is this measure (docs/READING-NOTES.md);
* **mm**: |p - p_ref| * 1000;
* **% of deflection**: |p - p_ref| / |p_ref - p_0| * 100 with p_0 the undeformed
  (straight) position: the error relative to how far the disk moved.

Frequencies: error in Hz and in percent of the reference.  An FFT answer carries its bin
width 1/T (T the record length): :func:`fft_peak` returns both, :func:`fft_bin_frequency`
gives where a pure tone lands on a record's grid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "median_timed",
    "warm_timed",
    "warm_record",
    "machine_description",
    "position_errors",
    "PositionErrors",
    "paper_percent",
    "percent_to_mm",
    "frequency_error",
    "fft_peak",
    "fft_bin_frequency",
    "fft_bin_width",
    "observed_order",
    "richardson",
    "ConvergenceFit",
    "fit_convergence",
    "pareto_front",
    "relative_error",
]


@dataclass(frozen=True)
class PositionErrors:
    """Per-disk position errors (arrays of shape (n_disks,))."""

    mm: np.ndarray
    paper_percent: np.ndarray
    deflection_percent: np.ndarray

    @property
    def max_mm(self) -> float:
        return float(np.max(self.mm))

    @property
    def max_paper_percent(self) -> float:
        return float(np.max(self.paper_percent))

    @property
    def max_deflection_percent(self) -> float:
        return float(np.max(self.deflection_percent))

    @property
    def worst_disk(self) -> int:
        """1-based disk with the largest paper-% error."""
        return int(np.argmax(self.paper_percent)) + 1

    def to_dict(self) -> dict:
        return {
            "mm": self.mm.tolist(),
            "paper_percent": self.paper_percent.tolist(),
            "deflection_percent": self.deflection_percent.tolist(),
            "max_mm": self.max_mm,
            "max_paper_percent": self.max_paper_percent,
            "max_deflection_percent": self.max_deflection_percent,
            "worst_disk": self.worst_disk,
        }


def paper_percent(p, p_ref) -> np.ndarray:
    """|p - p_ref| / |p_ref| * 100 per disk (positions in the base frame, rows = disks)."""
    p, p_ref = np.atleast_2d(np.asarray(p, float)), np.atleast_2d(np.asarray(p_ref, float))
    return np.linalg.norm(p - p_ref, axis=-1) / np.linalg.norm(p_ref, axis=-1) * 100.0


def percent_to_mm(percent: float, distance_m: float) -> float:
    """The paper's percentage at a disk ``distance_m`` from the base, in millimetres."""
    return percent / 100.0 * distance_m * 1e3


def position_errors(p, p_ref, p_undeformed=None) -> PositionErrors:
    """All three position measures; ``p_undeformed`` defaults to the straight robot
    (x = y = 0, z = |p_ref|, i.e. each disk's distance along the axis)."""
    p, p_ref = np.atleast_2d(np.asarray(p, float)), np.atleast_2d(np.asarray(p_ref, float))
    if p.shape != p_ref.shape:
        raise ValueError(f"position arrays differ in shape: {p.shape} vs {p_ref.shape}")
    if p_undeformed is None:
        p0 = np.zeros_like(p_ref)
        p0[:, 2] = np.linalg.norm(p_ref, axis=-1)
    else:
        p0 = np.atleast_2d(np.asarray(p_undeformed, float))
    d = np.linalg.norm(p - p_ref, axis=-1)
    defl = np.linalg.norm(p_ref - p0, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        rel_defl = np.where(defl > 0, d / defl * 100.0, np.where(d > 0, np.inf, 0.0))
    return PositionErrors(mm=d * 1e3, paper_percent=paper_percent(p, p_ref), deflection_percent=rel_defl)


def relative_error(value: float, ref: float) -> float:
    """|value - ref| / |ref| * 100 (%)."""
    return abs(value - ref) / abs(ref) * 100.0


def frequency_error(f_hz: float, f_ref_hz: float) -> tuple[float, float]:
    """(f - f_ref in Hz, (f - f_ref) / f_ref in %)."""
    d = float(f_hz) - float(f_ref_hz)
    return d, d / float(f_ref_hz) * 100.0


def fft_bin_width(record_s: float) -> float:
    """Frequency resolution 1/T (Hz) of a record of length T (s)."""
    if not record_s > 0:
        raise ValueError(f"record length must be > 0 s, got {record_s!r}")
    return 1.0 / record_s


def fft_bin_frequency(f_hz: float, record_s: float) -> float:
    """The bin of a T-second record's FFT nearest to a tone at ``f_hz`` (Hz)."""
    df = fft_bin_width(record_s)
    return round(f_hz / df) * df


def fft_peak(t_s, x, *, detrend: bool = True, f_min_hz: float = 0.0) -> tuple[float, float]:
    """(peak frequency, bin width) of a uniformly sampled signal's amplitude spectrum (Hz).

    The record length is N * dt (the FFT's period, ``endpoint="open"``), so the bin width is
    1 / (N dt); ``detrend`` removes the mean first.  One implementation:
    :func:`vp_model.dynamics.spectrum.fft_peak`.
    """
    from vp_model import fft_peak as _fft_peak

    pk = _fft_peak(t_s, x, endpoint="open", detrend=detrend, f_min_hz=f_min_hz)
    return pk.frequency_hz, pk.bin_hz


def observed_order(f1: float, f2: float, f3: float, ratio: float) -> float:
    """Order p from three solutions at h, h/r, h/r^2: p = log(|f1-f2| / |f2-f3|) / log r."""
    a, b = abs(f1 - f2), abs(f2 - f3)
    if a == 0 or b == 0:
        return math.nan
    return math.log(a / b) / math.log(ratio)


def richardson(f_coarse: float, f_fine: float, ratio: float, order: float) -> float:
    """Extrapolated limit f_fine + (f_fine - f_coarse) / (r^p - 1)."""
    if not (order > 0 and math.isfinite(order)):
        return math.nan
    return f_fine + (f_fine - f_coarse) / (ratio**order - 1.0)


@dataclass(frozen=True)
class ConvergenceFit:
    """Refinement study summary: fitted order, Richardson limit, finest value."""

    order: float
    limit: float
    finest: float
    #: Estimated relative error of the finest value (|finest - limit| / |limit|).
    finest_error: float
    #: "asymptotic", "round-off" (changes at machine/solver noise), "oscillating" or "too few".
    status: str
    #: Least-squares slope of log|f - limit| against log h (when defined).
    slope: float = math.nan

    def to_dict(self) -> dict:
        return {
            "order": self.order,
            "limit": self.limit,
            "finest": self.finest,
            "finest_error": self.finest_error,
            "status": self.status,
            "slope": self.slope,
        }


def fit_convergence(h, values, *, noise_rel: float = 1e-9) -> ConvergenceFit:
    """Order and Richardson limit from a refinement sequence (h decreasing by a constant ratio).

    Uses the three finest levels for the order; changes below ``noise_rel`` relative
    are round-off (status "round-off": limit = finest, order undefined); non-monotone
    changes are "oscillating" (limit = finest, error estimated by the last change).
    """
    h = np.asarray(h, float)
    v = np.asarray(values, float)
    if h.size != v.size:
        raise ValueError("h and values differ in length")
    ok = np.isfinite(v)
    h, v = h[ok], v[ok]
    if v.size < 2:
        return ConvergenceFit(
            math.nan, v[-1] if v.size else math.nan, v[-1] if v.size else math.nan, math.nan, "too few"
        )
    scale = max(abs(v[-1]), 1e-300)
    if abs(v[-1] - v[-2]) <= noise_rel * scale:
        return ConvergenceFit(math.nan, float(v[-1]), float(v[-1]), abs(v[-1] - v[-2]) / scale, "round-off")
    if v.size < 3:
        return ConvergenceFit(math.nan, float(v[-1]), float(v[-1]), abs(v[-1] - v[-2]) / scale, "too few")
    r = h[-2] / h[-1]
    d1, d2 = v[-2] - v[-3], v[-1] - v[-2]
    if d1 * d2 <= 0 or abs(d2) >= abs(d1):
        return ConvergenceFit(math.nan, float(v[-1]), float(v[-1]), abs(d2) / scale, "oscillating")
    p = observed_order(v[-3], v[-2], v[-1], r)
    lim = richardson(v[-2], v[-1], r, p)
    err = np.abs(v - lim)
    good = err > noise_rel * abs(lim)
    slope = math.nan
    if np.sum(good) >= 2:
        slope = float(np.polyfit(np.log(h[good]), np.log(err[good]), 1)[0])
    return ConvergenceFit(float(p), float(lim), float(v[-1]), abs(v[-1] - lim) / abs(lim), "asymptotic", slope)


def pareto_front(cost, error) -> np.ndarray:
    """Boolean mask of the points no other point beats in both cost and error (lower is better)."""
    c, e = np.asarray(cost, float), np.asarray(error, float)
    n = c.size
    mask = np.ones(n, bool)
    for i in range(n):
        if not (np.isfinite(c[i]) and np.isfinite(e[i])):
            mask[i] = False
            continue
        dom = (c <= c[i]) & (e <= e[i]) & ((c < c[i]) | (e < e[i]))
        mask[i] = not np.any(dom)
    return mask


def median_timed(fn, repeats: int, budget_s: float | None = None):
    """Call ``fn`` ``repeats`` times; return (last result, median wall time in s, all times in s).

    ``budget_s``: stop repeating once the calls so far took this long (at least one call): a
    solve of seconds needs no five-fold median (its relative noise is small), a millisecond
    one does.  The third value says how many calls were timed.

    Speed is measured, not asserted: benchmarks and the speed study time with this, side by
    side in one run.
    """
    import statistics
    import time

    times, out = [], None
    for _ in range(max(1, int(repeats))):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
        if budget_s is not None and sum(times) >= budget_s:
            break
    return out, statistics.median(times), times


#: warm-up keys already paid in this process (see :func:`warm_timed`)
_WARMED: set = set()


def warm_timed(fn, repeats: int, budget_s: float | None = None, warm_key=None):
    """A warm timing: one untimed-for-the-median warm-up call of ``fn`` (numba compilation or
    cache loading, first-touch allocations, mesh loading), then :func:`median_timed` over
    ``repeats`` further calls.  Returns (last result, median warm time in s, warm times in s,
    first call's time in s): the first call's time is reported separately, never mixed into the
    median, so that a Pareto chart compares solves and not compilers.  ``budget_s`` bounds the
    warm repeats only (at least one warm call is made).

    ``warm_key`` (hashable, optional) names the code path ``fn`` runs (the solver and its
    options, not its input): once one call with that key has made its warm-up in this process,
    later calls with the key skip theirs -- the kernels are compiled or loaded and the constants
    cached already -- and return ``None`` as the first call's time.  A grid of 40 scenes per
    solver then pays 1 warm-up per worker process instead of 40 (in the full ``vpfea validate``
    the warm-ups were 180 s of the actuated study's 398 s CPU)."""
    import time

    first = None
    if warm_key is None or warm_key not in _WARMED:
        t0 = time.perf_counter()
        fn()
        first = time.perf_counter() - t0
        if warm_key is not None:
            _WARMED.add(warm_key)
    out, med, times = median_timed(fn, repeats, budget_s)
    return out, med, times, first


def warm_record(fn, repeats: int, budget_s: float | None = None, warm_key=None) -> tuple:
    """(last result, a grid point's timing fields) of :func:`warm_timed`: ``wall_time_s`` (the warm
    median), ``first_call_s`` (None after an earlier point's warm-up, ``warm_up`` says which),
    ``repeats``, ``timing`` "warm", ``machine`` and ``timed_in`` (a worker or the main process)."""
    import multiprocessing

    r, t, times, first = warm_timed(fn, repeats, budget_s, warm_key=warm_key)
    return r, {
        "wall_time_s": t,
        "first_call_s": first,
        "warm_up": "own" if first is not None else "earlier point",
        "repeats": len(times),
        "timing": "warm",
        "machine": machine_description(),
        "timed_in": "worker process" if multiprocessing.parent_process() is not None else "main process",
    }


def machine_description() -> str:
    """One line naming the machine timings were taken on: CPU model, logical cores, OS."""
    import os
    import platform

    cpu = ""
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as fh:
            for line in fh:
                if line.lower().startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    cpu = " ".join((cpu or platform.processor() or platform.machine() or "unknown CPU").split())
    return f"{cpu}, {os.cpu_count() or '?'} logical cores, {platform.system() or '?'}"
