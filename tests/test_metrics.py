"""Metric functions against hand-computed examples."""

import math

import numpy as np
import pytest

from validation.cases import TABLE3
from validation.metrics import (
    fft_bin_frequency,
    fft_bin_width,
    fft_peak,
    fit_convergence,
    frequency_error,
    observed_order,
    paper_percent,
    pareto_front,
    percent_to_mm,
    position_errors,
    richardson,
)


def test_paper_percent_reproduces_table3_relation():
    # Table 3 / Sec. 6.4: 2.2165 % at disk 8 "or 5.3 mm": the disk sits about 239 mm from the base
    assert percent_to_mm(TABLE3[-1], 0.239) == pytest.approx(5.297, abs=1e-3)
    assert round(percent_to_mm(2.2165, 0.239), 1) == 5.3
    # and back: a 5.3 mm error at 239 mm from the base is 2.2176 % in the paper's measure
    p_ref = np.array([[0.0, 0.0, 0.239]])
    p = p_ref + np.array([[5.3e-3, 0.0, 0.0]])
    assert paper_percent(p, p_ref)[0] == pytest.approx(5.3 / 239 * 100, rel=1e-12)
    assert paper_percent(p, p_ref)[0] == pytest.approx(2.2165, abs=2e-3)


def test_position_errors_three_measures_hand_computed():
    # disk at (3, 0, 4) mm from the base (distance 5 mm), answer off by (0, 0.3, 0.4) mm -> 0.5 mm
    ref = np.array([[3e-3, 0.0, 4e-3]])
    p = ref + np.array([[0.0, 0.3e-3, 0.4e-3]])
    e = position_errors(p, ref, p_undeformed=np.array([[0.0, 0.0, 5e-3]]))
    assert e.mm[0] == pytest.approx(0.5)
    assert e.paper_percent[0] == pytest.approx(10.0)  # 0.5 / 5
    # deflection |ref - p0| = |(3, 0, -1)| = sqrt(10) mm
    assert e.deflection_percent[0] == pytest.approx(0.5 / math.sqrt(10) * 100)
    assert e.worst_disk == 1
    with pytest.raises(ValueError):
        position_errors(p, np.zeros((2, 3)))


def test_frequency_error_and_fft_bins():
    assert frequency_error(7.81, 9.76) == pytest.approx((-1.95, -1.95 / 9.76 * 100))
    assert fft_bin_width(2.56) == pytest.approx(0.390625)
    assert fft_bin_frequency(7.81, 2.56) == pytest.approx(7.8125)  # 20 bins
    assert fft_bin_frequency(9.76, 2.56) == pytest.approx(9.765625)  # 25 bins
    t = np.arange(2560) * 1e-3  # a 2.56 s record
    f, df = fft_peak(t, 1.0 + np.sin(2 * np.pi * 8.2 * t))
    assert df == pytest.approx(0.390625)
    assert f == pytest.approx(fft_bin_frequency(8.2, 2.56))


def test_observed_order_and_richardson_exact_for_power_law():
    f = lambda h: 2.0 + 0.5 * h**2  # noqa: E731
    p = observed_order(f(0.4), f(0.2), f(0.1), 2.0)
    assert p == pytest.approx(2.0)
    assert richardson(f(0.2), f(0.1), 2.0, p) == pytest.approx(2.0)
    fit = fit_convergence([0.4, 0.2, 0.1, 0.05], [f(h) for h in (0.4, 0.2, 0.1, 0.05)])
    assert fit.status == "asymptotic" and fit.order == pytest.approx(2.0) and fit.limit == pytest.approx(2.0)
    assert fit.slope == pytest.approx(2.0)
    assert fit_convergence([1, 0.5, 0.25], [3.0, 3.0, 3.0]).status == "round-off"
    assert fit_convergence([1, 0.5, 0.25], [3.0, 3.1, 3.0]).status == "oscillating"


def test_pareto_front():
    cost = [1, 2, 3, 4, 2]
    err = [10, 5, 6, 1, 5.5]
    assert pareto_front(cost, err).tolist() == [True, True, False, True, False]


def test_median_timed_budget_stops_the_repeats(monkeypatch):
    """Repeats stop after the call that brings the total over budget_s (at least one call).
    The clock is a fake that each call advances by 30 ms (a loaded machine cannot move it)."""
    import time

    from validation.metrics import median_timed

    clock = [1000.0]
    monkeypatch.setattr(time, "perf_counter", lambda: clock[0])

    def call():
        clock[0] += 0.03
        calls.append(1)
        return len(calls)

    calls = []
    out, med, times = median_timed(call, 10, budget_s=0.07)
    assert len(calls) == len(times) == out == 3 and med == pytest.approx(0.03)
    _, _, times = median_timed(call, 2, budget_s=0.0)
    assert len(times) == 1
    _, _, times = median_timed(lambda: None, 4)
    assert len(times) == 4
