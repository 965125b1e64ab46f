"""The coupled statics' start for tied holes (:mod:`vp_model.coupled.start`).

Held to: the scalar chain against :func:`vp_model.kinematics.chain_kinematics` (round-off, both
sides of the series limit); the weights' moment against the exact generalised gravity forces of
Eq. (2) (:func:`vp_model.kinematics.generalised_forces`): equal at the straight robot, where the
moment about an arc's midpoint is exact, and to O(theta^2) bent; the planar route against the
spatial one; G(k) against the complex-step gradient of the concentric rods' energy; without
gravity the start is the KKT equilibrium itself; and its use: fewer Newton iterations to the same
equilibrium, one Jacobian for a one-step solve.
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


def _count_jacobians(monkeypatch, kernel_class) -> dict:
    """{"J": Jacobian calls, "r": residual-only calls} of ``kernel_class.residual_and_jacobian`` from now on."""
    calls = {"J": 0, "r": 0}
    orig = kernel_class.residual_and_jacobian

    def counted(self, *a, **k):
        calls["J" if k.get("jacobian", a[4] if len(a) > 4 else True) else "r"] += 1
        return orig(self, *a, **k)

    monkeypatch.setattr(kernel_class, "residual_and_jacobian", counted)
    return calls


@pytest.mark.parametrize("scale", [1e-3, 0.5, 8.0])  # below and above the series limit
def test_chain_is_the_model_kinematics(scale):
    q = np.random.default_rng(3).normal(size=(FR.n_frames, 2)) * scale
    p, Rs = cs.arc_chain(q, FR.lengths_m)
    kin = chain_kinematics(q, FR.lengths_m)
    assert np.max(np.abs(p[1:] - kin.p)) <= 1e-15
    assert np.max(np.abs(Rs - kin.R_parent)) <= 1e-14
    assert np.all(p[0] == 0.0)


def _exact_moment(q, g):
    """The generalised gravity forces of the frames' weights at q (Eq. (2)) over each arc's length (N m)."""
    kin = chain_kinematics(q, FR.lengths_m)
    F = FR.mass_kg[:, None] * np.asarray(g)[None, :]
    return generalised_forces(kin, F, np.zeros_like(F)) / FR.lengths_m[:, None]


@pytest.mark.parametrize("g", [(-9.81, 0.0, 0.0), (-6.0, 4.0, -5.0)])
def test_straight_moment_is_the_exact_generalised_gravity_force(g):
    q = np.zeros((FR.n_frames, 2))
    M = cs.gravity_moments(FR, q, g, planar=False)
    ref = _exact_moment(q, g)
    assert np.max(np.abs(ref)) > 1e-4  # N m
    assert np.max(np.abs(M - ref)) <= 1e-12 * np.max(np.abs(ref))


def test_bent_moment_agrees_to_second_order_in_the_arc_angle():
    rng = np.random.default_rng(5)
    base = rng.normal(size=(FR.n_frames, 2))
    errs = []
    for s in (0.5, 0.25, 0.125):  # arc angles theta = |k| L ~ 0.015 s
        q = base * s
        M = cs.gravity_moments(FR, q, (-9.81, 0.0, 0.0), planar=False)
        ref = _exact_moment(q, (-9.81, 0.0, 0.0))
        errs.append(np.max(np.abs(M - ref)) / np.max(np.abs(ref)))
    order = np.polyfit(np.log([0.5, 0.25, 0.125]), np.log(errs), 1)[0]
    assert errs[0] < 1e-3  # measured 6.1e-5
    assert order > 1.8, (errs, order)  # measured 2.00


def test_planar_moment_is_the_spatial_moment_in_the_plane():
    q = np.random.default_rng(2).normal(size=(FR.n_frames, 2)) * 3.0
    q[:, 1] = 0.0
    g = (-9.81, 0.0, 2.0)
    Mp = cs.gravity_moments(FR, q, g, planar=True)
    Ms = cs.gravity_moments(FR, q, g, planar=False)
    assert np.max(np.abs(Mp[:, 0] - Ms[:, 0])) <= 1e-15
    assert np.all(Mp[:, 1] == 0.0)


def test_concentric_moments_are_the_gradient_of_the_concentric_energy():
    """G(k) against the complex-step gradient of E_c J_c |k|^2 / 2 + sum_r E_r J_r |k|^2 / (2 (1 - k.r))."""
    q = np.random.default_rng(4).normal(size=(FR.n_frames, 2)) * 2.0
    G = cs.concentric_moments(FR, q, planar=False)
    h = 1e-30
    for c in range(2):
        k = q.astype(complex)
        k[:, c] += 1j * h
        d = 1.0 - k @ FR.holes_m.T
        k2 = np.sum(k * k, axis=1)
        E = FR.core_ej * k2 / 2 + np.sum(FR.rod_ej * k2[:, None] / (2 * d), axis=1)
        assert np.max(np.abs(G[:, c] - E.imag / h)) <= 1e-12 * np.max(np.abs(G))


def _opts(holes="tied"):
    return VPOptions(contact="coupled", holes=holes, lumping=LUMP)


def _start_residual(tensions, planar, gravity, start):
    load = bind(LoadCase(tensions_n=tensions, gravity_m_s2=gravity), DESIGN)
    sysm = cst.coupled_system(DESIGN, _opts(), planar)
    g = np.asarray(load.gravity, dtype=float)
    q = cs.tied_start(FR, load.tensions, g, planar) if start == "tied" else cs.tendon_start(FR, load.tensions, planar)
    T = sysm.backbone_tensions(load.tensions)
    x0 = cst.initial_guess(sysm, q, T, g)
    return sysm.scaled_norm(np.real(sysm.residual(x0[None, :], T, g)[0]))


@pytest.mark.parametrize("tensions,planar", [({"1-1": 30.0}, True), ({"2-2": 30.0}, True), ({"2-1": 10.0}, False)])
def test_without_gravity_the_tied_start_is_the_equilibrium(tensions, planar):
    before = _start_residual(tensions, planar, 0.0, "continuum")
    after = _start_residual(tensions, planar, 0.0, "tied")
    assert before > 5e-3  # measured 0.083, 0.24, 0.0072
    assert after < 1e-5, after  # measured 2.4e-7, 1.7e-6, 3.3e-7


def test_with_gravity_the_tied_start_residual_falls_a_hundredfold():
    before = _start_residual({"1-1": 30.0}, True, 9.81, "continuum")
    after = _start_residual({"1-1": 30.0}, True, 9.81, "tied")
    assert after < 0.01 * before, (before, after)  # measured 1.74 -> 0.0098


def test_an_arc_bent_past_the_limit_keeps_the_continuum_estimate():
    T = np.zeros(FR.holes_m.shape[0])
    T[0] = 1e5  # N: k.r far above 1 - MIN_ONE_MINUS_KR
    q = cs.tied_start(FR, T, np.zeros(3), True)
    assert np.array_equal(q, cs.tendon_start(FR, T, True))


@pytest.mark.parametrize(
    "tensions,planar,gravity,iterations",  # (with the continuum estimate, at most with the tied start)
    [
        ({"1-1": 30.0}, True, 9.81, (3, 2)),
        ({"2-2": 30.0}, True, 9.81, (3, 2)),
        ({"1-1": 25.0, "2-2": 15.0}, True, 9.81, (3, 2)),
        ({"2-1": 10.0}, False, 9.81, (3, 2)),
        ({"2-2": 30.0}, True, 0.0, (3, 1)),
        ({"2-1": 10.0}, False, 0.0, (2, 1)),
    ],
)
def test_tied_solves_take_fewer_iterations_to_the_same_equilibrium(monkeypatch, tensions, planar, gravity, iterations):
    load = LoadCase(tensions_n=tensions, gravity_m_s2=gravity)
    new = solve_static(DESIGN, load, _opts())
    monkeypatch.setitem(cst.TIED_START, "on", False)  # the continuum estimate (the benchmark's switch)
    old = solve_static(DESIGN, load, _opts())
    assert new.converged and old.converged
    assert new.details["planar"] is planar
    assert old.iterations == iterations[0] and new.iterations <= iterations[1]  # (0: the start met tol)
    assert np.max(np.abs(np.asarray(new.disk_positions_m) - np.asarray(old.disk_positions_m))) <= 1e-10


def test_a_one_step_solve_forms_one_jacobian(monkeypatch):
    """A start within sqrt(tol) takes its trial point's residual alone (res^2 <= tol: likely the last step)."""
    from vp_model.kernels.coupled_fast import PlanarCoupledFast

    calls = _count_jacobians(monkeypatch, PlanarCoupledFast)
    res = solve_static(DESIGN, LoadCase(tensions_n={"2-2": 30.0}, gravity_m_s2=0.0), _opts())
    assert res.converged and res.iterations == 1
    assert calls == {"J": 1, "r": 1}


def test_the_benchmark_row_compares_the_two_starts(capsys):
    """``python -m validation.bench coupled``'s start row: both starts timed, the switch restored."""
    from validation.bench.coupled import _start_row

    _start_row(DESIGN, LoadCase(tensions_n={"1-1": 30.0}, gravity_m_s2=9.81), _opts(), repeat=1)
    line = capsys.readouterr().out
    assert "(3 it) from the continuum estimate" in line and "(2 it) from the tied start" in line
    assert cst.TIED_START["on"] is True


def test_chord_rules():
    from vp_model.newton import CHORD_MARGIN, chord_converges, chord_plausible

    tol = 1e-9
    assert chord_converges(3e-7, 1e-2, tol)  # 9e-12 <= 0.15 tol
    assert not chord_converges(1e-6, 1e-3, tol)  # 1e-9 > 0.15 tol
    assert not chord_converges(1e-12, np.inf, tol)  # no previous step: no chord
    assert chord_converges(np.sqrt(CHORD_MARGIN * tol * 1e-2) * 0.999, 1e-2, tol)
    assert chord_plausible(1e-2, np.inf, tol) and not chord_plausible(2.6, np.inf, tol)
    assert not chord_plausible(6.7e-2, 2.6, tol)  # a free solve's second step: lands too far


def test_a_chord_step_that_misses_is_followed_by_a_fresh_jacobian():
    """Chords forced on from the continuum estimate (rods 1-1 25 N + 2-2 15 N, tied): the chord
    step misses the tolerance, the next step takes a fresh Jacobian, the same equilibrium."""
    load = bind(LoadCase(tensions_n={"1-1": 25.0, "2-2": 15.0}, gravity_m_s2=9.81), DESIGN)
    sysm = cst.coupled_system(DESIGN, _opts(), True)
    g = np.asarray(load.gravity, dtype=float)
    T = sysm.backbone_tensions(load.tensions)
    x0 = cst.initial_guess(sysm, cs.tendon_start(FR, load.tensions, True), T, g)
    runs = {c: cst.newton_kkt(sysm, x0, T, g, tol=1e-9, max_iterations=30, chords=c) for c in (False, True)}
    (xa, oka, ita, _, _), (xb, okb, itb, resb, _) = runs[False], runs[True]
    assert oka and okb and resb <= 1e-9
    assert (ita, itb) == (3, 4)  # the missed chord step costs one iteration
    assert np.max(np.abs(xa[: sysm.n_primal] - xb[: sysm.n_primal])) <= 1e-9 * np.max(np.abs(xa[: sysm.n_primal]))


@pytest.mark.parametrize("tensions", [{"1-1": 5.0}, {"2-2": 30.0}, {"1-1": 45.0}])
def test_chord_solves_meet_the_tolerance_at_the_same_equilibrium(monkeypatch, tensions):
    from vp_model.kernels import coupled_fast

    load = LoadCase(tensions_n=tensions, gravity_m_s2=9.81)
    new = solve_static(DESIGN, load, _opts())
    monkeypatch.setitem(coupled_fast.CHORDS, "on", False)
    old = solve_static(DESIGN, load, _opts())
    assert new.converged and new.residual <= 1e-9 and new.iterations == old.iterations
    assert old.residual < 1e-12 and new.residual > old.residual  # measured 6e-14 - 9e-14 against 4e-13 - 5.5e-10
    assert np.max(np.abs(np.asarray(new.disk_positions_m) - np.asarray(old.disk_positions_m))) <= 1e-12


def _friction_with_and_without_chords(monkeypatch, kernel_cls, holes: str, tensions: dict):
    """(solve with chord steps, solve without, Jacobians of each) of a mu 0.22 solve under gravity."""
    from vp_model.friction_law import Friction
    from vp_model.kernels import coupled_fast

    opts = VPOptions(contact="coupled", holes=holes, lumping=LUMP, friction=Friction(mu=0.22, tol=1e-10))
    load = LoadCase(tensions_n=tensions, gravity_m_s2=9.81)
    calls = _count_jacobians(monkeypatch, kernel_cls)
    new = solve_static(DESIGN, load, opts)
    j_new, calls["J"] = calls["J"], 0
    monkeypatch.setitem(coupled_fast.CHORDS, "on", False)
    old = solve_static(DESIGN, load, opts)
    return new, old, j_new, calls["J"]


@pytest.mark.parametrize("holes", ["tied", "free"])
def test_spatial_friction_iterations_take_chord_steps_to_the_same_equilibrium(monkeypatch, holes):
    """Out of the plane (the Python loop on the compiled spatial kernel) as in the plane below."""
    from vp_model.kernels import coupled_spatial

    new, old, j_new, j_old = _friction_with_and_without_chords(
        monkeypatch, coupled_spatial.SpatialCoupledKernel, holes, {"2-1": 10.0}
    )
    assert new.converged and old.converged and new.iterations == old.iterations
    assert not new.details["planar"] and j_old > j_new
    assert np.max(np.abs(np.asarray(new.disk_positions_m) - np.asarray(old.disk_positions_m))) <= 1e-12


@pytest.mark.parametrize("holes", ["tied", "free"])
def test_friction_iterations_take_chord_steps_to_the_same_equilibrium(monkeypatch, holes):
    """Each friction iteration's Newton starts from the last equilibrium: chord steps there (both
    hole models) leave the iterations and the equilibrium as they were (measured on 64 solves)."""
    from vp_model.kernels import coupled_fast

    new, old, j_new, j_old = _friction_with_and_without_chords(
        monkeypatch, coupled_fast.PlanarCoupledFast, holes, {"1-1": 10.0}
    )
    assert new.converged and old.converged and new.iterations == old.iterations
    assert j_old - j_new >= 3  # measured 13 -> 8 (tied), 21 -> 17 (free) Jacobians
    assert np.max(np.abs(np.asarray(new.disk_positions_m) - np.asarray(old.disk_positions_m))) <= 1e-12


@pytest.mark.parametrize("tensions,planar", [({"2-2": 30.0}, True), ({"1-1": 30.0}, True), ({"1-2": 30.0}, False)])
def test_paper_contact_frictionless_starts_from_the_tied_start(tensions, planar):
    """The paper contact without friction tries the tied start first (vp_model.statics.solve): the
    same equilibrium as the paper's two steps (q0 given: straight, the previous default), in a few
    iterations (rod 2-2 30 N: 4 against 66, whose second step failed into the continuation)."""
    opts = VPOptions(contact="paper", lumping=LUMP, contact_method="direct")
    load = LoadCase(tensions_n=tensions, gravity_m_s2=9.81)
    new = solve_static(DESIGN, load, opts)
    old = solve_static(DESIGN, load, opts, q0=np.zeros((FR.n_frames, 2)))
    assert new.converged and old.converged and new.details["planar"] is planar
    assert [s["step"] for s in new.details["steps"]] == ["with contact and friction from the tendon start"]
    assert old.details["steps"][0]["step"] == "without contact forces"
    assert new.iterations <= 6 and new.iterations < old.iterations
    assert np.max(np.abs(np.asarray(new.disk_positions_m) - np.asarray(old.disk_positions_m))) <= 1e-11


def test_paper_contact_with_friction_keeps_the_papers_two_steps():
    """Fixed friction iterations make the paper model's answer depend on the path (Table 2)."""
    from vp_model.friction_law import Friction

    opts = VPOptions(contact="paper", lumping=LUMP, contact_method="direct", friction=Friction(mu=0.22))
    r = solve_static(DESIGN, LoadCase(tensions_n={"1-1": 30.0}, gravity_m_s2=9.81), opts)
    assert [s["step"] for s in r.details["steps"]][:2] == ["without contact forces", "with contact and friction"]
