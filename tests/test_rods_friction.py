"""Coulomb friction at the holes (RodsOptions.mu > 0) in the shooting and energy methods."""

import numpy as np
import pytest

from fea_reference.rods import RodsOptions, solve_static
from vp_model import LoadCase, prototype

D = prototype()


def test_mu_to_zero_is_frictionless():
    load = LoadCase(tensions_n={"1-1": 30.0})
    a = solve_static(D, load)
    b = solve_static(D, load, RodsOptions(mu=1e-12))
    assert b.converged and np.max(np.abs(a.disk_positions_m - b.disk_positions_m)) < 1e-9


def test_axial_force_drops_by_mu_normal_force_at_every_hole():
    """Free holes, rod 2-2 pulled at 30 N, mu = 0.22: the rod slides at every hole, and across
    each hole its axial force drops by exactly mu |f_n| (1e-9 N), so the sum of the drops is
    mu sum |f_n|; the tip deflects less than without friction."""
    load = LoadCase(tensions_n={"2-2": 30.0})
    a = solve_static(D, load)
    r = solve_static(D, load, RodsOptions(mu=0.22))
    assert r.converged
    ax = r.details["rod_axial_force_at_holes"]["2-2"]
    before, after, fn = (np.array(ax[k]) for k in ("before_n", "after_n", "normal_contact_n"))
    drop = before[:-1] - after
    assert np.all(drop > 0)
    assert np.max(np.abs(drop - 0.22 * fn)) < 1e-9
    assert abs(drop.sum() - 0.22 * fn.sum()) < 1e-9
    assert all(r.details["friction"]["2-2"]["sliding"])
    straight = np.array([0.0, 0.0, D.length_m])
    assert np.linalg.norm(r.tip_position_m - straight) < np.linalg.norm(a.tip_position_m - straight) - 5e-3


@pytest.mark.parametrize("rod", ["1-1", "2-2"])
@pytest.mark.parametrize("holes", ["free", "tied"])
def test_table2_cases_converge_and_energy_agrees(rod, holes):
    """Table-2 style: 30 N at mu = 0.22 converges in both methods; the energy method
    (Richardson of 16 and 32 elements) agrees with the shooting to 1e-4 mm (measured 1.1-2.4e-5
    mm; of 32 and 64 elements 1.3-2.2e-5 mm, of 8 and 16 1.8-5.8e-5 mm: the floor is reached at
    16).  Friction holds the tip back (measured 4.6 / 3.3 mm for rod 1-1, 12.9 / 11.2 mm for rod
    2-2, free / tied)."""
    load = LoadCase(tensions_n={rod: 30.0})
    a = solve_static(D, load, RodsOptions(holes=holes))
    s = solve_static(D, load, RodsOptions(holes=holes, mu=0.22, steps_per_spacing=16))
    assert s.converged
    t = [
        solve_static(D, load, RodsOptions(holes=holes, mu=0.22, method="energy", elements_per_spacing=n))
        for n in (16, 32)
    ]
    assert all(e.converged for e in t)
    rich = (4 * t[1].tip_position_m - t[0].tip_position_m) / 3
    assert np.linalg.norm(rich - s.tip_position_m) < 1e-7
    assert np.linalg.norm(s.tip_position_m - a.tip_position_m) > 3e-3


def test_barely_sliding_hole_is_regularised_stick():
    """Free holes, rod 1-1 at 30 N, mu = 0.22: the passive segment-2 rods barely slide; at disk 5
    their friction is a regularised stick (|phi| < mu |f_n|), and the answer converges as the
    regularisation length shrinks (1e-7 -> 1e-8 m moves the tip by < 1e-3 mm)."""
    load = LoadCase(tensions_n={"1-1": 30.0})
    r7 = solve_static(D, load, RodsOptions(mu=0.22, friction_regularization_m=1e-7))
    r8 = solve_static(D, load, RodsOptions(mu=0.22))
    assert r7.converged and r8.converged
    ratio = np.array(r8.details["friction"]["2-1"]["ratio_to_coulomb"])
    assert np.any(np.abs(ratio) < 0.99)
    assert np.linalg.norm(r7.tip_position_m - r8.tip_position_m) < 1e-6
