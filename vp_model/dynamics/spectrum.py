"""The FFT peak of a sampled response: the paper's frequency route (Sec. 6.5).

The paper took the FFT of the disks' x displacement of the simulated free response; the
frequency resolution is one bin, 1/T for a record of length T (2.56 s: 0.390625 Hz, and both
published frequencies sit on that grid).  :func:`fft_peak` reports the peak bin with its
+-half-bin uncertainty and, separately, two refined estimates:

* ``refined_hz``: a least-squares fit of one sinusoid (with offset) to the record, its
  frequency searched within one bin of the peak (variable projection: amplitude, phase and
  offset by linear least squares at each trial frequency).  For a dominant tone off the FFT
  grid it is unbiased to the noise level (tested on synthetic records);
* ``parabolic_hz``: parabolic interpolation of log|X| over the three bins at the peak.  With
  a rectangular window (the default) it is *biased* for a tone off the grid (up to ~0.15 of
  a bin; on the 2.56 s zero-actuation release it says 8.887 Hz where zero crossings, the
  sine fit and the eigenvalue say 8.83-8.84 Hz); it is kept for comparison only.

One implementation, two sample-endpoint rules (``endpoint``):

``"closed"`` (the VP model's rule, default)
    The samples span the closed interval [t_0, t_0 + T]; the last one closes it and is
    dropped, leaving N samples on [t_0, t_0 + T) with T = N dt (2561 samples at 1 ms on
    [0, 2.56] s: N = 2560, bins of 0.390625 Hz).  dt is the first sample spacing.
``"open"`` (the rule of ``validation.metrics.fft_peak``)
    Every sample is kept: N = number of samples, dt their mean spacing, T = N dt.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["FFTPeak", "fft_peak", "sine_fit_hz", "zero_crossing_hz", "ENDPOINT_RULES"]

ENDPOINT_RULES = ("closed", "open")


@dataclass(frozen=True)
class FFTPeak:
    """Peak of a one-sided amplitude spectrum (Hz)."""

    #: Frequency of the peak bin, k / T.
    frequency_hz: float
    #: Bin width 1 / T.
    bin_hz: float
    #: Half a bin: the peak's uncertainty from the grid alone.
    uncertainty_hz: float
    #: Least-squares single-sinusoid fit within one bin of the peak (unbiased for a dominant tone).
    refined_hz: float
    record_s: float
    n_samples: int
    #: Peak bin index and amplitude (signal units).
    bin_index: int
    amplitude: float
    #: Parabolic interpolation of log|X| over the peak's three bins (biased off the grid).
    parabolic_hz: float = float("nan")

    def to_dict(self) -> dict:
        return {
            "fft_peak_hz": self.frequency_hz,
            "fft_bin_hz": self.bin_hz,
            "fft_uncertainty_hz": self.uncertainty_hz,
            "fft_refined_hz": self.refined_hz,
            "fft_refined_method": "least-squares sinusoid fit within one bin of the peak",
            "fft_parabolic_hz": self.parabolic_hz,
            "fft_record_s": self.record_s,
            "fft_samples": self.n_samples,
        }


def _refine(spec: np.ndarray, k: int, T: float) -> float:
    """Parabolic interpolation of log|X| over bins k-1, k, k+1 (the bin itself if undefined)."""
    refined = k / T
    if 0 < k < spec.size - 1 and spec[k - 1] > 0 and spec[k + 1] > 0:
        a, b, c = np.log(spec[k - 1]), np.log(spec[k]), np.log(spec[k + 1])
        den = a - 2 * b + c
        if den < 0:
            refined = (k + 0.5 * (a - c) / den) / T
    return float(refined)


def sine_fit_hz(t: np.ndarray, y: np.ndarray, f0_hz: float, half_width_hz: float) -> float:
    """Frequency (Hz) of the least-squares sinusoid a + b cos(2 pi f t) + c sin(2 pi f t) fitted
    to ``y(t)``, searched in [f0 - half_width, f0 + half_width] (bounded scalar minimisation of
    the variable-projection residual)."""
    from scipy.optimize import minimize_scalar

    t = np.asarray(t, float) - float(t[0])
    y = np.asarray(y, float)

    def residual(f: float) -> float:
        w = 2 * np.pi * f * t
        A = np.column_stack([np.ones_like(t), np.cos(w), np.sin(w)])
        coef, *_ = np.linalg.lstsq(A, y, rcond=None)
        r = y - A @ coef
        return float(r @ r)

    lo, hi = max(f0_hz - half_width_hz, 1e-12), f0_hz + half_width_hz
    res = minimize_scalar(
        residual, bounds=(lo, hi), method="bounded", options={"xatol": 1e-9 * max(f0_hz, 1.0), "maxiter": 200}
    )
    return float(res.x)


def fft_peak(
    t: np.ndarray,
    y: np.ndarray,
    *,
    f_min_hz: float = 0.0,
    window: str | None = None,
    endpoint: str = "closed",
    detrend: bool = True,
) -> FFTPeak:
    """FFT peak of a uniformly sampled signal ``y(t)`` with its bin width (Sec. 6.5's route).

    ``endpoint`` selects the sample rule (module text); ``detrend`` removes the mean first
    (the static offset would otherwise be bin 0); ``window="hann"`` applies a Hann window
    (only the refined estimate changes materially); bins below ``f_min_hz`` (and DC) are
    skipped.  Amplitudes are one-sided, 2 |X_k| / N (signal units).
    """
    if endpoint not in ENDPOINT_RULES:
        raise ValueError(f"endpoint must be one of {ENDPOINT_RULES}, got {endpoint!r}")
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if endpoint == "open":
        if t.size != y.size or t.size < 4:
            raise ValueError("fft_peak needs matching t and x with at least 4 samples")
        dt = float(np.mean(np.diff(t)))
        if not np.allclose(np.diff(t), dt, rtol=1e-6, atol=1e-12):
            raise ValueError("fft_peak needs uniform sampling (resample first)")
        N = y.size
    else:
        if t.size < 5 or t.shape != y.shape:
            raise ValueError("fft_peak needs matching t and y with at least 5 samples")
        d = np.diff(t)
        if not np.allclose(d, d[0], rtol=1e-6, atol=0):
            raise ValueError("fft_peak needs uniformly spaced samples")
        dt = float(d[0])
        N = t.size - 1
        y = y[:N]
    if detrend:
        y = y - np.mean(y)
    if window == "hann":
        y = y * np.hanning(N)
    elif window is not None:
        raise ValueError(f"window must be None or 'hann', got {window!r}")
    T = N * dt
    if endpoint == "open":
        mag = np.abs(np.fft.rfft(y))
        f = np.fft.rfftfreq(N, dt)
        mag[f < max(f_min_hz, 1e-300)] = 0.0
        k = int(np.argmax(mag))
        spec = mag * 2.0 / N
    else:
        spec = np.abs(np.fft.rfft(y)) * 2.0 / N
        f = np.arange(spec.size) / T
        ok = (f > 0) & (f >= f_min_hz)
        k = int(np.flatnonzero(ok)[np.argmax(spec[ok])])
    tt = t[:N] if endpoint == "closed" else t
    fit = sine_fit_hz(tt, y, float(f[k]), 1.0 / T) if window is None else _refine(spec, k, T)
    return FFTPeak(
        frequency_hz=float(f[k]),
        bin_hz=1.0 / T,
        uncertainty_hz=0.5 / T,
        refined_hz=fit,
        record_s=T,
        n_samples=N,
        bin_index=k,
        amplitude=float(spec[k]),
        parabolic_hz=_refine(spec, k, T),
    )


def zero_crossing_hz(t: np.ndarray, y: np.ndarray) -> float:
    """Mean frequency (Hz) from the upward crossings of the mean (linear interpolation between
    samples): (crossings - 1) / (time from the first to the last)."""
    t = np.asarray(t, float)
    y = np.asarray(y, float) - np.mean(y)
    k = np.flatnonzero((y[:-1] < 0) & (y[1:] >= 0))
    if k.size < 2:
        return float("nan")
    tc = t[k] - y[k] * (t[k + 1] - t[k]) / (y[k + 1] - y[k])
    return float((tc.size - 1) / (tc[-1] - tc[0]))
