"""The twist dynamics' forcing without M_wgt, and the modes' record of what ran compiled.

:meth:`vp_model.dynamics.system.VPDynamics.forcing` skips the n x n mass product of every lane
(the complex-step lanes of K and C need V_wgt only): it must give V_wgt of
:meth:`~vp_model.dynamics.system.VPDynamics.terms` bit for bit, real and complex lanes, with
and without the twist, and leave M_wgt as it was.
"""

from __future__ import annotations

import numpy as np
import pytest

import vp_model.backend
from vp_model import LoadCase, VPOptions, prototype, solve_modes
from vp_model.dynamics.system import VPDynamics
from vp_model.model import cached_model
from vp_model.newton import complex_step_lanes

DESIGN = prototype()


@pytest.mark.parametrize("torsion", [True, False])
def test_forcing_equals_the_terms_v_bit_for_bit(torsion):
    model = cached_model(DESIGN, 1, None)
    T = np.zeros(model.frames.n_rods)
    T[1] = 7.0
    d = VPDynamics(model, T, [1.0, -2.0, -9.81], torsion=torsion, backend="numpy")
    rng = np.random.default_rng(2)
    x, xd = rng.normal(size=d.n) * 2.0, rng.normal(size=d.n)
    lanes = complex_step_lanes(x)
    for X, Xd in ((x, xd), (lanes, np.broadcast_to(xd, lanes.shape))):
        M, V = d.terms(X, Xd)
        assert np.array_equal(d.forcing(X, Xd), V)
        assert np.array_equal(d.terms(X, Xd)[0], M)  # the flag does not stick
        assert np.array_equal(d.mass_matrix(np.real(X)), d.terms(np.real(X), np.zeros_like(np.real(X)))[0])
    assert M.shape[-2:] == (d.n, d.n)


@pytest.mark.skipif(not vp_model.backend.numba_importable()[0], reason="numba unavailable")
def test_coupled_twist_modes_record_the_compiled_and_the_numpy_parts():
    load = LoadCase(tensions_n={"2-2": 30.0})
    m = solve_modes(DESIGN, load, 2, VPOptions(contact="coupled", backend="numba"))
    n = solve_modes(DESIGN, load, 2, VPOptions(contact="coupled", backend="numpy"))
    assert m.backend["ran"] == "numba" and "partly compiled" in m.backend["reason"]
    parts = m.details["backend_parts"]
    assert any(v.startswith("numba") for v in parts.values()) and any(v.startswith("numpy") for v in parts.values())
    assert set(m.backend["kernels"]) == {"coupled_spatial.spatial_kernel", "coupled_spatial_step.block_step"}
    assert n.backend["ran"] == "numpy"
    assert np.max(np.abs(m.frequencies_hz - n.frequencies_hz) / n.frequencies_hz) <= 1e-9
