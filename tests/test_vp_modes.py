"""VP natural frequencies (linearisation, FFT route) and the vpfea dynamic / modes commands."""

from __future__ import annotations

import numpy as np
import pytest

from vp_model.contact import Friction
from vp_model.design import prototype
from vp_model.dynamics.modes import fft_peak, linearise, vp_modes
from vp_model.dynamics.simulation import SingularMassError
from vp_model.loadcase import LoadCase
from vp_model.lumping import Lumping

DESIGN = prototype()


def test_modes_solve_the_generalised_eigenproblem_in_pairs():
    r = vp_modes(DESIGN, LoadCase(), contact="paper", n_modes=6, torsion=False)  # the 2 S model
    lin = linearise(DESIGN, LoadCase())
    assert r.model == "vp" and r.dofs == 16 and r.frequencies_hz.shape == (6,)
    assert lin.asymmetry < 1e-9
    assert np.all(np.diff(r.frequencies_hz) >= 0) and r.frequencies_hz[0] > 0
    w2 = np.asarray(r.details["omega2_rad2_s2"])
    for k in range(6):
        # K phi = w^2 M phi for the eigenvector behind each frequency
        ev = np.linalg.eigvals(np.linalg.solve(lin.M, lin.K))
        assert np.min(np.abs(ev - w2[k])) < 1e-8 * w2[k]
    # the prototype is axisymmetric in stiffness (gravity sag breaks it slightly): bending pairs
    assert r.frequencies_hz[1] == pytest.approx(r.frequencies_hz[0], rel=3e-4)  # measured 8.4e-5 apart
    assert set(r.labels[:2]) == {"bending-x", "bending-y"}
    assert r.mode_shapes.shape == (6, 8, 3)
    assert np.allclose(np.max(np.abs(r.mode_shapes), axis=(1, 2)), 1.0)


def test_planar_modes_are_the_in_plane_subset():
    # torsion on (the default): the twist modes (31.9 and 88.9 Hz) sit among the bending ones
    sp = vp_modes(DESIGN, LoadCase(), contact="paper", n_modes=9)
    pl = vp_modes(DESIGN, LoadCase(), contact="paper", n_modes=3, planar=True)
    inplane = sp.frequencies_hz[[i for i, lab in enumerate(sp.labels) if lab == "bending-x"]]
    assert np.allclose(pl.frequencies_hz, inplane[:3], rtol=1e-9)
    assert pl.labels == ("bending-x",) * 3


def test_table1_inertia_lowers_the_frequencies_and_refinement_converges():
    geo = vp_modes(DESIGN, LoadCase(), contact="paper", n_modes=2, planar=True).frequencies_hz[0]
    t1 = vp_modes(
        DESIGN, LoadCase(), contact="paper", n_modes=2, planar=True, lumping=Lumping(inertia="table1")
    ).frequencies_hz[0]
    assert -0.08 < t1 / geo - 1 < -0.06  # measured -6.9 %: Table 1's radial inertias are larger
    lump = Lumping(wire="tributary")
    f = [
        vp_modes(
            DESIGN, LoadCase(), contact="paper", n_modes=1, planar=True, subsegments=n, lumping=lump
        ).frequencies_hz[0]
        for n in (1, 2, 4)
    ]
    assert np.log2((f[1] - f[0]) / (f[2] - f[1])) == pytest.approx(2.0, abs=0.05)  # second order: measured 2.012
    # the time integration cannot use a singular M_wgt (massless frames) and says so;
    # the modes handle it (test_massless_frames_are_handled_and_converge_at_second_order)
    from vp_model.dynamics.simulation import VPDynamics
    from vp_model.model import VPModel

    model = VPModel.from_design(DESIGN, 4, Lumping(wire="paper"))
    with pytest.raises(SingularMassError, match="tributary"):
        VPDynamics(model, np.zeros(6), np.array([-9.81, 0, 0]), Friction(), planar=True)


def test_tensioned_modes_use_the_general_eigensolver_and_friction_damps():
    r = vp_modes(
        DESIGN, LoadCase(tensions_n={"2-2": 10.0}), contact="paper", n_modes=2, planar=True, friction=Friction(mu=0.3)
    )
    assert r.details["stiffness_asymmetry"] > 1e-9 and "eig " in r.details["method"]
    damped = r.details["damped_modes"]
    # friction damps mode 1 by 3.8 % and moves its frequency up by 1.16 % (measured)
    assert damped and damped[0]["damping_ratio"] == pytest.approx(0.038, abs=0.004)
    assert damped[0]["frequency_hz"] / r.frequencies_hz[0] - 1 == pytest.approx(0.0116, abs=0.002)


def test_fft_peak_bin_width_and_uncertainty():
    T, dt, f0 = 2.56, 1e-3, 8.8357
    t = np.arange(0, T + dt / 2, dt)
    pk = fft_peak(t, 0.3 * np.cos(2 * np.pi * f0 * t) + 1.0)
    assert pk.n_samples == 2560 and pk.record_s == pytest.approx(T) and pk.bin_hz == pytest.approx(1 / T)
    assert pk.uncertainty_hz == pytest.approx(0.5 / T)
    assert abs(pk.frequency_hz - f0) <= pk.uncertainty_hz
    assert abs(pk.frequency_hz / pk.bin_hz - round(pk.frequency_hz / pk.bin_hz)) < 1e-9
    assert abs(pk.refined_hz - f0) < abs(pk.frequency_hz - f0)
    with pytest.raises(ValueError, match="uniformly"):
        fft_peak(np.array([0, 1, 3, 4, 5.0]), np.zeros(5))


def test_massless_frames_are_handled_and_converge_at_second_order():
    """wire='paper' with subsegments > 1 leaves frames massless (M_wgt singular): the modes
    come from M x = K x / omega^2 with the infinite-frequency directions dropped."""
    from vp_model.design import prototype
    from vp_model.dynamics.modes import vp_modes
    from vp_model.lumping import Lumping

    f1 = []
    for n in (1, 2, 4, 8):
        r = vp_modes(prototype(), contact="paper", n_modes=2, subsegments=n, lumping=Lumping(wire="paper"), planar=True)
        assert np.all(np.isfinite(r.frequencies_hz))
        if n >= 4:
            assert "infinite-frequency modes dropped" in r.details["method"]
        f1.append(r.frequencies_hz[0])
    d = np.abs(np.diff(f1))
    orders = np.log2(d[:-1] / d[1:])
    assert np.all(np.abs(orders - 2.0) < 0.03), orders  # measured 2.006, 2.001
