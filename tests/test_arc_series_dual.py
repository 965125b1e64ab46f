"""The complex-step lanes' arc series by first-order duals (:func:`vp_model.kernels.coupled_jacobian.arc_series_c`).

``arc_series_c(a + i b)`` returns f(a) + i b f'(a) for C, S, A, dS/dw, dA/dw from real evaluations
instead of the series in complex arithmetic.  Held to the complex evaluation it replaces (the
stages' :func:`~vp_model.kernels.coupled_stages.arc_series` on the same complex w): the real
parts to the bit, the derivatives to 1e-13 (measured 1.2e-14, the closed-form d2A/dw2 just above
the series limit), on both sides of the limit; and the new second derivatives against central
differences of the real dS/dw and dA/dw.
"""

from __future__ import annotations

import numpy as np
import pytest

import vp_model.backend

pytestmark = pytest.mark.skipif(not vp_model.backend.numba_importable()[0], reason="numba unavailable")

H = 1e-30  # the complex step (vp_model.newton.COMPLEX_STEP)


def _grid():
    rng = np.random.default_rng(7)
    return np.concatenate(
        [
            [0.0, 1e-9, 0.0999999, 0.1, 0.1000001],
            rng.uniform(0, 0.1, 40),
            rng.uniform(0.1, 0.3, 40),
            rng.uniform(0.3, 4.0, 40),
        ]
    )


def test_dual_series_equal_the_complex_evaluation():
    from vp_model.kernels.coupled_jacobian import _LIMIT, _M_SERIES, arc_series_c
    from vp_model.kernels.coupled_stages import arc_series

    assert _LIMIT == 0.1
    worst = 0.0
    for a in _grid():
        for scale in (3.0, -0.7, 0.0):
            w = complex(a, scale * H)
            new, old = arc_series_c(w), arc_series(w, _M_SERIES, _LIMIT)
            for f_new, f_old in zip(new, old):
                assert f_new.real == f_old.real
                if scale:
                    d_new, d_old = f_new.imag / w.imag, f_old.imag / w.imag
                    worst = max(worst, abs(d_new - d_old) / max(1.0, abs(d_old)))
                else:
                    assert f_new.imag == 0.0
    assert worst <= 1e-13, worst


def test_second_derivatives_match_central_differences():
    from vp_model.kernels.coupled_jacobian import _LIMIT, _M_SERIES, arc_series_c
    from vp_model.kernels.coupled_stages import arc_series

    for a in (0.02, 0.07, 0.15, 0.6, 2.5):  # both sides of the series limit, away from it
        e = 1e-6 * max(a, 0.05)
        _, _, _, dS_p, dA_p = arc_series(a + e, _M_SERIES, _LIMIT)
        _, _, _, dS_m, dA_m = arc_series(a - e, _M_SERIES, _LIMIT)
        _, _, _, dS_c, dA_c = arc_series_c(complex(a, H))
        assert abs(dS_c.imag / H - (dS_p - dS_m) / (2 * e)) <= 1e-7 * max(1.0, abs(dS_c.imag / H))
        assert abs(dA_c.imag / H - (dA_p - dA_m) / (2 * e)) <= 1e-7 * max(1.0, abs(dA_c.imag / H))
