"""The coupled statics' gravity start (:mod:`vp_model.coupled.start`).

Held to: the scalar chain against :func:`vp_model.kinematics.chain_kinematics` (round-off, both
sides of the series limit); the curvature change against the exact generalised gravity forces of
Eq. (2) (:func:`vp_model.kinematics.generalised_forces`): equal at the straight robot, where the
moment about an arc's midpoint is exact, and to O(theta^2) bent; the planar route against the
spatial one; and its use: a smaller start residual and one Newton iteration fewer with tied holes,
the same equilibrium.
"""

from __future__ import annotations

import numpy as np
import pytest

from vp_model import LoadCase, Lumping, VPOptions, prototype, solve_static
from vp_model.coupled import start as cs
from vp_model.coupled import statics as cst
from vp_model.kinematics import chain_kinematics, generalised_forces
from vp_model.loadcase import bind

DESIGN = prototype()
LUMP = Lumping(mass="geometry", inertia="geometry", wire="tributary")
FR = cst._frames(DESIGN, 1, LUMP)


@pytest.mark.parametrize("scale", [1e-3, 0.5, 8.0])  # below and above the series limit
def test_chain_is_the_model_kinematics(scale):
    q = np.random.default_rng(3).normal(size=(FR.n_frames, 2)) * scale
    p, Rs = cs.arc_chain(q, FR.lengths_m)
    kin = chain_kinematics(q, FR.lengths_m)
    assert np.max(np.abs(p[1:] - kin.p)) <= 1e-15
    assert np.max(np.abs(Rs - kin.R_parent)) <= 1e-14
    assert np.all(p[0] == 0.0)


def _exact_correction(q, g):
    """The generalised gravity forces of the frames' weights at q, over L EJ (1/m)."""
    kin = chain_kinematics(q, FR.lengths_m)
    F = FR.mass_kg[:, None] * np.asarray(g)[None, :]
    Q = generalised_forces(kin, F, np.zeros_like(F))
    ej = FR.core_ej + FR.rod_ej.sum(-1)
    return Q / (FR.lengths_m * ej)[:, None]


@pytest.mark.parametrize("g", [(-9.81, 0.0, 0.0), (-6.0, 4.0, -5.0)])
def test_straight_correction_is_the_exact_generalised_gravity_force(g):
    q = np.zeros((FR.n_frames, 2))
    dq = cs.gravity_start(FR, q, g, planar=False) - q
    ref = _exact_correction(q, g)
    assert np.max(np.abs(ref)) > 0.1  # 1/m: a correction that matters
    assert np.max(np.abs(dq - ref)) <= 1e-12 * np.max(np.abs(ref))


def test_bent_correction_agrees_to_second_order_in_the_arc_angle():
    rng = np.random.default_rng(5)
    base = rng.normal(size=(FR.n_frames, 2))
    errs = []
    for s in (0.5, 0.25, 0.125):  # arc angles theta = |k| L ~ 0.015 s
        q = base * s
        dq = cs.gravity_start(FR, q, (-9.81, 0.0, 0.0), planar=False) - q
        ref = _exact_correction(q, (-9.81, 0.0, 0.0))
        errs.append(np.max(np.abs(dq - ref)) / np.max(np.abs(ref)))
    order = np.polyfit(np.log([0.5, 0.25, 0.125]), np.log(errs), 1)[0]
    assert errs[0] < 1e-3
    assert order > 1.8, (errs, order)


def test_planar_route_is_the_spatial_route_in_the_plane():
    q = np.random.default_rng(2).normal(size=(FR.n_frames, 2)) * 3.0
    q[:, 1] = 0.0
    g = (-9.81, 0.0, 2.0)
    qp = cs.gravity_start(FR, q, g, planar=True)
    qs = cs.gravity_start(FR, q, g, planar=False)
    assert np.max(np.abs(qp - qs)) <= 1e-15
    assert np.all(qp[:, 1] == 0.0)


def test_no_gravity_returns_the_start_itself():
    q = np.ones((FR.n_frames, 2))
    assert cs.gravity_start(FR, q, (0.0, 0.0, 0.0), planar=False) is q


def _start_residual(holes, tensions, with_gravity):
    opts = VPOptions(contact="coupled", holes=holes, lumping=LUMP)
    load = bind(LoadCase(tensions_n=tensions, gravity_m_s2=9.81), DESIGN)
    sysm = cst.coupled_system(DESIGN, opts, True)
    g = np.asarray(load.gravity, dtype=float)
    q = cs.tendon_start(FR, load.tensions, True)
    if with_gravity:
        q = cs.gravity_start(FR, q, g, True)
    T = sysm.backbone_tensions(load.tensions)
    x0 = cst.initial_guess(sysm, q, T, g)
    r = np.real(sysm.residual(x0[None, :], T, g)[0])
    return sysm.scaled_norm(r)


def test_tied_start_residual_falls_to_that_of_the_weightless_estimate():
    before = _start_residual("tied", {"1-1": 30.0}, False)
    after = _start_residual("tied", {"1-1": 30.0}, True)
    assert after < 0.1 * before, (before, after)  # measured 1.74 -> 0.077


@pytest.mark.parametrize(
    "tensions,planar",
    [({"1-1": 30.0}, True), ({"1-1": 25.0, "2-2": 15.0}, True), ({"2-1": 10.0}, False)],
)
def test_tied_solve_takes_one_iteration_fewer_to_the_same_equilibrium(monkeypatch, tensions, planar):
    opts = VPOptions(contact="coupled", holes="tied", lumping=LUMP)
    load = LoadCase(tensions_n=tensions, gravity_m_s2=9.81)
    new = solve_static(DESIGN, load, opts)
    monkeypatch.setattr(cst, "gravity_start", lambda fr, q, g, planar: q)
    old = solve_static(DESIGN, load, opts)
    assert new.converged and old.converged
    assert new.details["planar"] is planar
    assert (old.iterations, new.iterations) == (3, 2)
    assert np.max(np.abs(np.asarray(new.disk_positions_m) - np.asarray(old.disk_positions_m))) <= 1e-10
