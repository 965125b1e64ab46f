"""The monolithic run's recorded rods as the energies' starts (:mod:`vp_model.coupled.joint_path`).

The energies re-solve the rods at every output sample and step point to the rods' own 1e-9
tolerance; a recorded step point is only their start.  So the energies must not change beyond
that tolerance's effect (measured 1e-13 J on the 2.56 s run), while the chord iterations at the
step points drop (measured 10267 -> 5709 on the 2.56 s rod 1-1 10 N run).
"""

from __future__ import annotations

import numpy as np
import pytest

import vp_model.backend
from vp_model import LoadCase, VPOptions, prototype, simulate
from vp_model.coupled import joint_path
from vp_model.coupled.joint_path import JointPath
from vp_model.dynamics import energy

LOAD = LoadCase(tensions_n={"1-1": 10.0}, gravity_m_s2=9.81)


def test_start_is_the_recorded_step_point_and_nothing_between():
    p = JointPath(0.0, np.zeros(3))
    p.record(0.5, np.ones(3))
    p.record(0.5, 2 * np.ones(3))  # not after the last: ignored
    p.record(1.0, 3 * np.ones(3))
    assert len(p) == 3
    assert np.array_equal(p.start(0.5), np.ones(3))
    assert np.array_equal(p.start(1.0), 3 * np.ones(3))
    assert p.start(0.25) is None and p.start(1.5) is None and JointPath().start(0.0) is None
    got = p.start(0.0)
    got[:] = 7.0  # a copy: the record is unchanged
    assert np.array_equal(p.start(0.0), np.zeros(3))


@pytest.mark.skipif(not vp_model.backend.numba_importable()[0], reason="numba unavailable")
def test_energies_from_recorded_starts_equal_the_predictor_starts(monkeypatch):
    o = VPOptions(contact="coupled", holes="tied", backend="numba")
    counts = []
    terms = energy._coupled_terms

    def counted(system, x, xd, T, t=None):
        before = system.rods.stats.get("chord_iterations", 0)
        out = terms(system, x, xd, T, t)
        counts.append(system.rods.stats.get("chord_iterations", 0) - before)
        return out

    monkeypatch.setattr(energy, "_coupled_terms", counted)
    run = lambda: simulate(prototype(), LOAD, 0.1, options=o, method="newmark")  # noqa: E731
    with_path = run()
    n_path = list(counts)
    counts.clear()
    monkeypatch.setattr(joint_path.JointPath, "start", lambda self, t: None)
    without = run()
    assert with_path.details["integrator"]["coupled_step"] == "monolithic"
    for k in ("kinetic_j", "elastic_j", "gravity_j"):
        a, b = getattr(with_path, k), getattr(without, k)
        assert np.nanmax(np.abs(a - b)) <= 1e-9 * np.nanmax(np.abs(b))
    # the refined run starts from the rods the energies left (solved to 1e-9 from other starts)
    assert np.max(np.abs(with_path.disk_positions_m - without.disk_positions_m)) <= 1e-10
    # the step-point grid (the energy control's second evaluation) starts at the recorded rods
    assert len(n_path) == len(counts) and len(n_path) >= 2
    assert n_path[1] < 0.8 * counts[1]
