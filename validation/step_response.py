"""Step-response metrics of a sampled record: final value, overshoot, frequency, settling, peak.

For a step applied at ``t0`` to a signal starting from ``x_initial`` (the robot at rest in its
zero-tension equilibrium, a tension stepped at t = 0: the paper's Sec. 6.3 runs),
:func:`step_response` measures

* **dominant frequency** (Hz): the peak of the FFT of the post-step record
  (:func:`vp_model.dynamics.spectrum.fft_peak`, the suite's one FFT route), refined by a
  least-squares fit of one exponentially damped sinusoid
  ``c + exp(-sigma t) (a cos 2 pi f t + b sin 2 pi f t)`` with f searched within one FFT bin of
  the peak (variable projection: c, a, b by linear least squares at each trial (f, sigma)).
  For an undamped record sigma is ~0 and the fit is the sinusoid fit of ``fft_peak``; for a
  damped one f is the *damped* frequency f_d = f_n sqrt(1 - zeta^2).  The fit also gives the
  decay rate sigma (1/s; negative = a growing oscillation, an unstable record) and the damping
  ratio zeta = sigma / sqrt(sigma^2 + (2 pi f)^2).
* **final value**, by the first rule that applies:

  1. ``"settled"``: the record ends inside the settling band (below) for at least one period:
     the mean of its last period;
  2. ``"decay fit"``: the oscillation decays over the record (the fitted envelope
     exp(-sigma T) falls below :data:`DECAYED_RATIO`): the fit's offset c;
  3. ``"centre of oscillation"`` (undamped): the mean over the largest integer number of
     dominant periods that ends at the record's end (the trapezoid integral over exactly
     k periods, k >= 1), which removes the oscillation exactly for a sinusoid -- not "the mean
     of the last half", which is off by up to a fraction of the amplitude.

* **overshoot** (%): 100 (x_peak - x_final) / (x_final - x_initial) at the first peak, the
  extreme in the step's direction within the first dominant period after ``t0`` (the classical
  definition: for a damped second-order system exp(-zeta pi / sqrt(1 - zeta^2)) x 100); clipped
  at 0 (no overshoot).  ``max_overshoot_pct``: the same over the whole record.
* **peak time** (s, from ``t0``): the time of that first peak (pi / omega_d for a second-order
  system).
* **settling time** (s, from ``t0``): the last time the record is outside the band
  |x - x_final| <= ``band`` |x_final - x_initial| (2 % by default), provided it stays inside for
  at least one dominant period before the record ends; otherwise ``inf`` with ``settled=False``:
  the undamped case (an undamped model never settles, ``settling_note`` says so) or a record
  too short for its damping.

Times in s, frequencies in Hz, the signal in its own unit (``unit``; the study passes mm).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from vp_model.dynamics.spectrum import fft_peak
from vp_model.results import InputError

__all__ = ["StepResponse", "step_response", "period_mean", "steady_positions", "DECAYED_RATIO", "SETTLING_BAND"]

#: default settling band: a fraction of the step size (2 %)
SETTLING_BAND = 0.02
#: the oscillation counts as decaying (final value from the decay fit) where the fitted
#: envelope over the post-step record, exp(-sigma T), is below this
DECAYED_RATIO = 0.5


@dataclass(frozen=True)
class StepResponse:
    """Metrics of one step response (times in s from the step, the signal in ``unit``)."""

    x_initial: float
    final_value: float
    #: how the final value was taken: "settled", "decay fit" or "centre of oscillation"
    final_value_method: str
    step_size: float
    overshoot_pct: float
    max_overshoot_pct: float
    peak_value: float
    peak_time_s: float
    dominant_frequency_hz: float
    fft_peak_hz: float
    fft_bin_hz: float
    #: fitted envelope decay rate sigma (1/s): > 0 decaying, ~0 undamped, < 0 growing
    decay_rate_per_s: float
    damping_ratio: float
    settling_time_s: float
    settled: bool
    settling_band_pct: float
    settling_note: str
    record_s: float
    n_samples: int
    unit: str = ""

    def to_dict(self) -> dict:
        return asdict(self)


def _fit(t: np.ndarray, y: np.ndarray, f0: float, half_width: float, sigma_max: float):
    """(f Hz, sigma 1/s, c, rms residual) of the damped-sinusoid least squares (module text)."""
    from scipy.optimize import least_squares

    def design(f, s):
        w = 2 * np.pi * f * t
        e = np.exp(-s * t)
        return np.column_stack([np.ones_like(t), e * np.cos(w), e * np.sin(w)])

    def resid(p):
        A = design(*p)
        coef, *_ = np.linalg.lstsq(A, y, rcond=None)
        return y - A @ coef

    lo, hi = max(f0 - half_width, 1e-9), f0 + half_width
    best = None
    for s0 in (0.0, 0.1 * sigma_max):
        r = least_squares(
            resid,
            [f0, s0],
            bounds=([lo, -sigma_max], [hi, sigma_max]),
            x_scale=[half_width, max(sigma_max, 1e-3) * 0.1],
            xtol=1e-12,
            ftol=1e-14,
            gtol=1e-14,
        )
        if best is None or r.cost < best.cost:
            best = r
    f, s = best.x
    coef, *_ = np.linalg.lstsq(design(f, s), y, rcond=None)
    return float(f), float(s), float(coef[0]), float(np.sqrt(np.mean(best.fun**2)))


def period_mean(t: np.ndarray, x: np.ndarray, period: float) -> tuple[float, int]:
    """Mean of x over the largest whole number k >= 1 of periods ending at t[-1] (trapezoid, the
    window's start interpolated); (nan, 0) if the record is shorter than one period."""
    span = t[-1] - t[0]
    k = int(math.floor(span / period * (1 + 1e-9)))
    if k < 1:
        return math.nan, 0
    ts = t[-1] - k * period
    xs = float(np.interp(ts, t, x))
    m = t > ts
    tt = np.concatenate([[ts], t[m]])
    xx = np.concatenate([[xs], x[m]])
    return float(np.trapezoid(xx, tt) / (k * period)), k


def _peak(t: np.ndarray, x: np.ndarray, sgn: float) -> tuple[float, float]:
    """(value, time) of the extreme of ``sgn x``, refined by the parabola through the sample at
    the extreme and its two neighbours (where it has both and they are equally spaced)."""
    i = int(np.argmax(sgn * x))
    if 0 < i < x.size - 1 and math.isclose(t[i + 1] - t[i], t[i] - t[i - 1], rel_tol=1e-6):
        a, b, c = x[i - 1], x[i], x[i + 1]
        den = a - 2 * b + c
        if sgn * den < 0:
            u = 0.5 * (a - c) / den
            h = t[i + 1] - t[i]
            return float(b - 0.25 * (a - c) * u), float(t[i] + u * h)
    return float(x[i]), float(t[i])


def _check(t, x, t0):
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    if t.ndim != 1 or x.ndim != 1 or t.size != x.size:
        raise InputError(f"t and x must be 1-D of the same length, got shapes {t.shape} and {x.shape}", field="x")
    if t.size < 16:
        raise InputError(f"a step response needs at least 16 samples, got {t.size}", field="t")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(x))):
        raise InputError("t and x must be finite (a NaN/inf sample: the run failed)", field="x")
    d = np.diff(t)
    if np.any(d <= 0):
        raise InputError("t must be strictly increasing (s)", field="t")
    if not (t[0] <= t0 < t[-1]):
        raise InputError(f"t0 must lie in the record [{t[0]:g}, {t[-1]:g}) s, got {t0!r}", field="t0")
    return t, x


def step_response(
    t,
    x,
    *,
    t0: float = 0.0,
    x_initial: float | None = None,
    band: float = SETTLING_BAND,
    f_min_hz: float | None = None,
    unit: str = "",
    damped: bool | None = None,
) -> StepResponse:
    """The step-response metrics of ``x(t)`` for a step at ``t0`` (s) from ``x_initial`` (default:
    x at ``t0``, interpolated); ``band`` is the settling band as a fraction of the step (0 < band
    < 1); FFT bins below ``f_min_hz`` are skipped (default 1.5 bins: the record cannot resolve a
    lower frequency); ``damped=False`` says the model has no damping (no friction, no Rayleigh
    term), so a record that does not settle is reported as the undamped case.  See the module
    text for every definition."""
    t, x = _check(t, x, t0)
    if not (0 < band < 1):
        raise InputError(f"band must be in (0, 1) (a fraction of the step), got {band!r}", field="band")
    x0 = float(np.interp(t0, t, x)) if x_initial is None else float(x_initial)
    m = t >= t0
    tp, xp = t[m] - t0, x[m]
    if tp.size < 16:
        raise InputError(f"fewer than 16 samples after t0 = {t0:g} s", field="t0")
    if not np.ptp(xp) > 0:
        raise InputError("x does not change after the step: no response to measure", field="x")
    # uniform samples for the FFT (the integrators' output grids are; resample where not)
    dt = float(np.mean(np.diff(tp)))
    if not np.allclose(np.diff(tp), dt, rtol=1e-6, atol=1e-12):
        tu = np.linspace(tp[0], tp[-1], tp.size)
        xu = np.interp(tu, tp, xp)
    else:
        tu, xu = tp, xp
    T = tu[-1] - tu[0] + dt
    pk = fft_peak(tu, xu, endpoint="open", f_min_hz=1.5 / T if f_min_hz is None else f_min_hz)
    sigma_max = 20.0 * 2 * np.pi * pk.refined_hz
    f, sigma, c_fit, _ = _fit(tu - tu[0], xu, pk.refined_hz, pk.bin_hz, sigma_max)
    period = 1.0 / f
    zeta = sigma / math.hypot(sigma, 2 * np.pi * f)
    # final value
    tail = tp >= tp[-1] - period
    tail_mean = float(np.mean(xp[tail]))
    step_guess = tail_mean - x0
    settled_tail = bool(np.max(np.abs(xp[tail] - tail_mean)) <= band * abs(step_guess)) if step_guess else False
    if settled_tail:
        xf, method = tail_mean, "settled"
    elif sigma > 0 and math.exp(-sigma * (tp[-1] - tp[0])) < DECAYED_RATIO:
        xf, method = c_fit, "decay fit"
    else:
        xf, k = period_mean(tp, xp, period)
        method = f"centre of oscillation (mean over {k} period{'s' if k != 1 else ''})"
        if k == 0:
            xf, method = c_fit, "decay fit (record shorter than one period)"
    step = xf - x0
    sgn = 1.0 if step >= 0 else -1.0
    # first peak: the extreme in the step's direction within the first period
    first = tp <= period
    peak, tpk = _peak(tp[first], xp[first], sgn)
    scale = abs(step) if step != 0 else math.nan
    os_first = max(0.0, sgn * (peak - xf) / scale * 100.0)
    os_max = max(0.0, float(np.max(sgn * (xp - xf))) / scale * 100.0)
    # settling: last exit from the band, with at least one period inside before the end
    out = np.abs(xp - xf) > band * abs(step)
    if not np.any(out):
        ts, settled = 0.0, True
    else:
        j = int(np.flatnonzero(out)[-1])
        ts = float(tp[j + 1]) if j + 1 < tp.size else math.inf
        settled = math.isfinite(ts) and (tp[-1] - ts) >= period
    note = "settled within the record"
    if not settled:
        ts = math.inf
        span = tp[-1] - tp[0]
        if sigma * span <= -0.05:
            note = f"growing oscillation (sigma = {sigma:.3g} 1/s): unstable, never settles"
        elif damped is False:
            note = f"undamped model (no damping or friction; sigma = {sigma:.3g} 1/s fitted): never settles"
        elif abs(sigma) * span < 0.05:
            note = "undamped record (envelope constant over the record): never settles"
        else:
            note = f"not settled within the {tp[-1]:.3g} s record (sigma = {sigma:.3g} 1/s)"
    return StepResponse(
        x_initial=x0,
        final_value=float(xf),
        final_value_method=method,
        step_size=float(step),
        overshoot_pct=float(os_first),
        max_overshoot_pct=float(os_max),
        peak_value=peak,
        peak_time_s=tpk,
        dominant_frequency_hz=f,
        fft_peak_hz=pk.frequency_hz,
        fft_bin_hz=pk.bin_hz,
        decay_rate_per_s=sigma,
        damping_ratio=float(zeta),
        settling_time_s=float(ts),
        settled=bool(settled),
        settling_band_pct=band * 100.0,
        settling_note=note,
        record_s=float(tp[-1]),
        n_samples=int(tp.size),
        unit=unit,
    )


def steady_positions(t: np.ndarray, P: np.ndarray, period_s: float) -> np.ndarray:
    """Disk centres (n_disks, 3) (m) of positions ``P`` (n_t, n_disks, 3) m at times ``t`` (s)
    averaged over the largest whole number of ``period_s`` (s) ending at the record's end (the
    centre of oscillation, :func:`period_mean`)."""
    n, d, c = P.shape
    flat = P.reshape(n, d * c)
    return np.array([period_mean(t, flat[:, j], period_s)[0] for j in range(d * c)]).reshape(d, c)
