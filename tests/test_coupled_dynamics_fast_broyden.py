"""The condensed rods' Broyden chord (:func:`vp_model.kernels.coupled_chord.chord_broyden`):

* :func:`~vp_model.kernels.coupled_chord.broyden_update` satisfies the secant condition
  H_new (r_new - r_old) = s and returns H_new r_new / (H r_new);
* the compiled loop against its numpy twin (:meth:`CondensedRods._chord` on the numpy
  residual): the same iterates and updated blocks;
* a short coupled Newmark run with the Broyden chord against the fixed blocks (the previous
  path, ``broyden_chord(False)``): the same steps, disk positions within 1e-9 m.
"""

from __future__ import annotations

import numpy as np
import pytest

import vp_model.backend
from vp_model import LoadCase, VPOptions, prototype, simulate
from vp_model.coupled.condensed_rods import CondensedRods, broyden_chord
from vp_model.coupled.statics import coupled_system, initial_guess, tendon_start
from vp_model.friction_law import Friction

pytestmark = pytest.mark.skipif(not vp_model.backend.numba_importable()[0], reason="numba unavailable")

DESIGN = prototype()
LOAD = LoadCase(tensions_n={"1-1": 10.0})


def test_broyden_update_secant_condition():
    from vp_model.kernels.coupled_chord import broyden_update

    rng = np.random.default_rng(1)
    nb = 7
    H = rng.normal(size=(nb, nb)) + 5 * np.eye(nb)
    r_old, r_new = rng.normal(size=nb), rng.normal(size=nb) * 0.3
    s = -H @ r_old
    H1 = H.copy()
    f = broyden_update(H1, s, H @ r_new, r_new)
    assert np.allclose(H1 @ (r_new - r_old), s, rtol=0, atol=1e-12 * np.max(np.abs(s)))
    assert np.allclose(H1 @ r_new, f * (H @ r_new), rtol=0, atol=1e-12 * np.max(np.abs(H @ r_new)))
    # a rank-one change only: H1 - H has one nonzero singular value
    sv = np.linalg.svd(H1 - H, compute_uv=False)
    assert sv[1] <= 1e-12 * sv[0]


@pytest.mark.parametrize("holes", ["tied", "free"])
def test_compiled_broyden_chord_matches_numpy_twin(holes):
    s = coupled_system(DESIGN, VPOptions(contact="coupled", holes=holes, backend="numba"), True)
    rods = CondensedRods(s)
    rods.broyden = True
    T_rods = np.zeros(len(DESIGN.rod_names))
    T_rods[0] = 10.0
    T = s.backbone_tensions(T_rods)
    g0 = np.zeros(3)
    k = rods._fast
    x, ok, *_ = k.newton(
        initial_guess(s, tendon_start(s.frames, T_rods, True), T, g0), T, g0, tol=1e-10, max_iterations=30
    )
    assert ok
    _, J = k.residual_and_jacobian(x, T, g0)
    rods._set_blocks(J, x[: s.n_core].copy(), None, x)
    Kb0 = rods._Kb.copy()
    xs = x.copy()
    xs[: s.n_core] += np.random.default_rng(7).normal(size=s.n_core) * 0.05  # the core moved
    rods._rod_row = np.zeros(s.n, dtype=bool)
    rods._rod_row[rods.rows] = True
    # two steps, one Broyden update: from the first, large step (later updates, from steps near the
    # round-off floor of the residual, carry its noise: 1e-7 of a block measured between the twins)
    xc, rc, okc, its = rods._chord_broyden(xs, T, 2, None)
    Kc = rods._Kb.copy()
    assert its == 2 and not okc
    # the numpy twin: the numpy path's loop from the same blocks, capped at the same count
    rods._fast, rods._Kb = None, Kb0.copy()
    keep = s.__dict__.get("_kernel", False)
    s._kernel = None  # (the system is the statics' cached one: its kernel is put back)
    try:
        xn, rn, okn = CondensedRods._chord(rods, xs, None, T, max_iterations=its)
    finally:
        s._kernel = keep
    assert np.max(np.abs(xc - xn)) <= 1e-9 * np.max(np.abs(xn))
    dK = np.max(np.abs(Kc - rods._Kb), axis=(1, 2)) / np.max(np.abs(Kc), axis=(1, 2))
    moved = np.max(np.abs(Kc - Kb0), axis=(1, 2)) / np.max(np.abs(Kc), axis=(1, 2))
    assert np.min(moved) > 1e-6  # every block updated
    assert np.max(dK) <= 1e-9


@pytest.mark.parametrize("holes,mu", [("tied", 0.0), ("free", 0.22)])
def test_short_run_matches_fixed_blocks(holes, mu):
    o = VPOptions(contact="coupled", holes=holes, backend="numba", friction=Friction(mu=mu))
    out = []
    try:
        for on in (False, True):
            broyden_chord(on)
            out.append(simulate(DESIGN, LOAD, 0.03, options=o, method="newmark", energy=False))
    finally:
        broyden_chord(True)
    a, b = out
    assert a.steps == b.steps
    assert np.max(np.abs(a.disk_positions_m - b.disk_positions_m)) <= 1e-9
