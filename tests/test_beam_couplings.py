"""Beam model of the prototype: rod couplings, exact constraints, mass models, disk inertia sources."""

from __future__ import annotations

import numpy as np
import pytest

from fea_reference.beam import ROD_COUPLINGS, BeamOptions, build_beam_model, solve_modes, solve_static
from fea_reference.beam_constraints import rigid_offset_rows
from vp_model.design import disk_rigid_bodies, prototype
from vp_model.loadcase import LoadCase

#: Sliding and smeared rods on f1 (measured 0.18 % apart: the smeared section moves the rods'
#: mass onto the core's line); their static sags are the same stepped cantilever (round-off).
SLIDING_VS_SMEARED_F1_REL = 5e-3
SLIDING_VS_SMEARED_SAG_REL = 1e-9
#: Constraint residuals: round-off of one product T q.
CONSTRAINT_ABS = 1e-13

PROTO = prototype()


@pytest.fixture(scope="module")
def f1_by_coupling():
    return {c: solve_modes(PROTO, None, 2, BeamOptions(rods=c)).frequencies_hz[0] for c in ROD_COUPLINGS}


@pytest.fixture(scope="module")
def sag_by_coupling():
    return {c: -solve_static(PROTO, LoadCase(), BeamOptions(rods=c)).tip_position_m[0] for c in ROD_COUPLINGS}


def test_fundamental_frequency_orders_by_coupling(f1_by_coupling):
    f = f1_by_coupling
    assert f["free"] < f["smeared"] < f["bonded"]
    assert f["free"] < f["sliding"] < f["bonded"]
    assert abs(f["sliding"] - f["smeared"]) / f["smeared"] < SLIDING_VS_SMEARED_F1_REL
    # composite action of bonded rods is far stiffer (parallel-axis term), free far softer
    assert f["bonded"] > 3 * f["sliding"]
    assert f["free"] < 0.75 * f["sliding"]


def test_static_sag_orders_by_coupling(sag_by_coupling):
    s = sag_by_coupling
    assert all(v > 0 for v in s.values())  # gravity along -x pulls the tip down
    assert s["free"] > s["sliding"] > s["bonded"]
    assert s["free"] > s["smeared"] > s["bonded"]
    assert abs(s["sliding"] - s["smeared"]) / s["smeared"] < SLIDING_VS_SMEARED_SAG_REL  # measured 1.6e-12
    from conftest import cantilever_sag_m

    assert s["sliding"] == pytest.approx(cantilever_sag_m(PROTO), rel=1e-9)  # measured 1.4e-12


def test_static_result_shape_and_symmetry():
    res = solve_static(PROTO)
    pos = res.disk_positions_m
    assert pos.shape == (8, 3)
    np.testing.assert_allclose(pos[:, 2], PROTO.disk_arc_lengths_m, atol=1e-12)  # linear: no shortening
    assert np.all(np.diff(-pos[:, 0]) > 0)  # sag grows towards the tip
    assert np.abs(pos[:, 1]).max() < 1e-9 * np.abs(pos[:, 0]).max()  # gravity in -x only bends in x
    assert res.dofs == build_beam_model(PROTO).dofs
    assert res.details["rods"] == "sliding" and res.details["mass_model"] == "consistent"
    assert res.converged and res.residual < 1e-8


def _rod_ties(model, rod, disk_index, offset, q):
    """Deviation of the rod node at disk ``disk_index`` (1-based) from the disk's rigid motion."""
    ne = model.options.elements_per_spacing
    u = model.T @ q
    rn = model.rod_nodes[rod.name][ne * disk_index]
    dn = model.disk_nodes[disk_index - 1]
    rigid = rigid_offset_rows(offset) @ u[6 * dn : 6 * dn + 6]
    return u[6 * rn : 6 * rn + 6] - rigid


@pytest.mark.parametrize("coupling", ["sliding", "bonded", "free"])
def test_rod_couplings_are_exact_rigid_offset_constraints(coupling):
    model = build_beam_model(PROTO, BeamOptions(rods=coupling, elements_per_spacing=2))
    rng = np.random.default_rng(4)
    q = rng.standard_normal(model.dofs)
    u = model.T @ q
    tied = {"sliding": [0, 1, 3, 4], "bonded": [0, 1, 2, 3, 4, 5], "free": []}[coupling]
    base_fixed = {"sliding": [0, 1, 3, 4], "bonded": [0, 1, 2, 3, 4, 5], "free": [0, 1]}[coupling]
    assert np.all(u[:6] == 0.0)  # the clamp
    for rod in PROTO.rods:
        offset = np.array(rod.hole_local_m)
        b = model.rod_nodes[rod.name][0]
        base = u[6 * b : 6 * b + 6]
        assert np.all(base[base_fixed] == 0.0)
        free_at_base = [c for c in range(6) if c not in base_fixed]
        assert np.all(np.abs(base[free_at_base]) > 0)
        for i in range(1, rod.termination_disk):
            dev = _rod_ties(model, rod, i, offset, q)
            assert np.abs(dev[tied]).max(initial=0.0) < CONSTRAINT_ABS
            untied = [c for c in range(6) if c not in tied]
            assert np.all(np.abs(dev[untied]) > 1e-6)  # genuinely free there
        dev = _rod_ties(model, rod, rod.termination_disk, offset, q)
        assert np.abs(dev).max() < CONSTRAINT_ABS  # glued at its terminating disk


def test_rods_end_at_their_terminating_disk():
    model = build_beam_model(PROTO, BeamOptions(elements_per_spacing=3))
    for rod in PROTO.rods:
        nodes = model.rod_nodes[rod.name]
        assert model.nodes_m[nodes[-1], 2] == pytest.approx(PROTO.disk_arc_lengths_m[rod.termination_disk - 1])
        np.testing.assert_allclose(model.nodes_m[nodes, :2], np.tile(rod.hole_local_m[:2], (nodes.size, 1)))
    assert {r.termination_disk for r in PROTO.rods} == {4, 8}


def test_total_mass_is_counted_once_in_every_coupling():
    disk_mass, _ = disk_rigid_bodies(PROTO)
    s = PROTO.disk_arc_lengths_m
    core = PROTO.segments[0].core.line_density_kg_m * PROTO.length_m
    rods = sum(r.wire.line_density_kg_m * s[r.termination_disk - 1] for r in PROTO.rods)
    expected = core + rods + disk_mass.sum()
    for c in ROD_COUPLINGS:
        for m in ("consistent", "lumped"):
            model = build_beam_model(PROTO, BeamOptions(rods=c, mass=m))
            assert model.total_mass_kg == pytest.approx(expected, rel=1e-12), (c, m)


def test_smeared_model_has_core_dofs_only():
    ne = 3
    res = solve_modes(PROTO, None, 2, BeamOptions(rods="smeared", elements_per_spacing=ne))
    assert res.dofs == 6 * (8 * ne + 1) - 6
    assert res.details["rods"] == "smeared"


def test_lumped_and_consistent_mass_converge_to_the_same_frequencies():
    ns = np.array([1, 2, 4, 8])
    gaps = []
    for n in ns:
        fc = solve_modes(PROTO, None, 6, BeamOptions(elements_per_spacing=int(n), mass="consistent")).frequencies_hz
        fl = solve_modes(PROTO, None, 6, BeamOptions(elements_per_spacing=int(n), mass="lumped")).frequencies_hz
        gaps.append(np.abs(fl - fc) / fc)
    gaps = np.array(gaps)
    assert np.all(np.diff(gaps, axis=0) < 0)  # the gap closes at every refinement, every mode
    for mode in range(6):
        order = np.polyfit(np.log(1.0 / ns), np.log(gaps[:, mode]), 1)[0]
        assert order > 1.5, f"mode {mode + 1}: gap closes with order {order:.2f}"
    assert gaps[-1].max() < 1e-3


def test_table1_disk_inertia_replaces_the_radial_inertia():
    geo = build_beam_model(PROTO, BeamOptions(disk_inertia="geometry"))
    tab = build_beam_model(PROTO, BeamOptions(disk_inertia="table1"))
    _, inertia = disk_rigid_bodies(PROTO)
    published = np.array([PROTO.segments[s].published_radial_inertia_kg_m2 for s in PROTO.disk_segment])
    dM = (tab.M - geo.M).diagonal()
    for i, node in enumerate(geo.disk_nodes):
        np.testing.assert_allclose(dM[6 * node + 3 : 6 * node + 5], published[i] - inertia[i, :2], rtol=1e-12)
        assert dM[6 * node + 5] == 0.0  # I_zz stays geometric
    assert np.count_nonzero(dM) == 2 * PROTO.n_disks
    f_geo = solve_modes(PROTO, None, 2, BeamOptions(disk_inertia="geometry")).frequencies_hz[0]
    f_tab = solve_modes(PROTO, None, 2, BeamOptions(disk_inertia="table1")).frequencies_hz[0]
    assert f_tab < 0.97 * f_geo  # ~30x the rotary inertia lowers f1 measurably


def test_prototype_modes_are_classified_and_normalised():
    res = solve_modes(PROTO, None, 6)
    assert res.labels[:4] == ("bending-x", "bending-y", "bending-x", "bending-y")
    assert "torsion" in res.labels
    assert np.all(np.diff(res.frequencies_hz) >= 0)
    shapes = res.mode_shapes
    assert shapes.shape == (6, 8, 3)
    np.testing.assert_allclose(np.linalg.norm(shapes, axis=2).max(axis=1), 1.0, rtol=1e-12)
    # first bending-x mode: tip moves most, along x
    assert np.argmax(np.abs(shapes[0, :, 0])) == 7
    assert np.abs(shapes[0, :, 1]).max() < 1e-6


def test_timoshenko_changes_the_prototype_frequencies_negligibly():
    fe = solve_modes(PROTO, None, 6, BeamOptions(beam="euler")).frequencies_hz
    ft = solve_modes(PROTO, None, 6, BeamOptions(beam="timoshenko")).frequencies_hz
    rel = (fe - ft) / fe
    assert np.all(rel >= -1e-12)  # shear flexibility can only lower frequencies
    assert rel[0] < 1e-4


def test_tension_loads_are_refused_with_the_rod_named():
    with pytest.raises(ValueError, match=r"gravity only.*VP-only.*1-1=10 N"):
        solve_static(PROTO, LoadCase(tensions_n={"1-1": 10.0}))
    with pytest.raises(ValueError, match="2-2"):
        solve_modes(PROTO, LoadCase(tensions_n={"2-2": 5.0}), 2)
    # a zero tension is no load and is accepted
    assert solve_static(PROTO, LoadCase(tensions_n={"1-1": 0.0})).converged


def test_gravity_off_gives_the_straight_robot():
    res = solve_static(PROTO, LoadCase(gravity_m_s2=0.0))
    np.testing.assert_array_equal(res.disk_positions_m[:, :2], 0.0)
    np.testing.assert_allclose(res.disk_positions_m[:, 2], PROTO.disk_arc_lengths_m)


def test_contract_order_and_the_deprecated_order_agree():
    """solve_modes(design, load, n_modes, options); the old (design, n_modes, options) still works."""
    import inspect

    assert list(inspect.signature(solve_modes).parameters)[:4] == ["design", "load", "n_modes", "options"]
    o = BeamOptions(rods="smeared")
    new = solve_modes(PROTO, LoadCase(), 4, o)
    old = solve_modes(PROTO, 4, o)
    assert new.frequencies_hz == pytest.approx(old.frequencies_hz, rel=1e-8)
    assert new.labels == old.labels
    with pytest.raises(TypeError, match="multiple values"):
        solve_modes(PROTO, 4, o, options=o)


def test_a_bending_pair_cut_by_n_modes_is_still_aligned():
    """Mode 6 of the smeared model is half of a repeated pair; it must still be a clean bending mode."""
    res = solve_modes(PROTO, None, 6, BeamOptions(rods="smeared", mass="lumped"))
    assert "mixed" not in res.labels
    assert res.frequencies_hz.size == 6 and res.mode_shapes.shape == (6, 8, 3)
