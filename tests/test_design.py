"""The robot design: prototype values, TOML round trip, validation errors, lumped bodies."""

import dataclasses
import math

import numpy as np
import pytest

from vp_model.design import Disk, Material, RobotDesign, Wire, bare_wire, disk_rigid_bodies, prototype
from vp_model.design_io import load_design, save_design
from vp_model.lumping import Lumping, build_frames


def test_prototype_matches_table1_and_eq52():
    d = prototype()
    seg = d.segments[0]
    assert math.isclose(seg.core.second_moment_m4, 5.743e-14, rel_tol=1e-3)  # Table 1 J_xx
    assert seg.core.material.youngs_modulus_pa == 2.1e11
    assert d.n_disks == 8 and math.isclose(d.length_m, 0.24)
    angles = {r.name: math.degrees(r.angle_rad) for r in d.rods}
    # Eq. (52): alpha = 2 pi (i-1)/(3N) + 2 pi (j-1)/3 with N = 2
    assert angles == pytest.approx({"1-1": 0, "1-2": 120, "1-3": 240, "2-1": 60, "2-2": 180, "2-3": 300})
    assert {r.termination_disk for r in d.rods if r.segment == 1} == {4}
    assert {r.termination_disk for r in d.rods if r.segment == 2} == {8}


def test_geometric_disk_masses_match_table1_within_one_percent():
    # Table 1's masses are the geometry with the paper's wire lumping (one spacing per disk)
    f = build_frames(prototype(), 1, Lumping(mass="geometry", wire="paper"))
    assert f.mass_kg[0] == pytest.approx(2.869e-3, rel=0.01)
    assert f.mass_kg[7] == pytest.approx(2.269e-3, rel=0.01)
    ft = build_frames(prototype(), 1, Lumping.paper())
    assert np.allclose(ft.mass_kg, [2.869e-3] * 4 + [2.269e-3] * 4)
    assert ft.sources["segment 1"]["mass"] == "table1"


def test_inertia_choices_are_visible_and_differ():
    g = build_frames(prototype(), 1, Lumping(inertia="geometry"))
    t = build_frames(prototype(), 1, Lumping(inertia="table1"))
    assert t.inertia_kg_m2[0, 0] == 7.690e-6 and t.inertia_kg_m2[7, 0] == 3.894e-6
    # the printed value is ~30x the geometric one (docs/READING-NOTES.md)
    assert 10 < t.inertia_kg_m2[0, 0] / g.inertia_kg_m2[0, 0] < 50
    assert g.describe()["lumping"]["inertia"] == "geometry"


def test_tributary_mass_conserves_wire_and_disks():
    d = prototype()
    f = build_frames(d, 4, Lumping(wire="tributary", mass="geometry"))
    body, _ = disk_rigid_bodies(d)
    seg = d.segments[0]
    lam = seg.core.line_density_kg_m
    wire = lam * 0.24 + 3 * lam * 0.12 + 3 * lam * 0.24  # core, rods 1-x, rods 2-x
    half_first = (lam * 7) * 0.03 / 4 / 2  # half of the first sub-arc sits on the clamp
    assert f.mass_kg.sum() == pytest.approx(body.sum() + wire - half_first, rel=1e-12)


def test_toml_round_trip(tmp_path):
    for d in (prototype(), bare_wire(0.2, 1e-3, 5)):
        p = save_design(d, tmp_path / "robot.toml")
        assert load_design(p) == d


def test_custom_three_segment_design():
    d = prototype()
    segs = d.segments + (dataclasses.replace(d.segments[1], n_disks=2),)
    d3 = RobotDesign(segments=segs)
    assert len(d3.rods) == 9 and d3.n_disks == 10
    assert math.degrees(d3.rods[3].angle_rad) == pytest.approx(40.0)  # 2 pi / (3 * 3)


def _seg(**kw):
    base = prototype().segments[0]
    return dataclasses.replace(base, **kw)


@pytest.mark.parametrize(
    "make, field",
    [
        (lambda: _seg(disk_spacing_m=-0.03), "disk_spacing_m"),
        (lambda: _seg(n_disks=0), "n_disks"),
        (lambda: _seg(hole_radius_m=0.016), "hole_radius_m"),
        (lambda: _seg(hole_radius_m=0.0005), "hole_radius_m"),
        (lambda: _seg(hole_angles_rad=(0.0, 1.0)), "hole_angles_rad"),
        (lambda: RobotDesign(segments=()), "segments"),
        (lambda: RobotDesign(segments=(_seg(rod_termination_disk=9),)), "rod_termination_disk"),
        (lambda: Material("x", -1.0, 1000.0, 0.3), "youngs_modulus_pa"),
        (lambda: Material("x", 1e9, 1000.0, 0.6), "poisson_ratio"),
        (lambda: Wire(0.0, prototype().segments[0].core.material), "diameter_m"),
        (lambda: Disk(0.03, -0.002, prototype().segments[0].disk.material), "thickness_m"),
        (lambda: RobotDesign(segments=(_seg(hole_angles_rad=(0.0, 0.01, 2.0)),)), "overlap"),
    ],
)
def test_bad_designs_name_the_field(make, field):
    with pytest.raises(ValueError, match=field):
        make()


def test_bad_toml_names_the_key(tmp_path):
    p = tmp_path / "bad.toml"
    save_design(prototype(), p)
    p.write_text(p.read_text().replace("n_disks = 4", "n_disk = 4", 1))
    with pytest.raises(ValueError, match="n_disk"):
        load_design(p)


def _disk(**kw):
    return dataclasses.replace(prototype().segments[0].disk, **kw)


@pytest.mark.parametrize(
    "make, field, words",
    [
        (lambda: _seg(disk=_disk(diameter_m=1.0e-3)), "diameter_m", "core diameter"),  # negative disk mass
        (lambda: _seg(disk=_disk(thickness_m=0.03)), "thickness_m", "spacing"),
        (lambda: Material("x", 1e9, True, 0.3), "density_kg_m3", "True"),  # a boolean is not 1 kg/m^3
        (lambda: Material("x", "1e9", 1000.0, 0.3), "youngs_modulus_pa", "1e9"),
        (lambda: Material("x", 1e9, 1000.0, False), "poisson_ratio", "False"),
        (lambda: _seg(n_disks=True), "n_disks", "True"),
        (lambda: _seg(disk=None), "n_rods", "need disks"),
        # two holes at the same angle, 1 mm apart radially (rod-1 hole radius 12.5 mm, rod-2 at 13.5 mm)
        (
            lambda: RobotDesign(
                segments=(
                    prototype().segments[0],
                    dataclasses.replace(prototype().segments[1], hole_radius_m=0.0135, hole_angles_rad=(0.0, 2.0, 4.0)),
                )
            ),
            "hole_radius_m",
            "overlap",
        ),
        # segment-2 rods on a larger circle than segment-1's disks can hold
        (
            lambda: RobotDesign(
                segments=(
                    prototype().segments[0],
                    dataclasses.replace(prototype().segments[1], hole_radius_m=0.0145, disk=_disk(diameter_m=0.034)),
                )
            ),
            "hole_radius_m",
            "cannot pass disk 1",
        ),
    ],
)
def test_designs_that_cannot_be_built_are_refused(make, field, words):
    from vp_model.results import InputError

    with pytest.raises(InputError, match=words) as exc:
        make()
    assert exc.value.field == field


def test_unusual_but_valid_designs_keep_working():
    from vp_model import LoadCase, solve_static

    p = prototype()
    one = RobotDesign(segments=(dataclasses.replace(p.segments[0], n_disks=1),))
    thirty = p.with_segments(n_disks=15)
    three = RobotDesign(segments=p.segments + (dataclasses.replace(p.segments[1], n_disks=2),))
    for d, n in ((one, 1), (thirty, 30), (three, 10)):
        assert d.n_disks == n
        r = solve_static(d, LoadCase(tensions_n={"1-1": 5.0}, gravity_m_s2=0.0), contact="paper")
        assert r.converged and r.tip_position_m[0] > 0


def test_boolean_in_toml_is_refused(tmp_path):
    p = tmp_path / "b.toml"
    save_design(prototype(), p)
    text = p.read_text()
    import re

    p.write_text(re.sub(r"density_kg_m3 = [0-9.e+-]+", "density_kg_m3 = true", text, count=1))
    with pytest.raises(ValueError, match="density_kg_m3"):
        load_design(p)
