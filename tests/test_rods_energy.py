"""The independent discrete-energy / KKT method (method="energy") against the shooting method."""

import math

import numpy as np
import pytest

from fea_reference.rods import RodsOptions, solve_static
from vp_model import LoadCase, prototype

D = prototype()


@pytest.mark.parametrize("rod", ["1-1", "2-2"])
@pytest.mark.parametrize("holes", ["free", "tied"])
def test_energy_agrees_with_shooting(rod, holes):
    """Second order in the element length (order fitted from 16, 32, 64 elements per spacing,
    measured 1.99-2.01); the Richardson extrapolation of 32 and 64 agrees with the shooting
    tip (16 RK4 steps per spacing) to 1e-4 mm (measured 1.5-3.0e-5 mm), and 64 elements alone to
    2e-4 mm (measured 0.7-1.8e-4 mm)."""
    load = LoadCase(tensions_n={rod: 30.0})
    ref = solve_static(D, load, RodsOptions(holes=holes, steps_per_spacing=16))
    res = [
        solve_static(D, load, RodsOptions(holes=holes, method="energy", elements_per_spacing=n)) for n in (16, 32, 64)
    ]
    assert ref.converged and all(r.converged for r in res)
    assert all(r.details["method"] == "energy" for r in res)
    tips = np.array([r.tip_position_m for r in res])
    d = np.linalg.norm(np.diff(tips, axis=0), axis=1)
    assert 1.9 < math.log2(d[0] / d[1]) < 2.1
    rich = (4 * tips[2] - tips[1]) / 3
    assert np.linalg.norm(rich - ref.tip_position_m) < 1e-7  # 1e-4 mm
    assert np.linalg.norm(tips[2] - ref.tip_position_m) < 2e-7
    e = res[2]
    # the other outputs follow: pull-in, guide moment, contact forces (to the O(h^2) error)
    for name in ("1-1", "2-2"):
        assert abs(e.details["rod_pull_in_m"][name] - ref.details["rod_pull_in_m"][name]) < 1e-7
        # measured <= 3.4e-4 N (free), 3.9e-5 N (tied)
        assert np.max(np.abs(e.contact_forces_n[name] - ref.contact_forces_n[name])) < 1e-3
    assert np.max(np.abs(e.details["global_force_balance_n"])) < 1e-11  # measured <= 5.9e-13 N
    assert np.max(np.abs(e.details["global_moment_balance_n_m"])) < 1e-11


def test_energy_tension_readings_and_no_gravity():
    """The plate reading (T_act = T + mu_g^2 / (2 EI) from the guide's moment multiplier) and a
    gravity-free combined case agree with the shooting as well (measured 9.0e-6 / 4.5e-6 mm)."""
    for load, o in (
        (LoadCase(tensions_n={"1-1": 25.0, "2-2": 10.0}, gravity_m_s2=0.0), {}),
        (LoadCase(tensions_n={"1-1": 20.0}), {"tension_at": "plate"}),
    ):
        ref = solve_static(D, load, RodsOptions(steps_per_spacing=16, **o)).tip_position_m
        t = [
            solve_static(D, load, RodsOptions(method="energy", elements_per_spacing=n, **o)).tip_position_m
            for n in (32, 64)
        ]
        assert np.linalg.norm((4 * t[1] - t[0]) / 3 - ref) < 5e-8


def test_energy_refuses_spatial_case():
    from vp_model.results import InputError

    with pytest.raises(InputError, match="planar") as e:
        solve_static(D, LoadCase(tensions_n={"1-2": 5.0}), RodsOptions(method="energy"))
    assert e.value.field == "method"
