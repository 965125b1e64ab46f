"""simulate() on the spatial chain dispatches to the compiled spatial kernel, same answer."""

from __future__ import annotations

import numpy as np
import pytest

import vp_model.backend
from vp_model import Friction, LoadCase, VPOptions, prototype, simulate

pytestmark = pytest.mark.skipif(not vp_model.backend.numba_importable()[0], reason="numba unavailable")


@pytest.mark.parametrize("mu", [0.0, 0.22])
def test_spatial_simulation_equals_the_numpy_path(mu):
    load = LoadCase(tensions_n={"1-2": 10.0})
    run = lambda backend: simulate(
        prototype(),
        load,
        # 10 ms (45-46 steps, 6-7 halvings; y moves 3.7 mm): the numpy twin costs 1/5 of 30 ms's
        0.01,
        method="newmark",  # noqa: E731
        # torsion=False: the model the compiled kernels implement (a twist runs on numpy)
        options=VPOptions(contact="paper", friction=Friction(mu=mu), backend=backend, torsion=False),
    )
    ref = run("numpy")
    got = run("numba")
    assert got.details["rhs_path"] == "compiled spatial kernel (numba)"
    assert "numpy" in ref.details["rhs_path"]
    assert got.backend["ran"] == "numba" and ref.backend["ran"] == "numpy"
    assert np.max(np.abs(got.disk_positions_m[..., 1])) > 1e-4  # out of plane: y moves
    assert np.max(np.abs(got.disk_positions_m - ref.disk_positions_m)) < 1e-10  # measured 6e-16 / 8e-16
