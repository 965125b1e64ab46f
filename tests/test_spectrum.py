"""Frequency estimators on synthetic records of known frequency off the FFT grid."""

import numpy as np
import pytest

from vp_model.dynamics.spectrum import fft_peak, sine_fit_hz, zero_crossing_hz

T_S, DT_S = 2.56, 1e-3


def _record(f_hz, *, second=0.0, noise=0.0, seed=1):
    t = np.arange(0.0, T_S + 0.5 * DT_S, DT_S)
    rng = np.random.default_rng(seed)
    y = -4.7e-3 + 4.8e-3 * np.cos(2 * np.pi * f_hz * t + 0.4) + second * np.sin(2 * np.pi * 5.7 * f_hz * t)
    return t, y + noise * rng.standard_normal(t.size)


@pytest.mark.parametrize("f_hz", [8.837, 9.2, 9.0625 + 0.25 * 0.390625, 47.3])
def test_estimators_of_an_off_grid_tone(f_hz):
    """The bin is 0.39 Hz: the peak bin is off by up to half of it, the parabolic refinement
    (rectangular window) is biased by a sizeable fraction of a bin, the sine fit and the zero
    crossings are unbiased."""
    t, y = _record(f_hz)
    pk = fft_peak(t, y)
    assert abs(pk.frequency_hz - f_hz) <= 0.5 * pk.bin_hz + 1e-12
    assert pk.refined_hz == pytest.approx(f_hz, rel=1e-7)
    assert zero_crossing_hz(t, y) == pytest.approx(f_hz, rel=2e-4)
    assert sine_fit_hz(t, y, pk.frequency_hz, pk.bin_hz) == pytest.approx(f_hz, rel=1e-7)


def test_parabolic_bias_is_reported_apart():
    """8.837 Hz sits 0.38 bins below the 8.984 Hz bin: the parabolic estimate errs by > 0.05 Hz."""
    t, y = _record(8.837)
    pk = fft_peak(t, y)
    assert abs(pk.parabolic_hz - 8.837) > 0.05
    assert pk.to_dict()["fft_parabolic_hz"] == pk.parabolic_hz


def test_sine_fit_with_a_higher_mode_and_noise():
    """A weaker higher mode (the release excites several) and noise at 1 % of the amplitude:
    the fitted frequency of the dominant mode stays within 1e-3 relative."""
    t, y = _record(8.837, second=1.0e-3, noise=5e-5)
    pk = fft_peak(t, y)
    assert pk.refined_hz == pytest.approx(8.837, rel=1e-3)


def test_zero_actuation_release_estimators_agree_with_the_eigenvalue():
    """The 2.56 s release of the VP (Fig. 8): the sine fit and the zero crossings agree with the
    linearised f1 to 0.2 %; the parabolic estimate is the one that drifts."""
    from vp_model import LoadCase, prototype, simulate, solve_modes

    d = prototype()
    res = simulate(d, LoadCase(), 2.56, contact="paper", method="newmark", start="straight")
    x = res.disk_positions_m[:, -1, 0]
    pk = fft_peak(res.t, x)
    f1 = solve_modes(d, LoadCase(), 1, contact="paper").frequencies_hz[0]
    assert pk.refined_hz == pytest.approx(f1, rel=2e-3)
    assert zero_crossing_hz(res.t, x) == pytest.approx(f1, rel=5e-3)
    assert abs(pk.parabolic_hz - f1) > abs(pk.refined_hz - f1)
