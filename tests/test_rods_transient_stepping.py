"""The rods transient's stepping (fea_reference.rods.transient.Stepping): the default (the fused
planar kinetic terms) against the previous path's (PREVIOUS_STEPPING: per-rod kinetic terms), and a
looser LU refresh rule (refactor_ratio 0.5) against it.  Both solve the same midpoint equations to
the same tolerance, so their trajectories agree to what that tolerance allows; the fused terms equal
the per-rod ones at round-off.

Bound: each step stops at a scaled residual of at most ``newton_tol`` (1e-9 m, an equivalent
length), so one step's state differs between the two iterations by about that; the scheme is
stable (a bounded oscillation, no exponential growth of perturbations), so over n steps the
disk positions differ by at most about n * newton_tol.  Measured: 1.8e-9 m over the quick
report's 320 steps, 8e-10 m over the 50 and 20 steps here; asserted: n * newton_tol (5e-8 m over
50 steps), which a path solving different equations would miss by orders of magnitude (the steps
here move the tip by 62 mm and 14 mm).
"""

from __future__ import annotations

import numpy as np
import pytest

from fea_reference.rods import RodsOptions, simulate
from fea_reference.rods.transient import PREVIOUS_STEPPING, Stepping, _assemble_d1, _assemble_rows
from vp_model import prototype
from vp_model.loadcase import LoadCase
from vp_model.results import InputError

TOL = 1e-9  # simulate's default newton_tol (m)


@pytest.fixture(scope="module")
def design():
    return prototype()


@pytest.mark.parametrize(
    "rods, planar, t_end, stepping",
    [
        ({"1-1": 10.0}, None, 0.05, Stepping()),
        ({"1-1": 10.0}, None, 0.05, Stepping(refactor_ratio=0.5)),
        ({"2-1": 10.0}, False, 0.02, Stepping(refactor_ratio=0.5)),
    ],
    ids=["planar rod11 default", "planar rod11 ratio 0.5", "spatial rod21 ratio 0.5"],
)
def test_new_stepping_agrees_with_the_previous_path(design, rods, planar, t_end, stepping):
    load, o = LoadCase(tensions_n=rods), RodsOptions(dyn_elements_per_spacing=2, planar=planar)
    new = simulate(design, load, t_end, o, stepping=stepping)
    old = simulate(design, load, t_end, o, stepping=PREVIOUS_STEPPING)
    assert new.success and old.success and new.steps == old.steps
    assert new.details["stepping"] == {"refactor_ratio": stepping.refactor_ratio, "fused_kinetic": True}
    assert old.details["stepping"] == {"refactor_ratio": 0.25, "fused_kinetic": False}
    if stepping.refactor_ratio > 0.25:  # the looser refresh rule: fewer factorizations, more iterations
        assert new.details["factorizations"] < old.details["factorizations"]
        assert new.newton_iterations >= old.newton_iterations
    P, Q = np.asarray(new.disk_positions_m), np.asarray(old.disk_positions_m)
    swing = float(np.max(np.abs(Q[:, -1, 0] - Q[0, -1, 0])))
    assert swing > 1e-4  # the step moves the tip: the comparison is not of two resting states
    assert float(np.max(np.abs(P - Q))) <= new.steps * TOL


def test_d1_rows_alone_equal_the_full_assembly(design):
    from fea_reference.rods.layout import build_layout
    from fea_reference.rods.planar_dynamics import PlanarDynamics
    from vp_model.loadcase import bind

    lay = build_layout(design, bind(LoadCase(tensions_n={"1-1": 5.0}), design), True)
    model = PlanarDynamics(lay, design, tied=False, n_el=2)
    kin = model.kinetic_terms()
    rng = np.random.default_rng(3)
    q0 = model.initial_guess()[: model.n_primal]
    q1 = q0 + 1e-3 * rng.standard_normal(q0.size)
    d1, _, _ = _assemble_rows(kin, q0, q1, 1e-3, model.n_primal)
    assert np.array_equal(_assemble_d1(kin, q0, q1, 1e-3, model.n_primal), d1)


@pytest.mark.parametrize("n_el, m_act", [(2, 0.0), (3, 0.05)])
def test_fused_kinetic_terms_equal_the_per_rod_terms(design, n_el, m_act):
    """One vectorised term over every rod (zero-weight padding) is the per-rod kinetic energy: the
    kinetic rows, their complex-step Jacobian and the mass matrix agree at round-off."""
    from fea_reference.rods.layout import build_layout
    from fea_reference.rods.linearise import mass_matrix_from_terms
    from fea_reference.rods.planar_dynamics import PlanarDynamics, planar_kinetic_terms
    from fea_reference.rods.transient import _kinetic_jacobian
    from vp_model.loadcase import bind

    lay = build_layout(design, bind(LoadCase(tensions_n={"2-2": 5.0}), design), True)
    model = PlanarDynamics(lay, design, tied=False, n_el=n_el)
    fused, per_rod = (planar_kinetic_terms(model, design, m_act, fused=f) for f in (True, False))
    assert len(fused) == 3 and len(per_rod) == 1 + 2 * lay.n_rods and lay.n_rods > 1
    rng = np.random.default_rng(7)
    npr, dt = model.n_primal, 1e-3
    q0 = model.initial_guess()[:npr]
    q1 = q0 + 1e-3 * rng.standard_normal(npr)
    (a1, a2, ak), (b1, b2, bk) = (_assemble_rows(t, q0, q1, dt, npr) for t in (fused, per_rod))
    assert np.max(np.abs(a1 - b1)) <= 1e-14 * np.max(np.abs(b1))
    assert np.max(np.abs(a2 - b2)) <= 1e-14 * np.max(np.abs(b2))
    assert ak == pytest.approx(bk, rel=1e-14) and bk > 0
    Ja, Jb = (_kinetic_jacobian(t, q0, q1, dt, npr) for t in (fused, per_rod))
    assert abs(Ja - Jb).max() <= 1e-14 * abs(Jb).max()
    v = np.concatenate([q1, np.zeros(model.n - npr)])
    Ma, Mb = (mass_matrix_from_terms(t, v, npr) for t in (fused, per_rod))
    assert abs(Ma - Mb).max() <= 1e-14 * abs(Mb).max()


@pytest.mark.parametrize("bad", [0.0, 1.0, -0.5, True, "0.5", float("nan")])
def test_bad_refactor_ratio_is_refused(bad):
    with pytest.raises(InputError, match="refactor_ratio"):
        Stepping(refactor_ratio=bad)


def test_bad_fused_kinetic_is_refused():
    with pytest.raises(InputError, match="fused_kinetic"):
        Stepping(fused_kinetic=1)


def test_stepping_must_be_a_stepping(design):
    with pytest.raises(InputError, match="stepping"):
        simulate(design, LoadCase(tensions_n={"1-1": 5.0}), 0.01, stepping={"refactor_ratio": 0.5})
