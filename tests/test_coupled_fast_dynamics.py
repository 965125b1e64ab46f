"""The coupled dynamics' compiled stages against their numpy twins (round-off):

* :func:`vp_model.kernels.coupled_core.core_terms` (the core's own M_wgt and V_wgt, real and
  complex-step lanes) against the numpy planar terms with zero tensions less the paper's
  lumped rod stiffness (:meth:`CoupledDynamics.lumped_rods_removed`);
* :func:`vp_model.kernels.coupled_chord.chord_planar` against the numpy chord loop of
  :class:`~vp_model.coupled.condensed_rods.CondensedRods` (same iterates);
* a short coupled Newmark run (tied / free, with friction) against the previous path
  (:func:`vp_model.coupled.statics.fast_planar` off).
"""

from __future__ import annotations

import numpy as np
import pytest

import vp_model.backend
from vp_model import LoadCase, VPOptions, prototype, simulate
from vp_model.coupled.statics import coupled_system, fast_planar
from vp_model.friction_law import Friction

pytestmark = pytest.mark.skipif(not vp_model.backend.numba_importable()[0], reason="numba unavailable")

DESIGN = prototype()
LOAD = LoadCase(tensions_n={"1-1": 10.0})


def _dynamics(holes="free", mu=0.0):
    from vp_model.coupled.dynamics import coupled_dynamics
    from vp_model.model import cached_model

    o = VPOptions(contact="coupled", holes=holes, backend="numba", friction=Friction(mu=mu))
    model = cached_model(DESIGN, o.subsegments, o.lumping)
    g = np.array([-2.0, 0.0, -9.81])
    return coupled_dynamics(DESIGN, o, model, np.zeros(model.frames.n_rods), g, True)


def test_core_terms_match_numpy_planar_terms():
    sysd = _dynamics()
    assert sysd.core_only
    rng = np.random.default_rng(3)
    S = sysd.S
    b, bd = rng.normal(size=S) * 3, rng.normal(size=S) * 20
    M, V = sysd.core_kernel.terms(b, bd)
    M0, V0 = sysd.pd.terms(b, bd, np.zeros(sysd.frames.n_rods))
    V0 = V0 + sysd.lumped_rods_removed(b)
    assert np.max(np.abs(M - M0)) <= 1e-12 * np.max(np.abs(M0))
    assert np.max(np.abs(V - V0)) <= 1e-11 * np.max(np.abs(V0))
    # complex-step lanes, batched: the same as one lane at a time
    lanes = b[None, :] + 1j * 1e-20 * np.eye(S)
    Ml, Vl = sysd.core_kernel.terms(lanes, np.broadcast_to(bd, lanes.shape))
    Ml0, Vl0 = sysd.pd.terms(lanes, np.broadcast_to(bd, lanes.shape).astype(complex), np.zeros(sysd.frames.n_rods))
    Vl0 = Vl0 + sysd.lumped_rods_removed(lanes)
    assert np.max(np.abs(Vl.real - Vl0.real)) <= 1e-11 * np.max(np.abs(V0))
    dV, dV0 = Vl.imag / 1e-20, Vl0.imag / 1e-20  # the core stiffness and inertia derivatives
    assert np.max(np.abs(dV - dV0)) <= 1e-10 * np.max(np.abs(dV0))


@pytest.mark.parametrize("holes", ["tied", "free"])
@pytest.mark.parametrize("friction", [False, True])
def test_chord_matches_numpy_loop(holes, friction):
    from vp_model.kernels.coupled_fast import fast_for

    s = coupled_system(DESIGN, VPOptions(contact="coupled", holes=holes, backend="numba"), True)
    k = fast_for(s)
    rng = np.random.default_rng(7)
    from vp_model.coupled.statics import initial_guess, tendon_start

    T_rods = np.zeros(len(DESIGN.rod_names))
    T_rods[0] = 10.0
    T = s.backbone_tensions(T_rods)
    g0 = np.zeros(3)
    x0 = initial_guess(s, tendon_start(s.frames, T_rods, True), T, g0)
    x, ok, *_ = k.newton(x0, T, g0, tol=1e-10, max_iterations=30)
    assert ok
    _, J = k.residual_and_jacobian(x, T, g0)
    Kinv = np.linalg.inv(s.rod_blocks(J))
    phi = rng.normal(size=(s.R, s.e_max)) * 0.1 if friction else None
    xs = x.copy()
    xs[: s.n_core] += rng.normal(size=s.n_core) * 0.05  # the core moved: rods out of equilibrium
    rod_row = np.ones(s.n, dtype=bool)
    rod_row[s.core_rows] = False
    xc, rc, okc, its = k.chord(xs, T, Kinv, rod_row, 1e-9, 0.99, 4, phi)
    # the numpy twin: the same four iterations on the numpy residual
    blk, pad = s.blk, s.blk_pad
    xn = xs.copy()
    for _ in range(its):
        r = np.real(s.residual(xn[None, :], T, g0, phi)[0])
        dy = -(Kinv @ np.where(pad, 0.0, r[blk])[..., None])[..., 0]
        xn[blk[~pad]] += dy[~pad]
    rn = np.real(s.residual(xn[None, :], T, g0, phi)[0])
    assert its >= 1
    assert np.max(np.abs(xc - xn)) <= 1e-10 * np.max(np.abs(xn))
    if not okc and its == 4:  # stopped by the cap: rc is the residual before the last step
        return
    assert np.max(np.abs(rc - rn)) <= 1e-9 * max(np.max(np.abs(rn)), 1.0)


@pytest.mark.parametrize("holes,mu,t_end", [("tied", 0.0, 0.02), ("free", 0.22, 0.005)])
def test_short_run_matches_previous_path(holes, mu, t_end):
    """Free holes with friction over 5 ms (s): 89 steps, 7 of them halved (20 ms: 149 steps, the
    halvings of the start dominate); measured 1.5e-14 m apart (20 ms: 1.9e-13 m)."""
    o = VPOptions(contact="coupled", holes=holes, backend="numba", friction=Friction(mu=mu))
    from vp_model.coupled.newmark import monolithic

    out = []
    monolithic(False)  # the nested paths (the monolithic step: tests/test_coupled_monolithic.py)
    try:
        for on in (False, True):
            fast_planar(on)
            out.append(simulate(DESIGN, LOAD, t_end, options=o, method="newmark", energy=False))
    finally:
        fast_planar(True)
        monolithic(True)
    a, b = out
    assert a.steps == b.steps
    assert np.max(np.abs(a.disk_positions_m - b.disk_positions_m)) <= 1e-10
