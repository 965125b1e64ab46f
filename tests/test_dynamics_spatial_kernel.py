"""simulate() on the spatial chain dispatches to the compiled spatial kernel, same answer."""

from __future__ import annotations

import numpy as np
import pytest

from vp_model import Friction, LoadCase, VPOptions, prototype, simulate
from vp_model.kernels import planar as kernels

pytestmark = pytest.mark.skipif(not kernels.available(), reason="numba unavailable")


@pytest.mark.parametrize("mu", [0.0, 0.22])
def test_spatial_simulation_equals_the_numpy_path(mu):
    load = LoadCase(tensions_n={"1-2": 10.0})
    o = VPOptions(friction=Friction(mu=mu))
    run = lambda: simulate(prototype(), load, 0.03, options=o, method="newmark")  # noqa: E731
    keep = kernels.ENABLED
    kernels.ENABLED = False
    try:
        ref = run()
    finally:
        kernels.ENABLED = keep
    got = run()
    assert got.details["rhs_path"] == "compiled spatial kernel (numba)"
    assert "numpy" in ref.details["rhs_path"]
    assert np.max(np.abs(got.disk_positions_m[..., 1])) > 1e-4          # out of plane: y moves
    assert np.max(np.abs(got.disk_positions_m - ref.disk_positions_m)) < 1e-10
