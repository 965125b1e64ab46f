"""Step-response metrics (validation.step_response) against analytic oscillators."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vp_model.results import InputError

from validation.step_response import period_mean, step_response

T = np.arange(0.0, 2.5601, 1e-3)  # the paper's 2.56 s record at 1 ms


def oscillator(t, zeta, fn_hz, x0, xf):
    """Unit-step response of m x'' + c x' + k x = k xf from rest at x0 (second order)."""
    wn = 2 * math.pi * fn_hz
    wd = wn * math.sqrt(1 - zeta**2)
    s = zeta * wn
    return x0 + (xf - x0) * (1 - np.exp(-s * t) * (np.cos(wd * t) + s / wd * np.sin(wd * t))), wd / (2 * math.pi)


@pytest.mark.parametrize("zeta", [0.02, 0.05, 0.1, 0.3])
def test_damped_oscillator(zeta):
    x, fd = oscillator(T, zeta, 9.17, -4.7, 27.0)
    r = step_response(T, x, unit="mm")
    # the fitted decay recovers the oscillator to round-off; the sampled peak and final value to
    # the 1 ms sampling (measured <= 9.2e-5 relative peak time, 4.6e-5 overshoot, 6.5e-4 mm final)
    assert r.final_value == pytest.approx(27.0, abs=3e-3)
    assert r.step_size == pytest.approx(31.7, rel=1e-4)
    assert r.overshoot_pct == pytest.approx(100 * math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2)), rel=2e-4)
    assert r.dominant_frequency_hz == pytest.approx(fd, rel=1e-9)
    assert r.peak_time_s == pytest.approx(1 / (2 * fd), rel=3e-4)
    assert r.damping_ratio == pytest.approx(zeta, rel=1e-9)
    assert r.decay_rate_per_s == pytest.approx(zeta * 2 * math.pi * 9.17, rel=1e-9)


def test_damped_record_settles_at_the_two_percent_time():
    x, fd = oscillator(T, 0.1, 9.17, 0.0, 10.0)
    r = step_response(T, x)
    assert r.settled and math.isfinite(r.settling_time_s)
    # the last exit from the 2 % band: after it every sample is inside, just before it one is outside
    after = np.abs(x[T >= r.settling_time_s] - r.final_value)
    assert np.all(after <= 0.02 * abs(r.step_size) + 1e-12)
    before = np.abs(x[T < r.settling_time_s][-1] - r.final_value)
    assert before > 0.02 * abs(r.step_size)
    # envelope rule of thumb 4 / (zeta wn) within 15 %
    assert r.settling_time_s == pytest.approx(4 / (0.1 * 2 * math.pi * 9.17), rel=0.15)


def test_lightly_damped_final_value_from_the_decay_fit():
    x, _ = oscillator(T, 0.02, 9.17, -4.7, 27.0)  # envelope exp(-sigma T) = 0.05: decays, does not settle
    r = step_response(T, x)
    assert r.final_value_method == "decay fit"
    assert not r.settled and r.settling_time_s == math.inf
    assert r.final_value == pytest.approx(27.0, abs=1e-6)


def test_undamped_oscillator_never_settles_and_centres_over_whole_periods():
    x, f = oscillator(T, 0.0, 9.17, -4.7, 27.0)  # 9.17 Hz: the record is not a whole number of periods
    r = step_response(T, x, unit="mm", damped=False)
    assert r.dominant_frequency_hz == pytest.approx(9.17, rel=1e-9)
    assert r.final_value_method.startswith("centre of oscillation")
    assert r.final_value == pytest.approx(27.0, abs=3e-6)  # measured 3.3e-7 mm off
    assert r.overshoot_pct == pytest.approx(100.0, rel=3e-6)  # measured 2.6e-7
    assert r.settling_time_s == math.inf and not r.settled
    assert "undamped" in r.settling_note and "never settles" in r.settling_note
    # the mean of the last half would be off: the whole-period mean is not
    half = T >= T[-1] / 2
    assert abs(np.mean(x[half]) - 27.0) > 10 * abs(r.final_value - 27.0)


def test_undamped_without_the_flag_is_recognised_from_the_envelope():
    x, _ = oscillator(T, 0.0, 9.0, 0.0, 1.0)
    r = step_response(T, x)
    assert r.settling_note.startswith("undamped record")
    assert abs(r.decay_rate_per_s) < 1e-9  # measured 1.3e-16 1/s


def test_negative_step_and_growing_oscillation():
    x, _ = oscillator(T, 0.05, 8.0, 0.0, -50.0)
    r = step_response(T, x)
    assert r.step_size == pytest.approx(-50.0, rel=2e-4)  # measured 4.7e-5
    assert r.overshoot_pct == pytest.approx(100 * math.exp(-0.05 * math.pi / math.sqrt(1 - 0.0025)), rel=5e-4)
    w = 2 * math.pi * 8.0
    grow = 1.0 - np.exp(0.5 * T) * np.cos(w * T)  # growing: unstable
    g = step_response(T, grow)
    assert g.decay_rate_per_s == pytest.approx(-0.5, rel=1e-9)
    assert not g.settled and "growing" in g.settling_note


def test_step_at_t0_inside_the_record():
    x, _ = oscillator(T, 0.1, 9.0, 2.0, 5.0)
    t = np.concatenate([np.arange(-0.2, 0, 1e-3), T])
    y = np.concatenate([np.full(200, 2.0), x])
    r = step_response(t, y, t0=0.0)
    assert r.x_initial == pytest.approx(2.0)
    assert r.overshoot_pct == pytest.approx(100 * math.exp(-0.1 * math.pi / math.sqrt(0.99)), rel=1e-5)


def test_period_mean_is_exact_for_a_sinusoid():
    t = np.arange(0, 1.0, 1e-4)
    m, k = period_mean(t, 3.0 + np.sin(2 * math.pi * 7.3 * t + 0.4), 1 / 7.3)
    assert k == 7 and m == pytest.approx(3.0, abs=1e-6)


def test_bad_input_names_the_field():
    with pytest.raises(InputError) as e:
        step_response(T, np.ones(5))
    assert e.value.field == "x"
    with pytest.raises(InputError) as e:
        step_response(T, np.where(T > 1, np.nan, 0.0))
    assert e.value.field == "x"
    with pytest.raises(InputError) as e:
        step_response(T, np.sin(T), t0=5.0)
    assert e.value.field == "t0"
    with pytest.raises(InputError) as e:
        step_response(T, np.sin(T), band=1.5)
    assert e.value.field == "band"
    with pytest.raises(InputError):
        step_response(T, np.zeros_like(T))  # no response
