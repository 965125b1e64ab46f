"""Bad inputs to the beam model give clear ValueErrors that name the parameter."""

from __future__ import annotations

import dataclasses

import pytest

from fea_reference.beam import BeamOptions, build_beam_model, solve_modes
from fea_reference.beam_constraints import ConstraintSet
from fea_reference.beam_elements import assemble_line, circular_section
from vp_model.design import STEEL_A228, Material, bare_wire, prototype


@pytest.mark.parametrize("coupling", ["glued", "", "Sliding", None])
def test_unknown_rod_coupling(coupling):
    with pytest.raises(ValueError, match=r"BeamOptions\.rods.*sliding, bonded, free, smeared"):
        BeamOptions(rods=coupling)


@pytest.mark.parametrize("n", [0, -2, 2.5, True])
def test_elements_per_spacing_must_be_a_positive_integer(n):
    with pytest.raises(ValueError, match=r"elements_per_spacing must be an integer >= 1"):
        BeamOptions(elements_per_spacing=n)


@pytest.mark.parametrize(
    "field, value", [("mass", "diagonal"), ("beam", "reissner"), ("disk_inertia", "cad"), ("shear_coefficient", 0.0)]
)
def test_other_options_are_checked(field, value):
    with pytest.raises(ValueError, match=rf"BeamOptions\.{field}"):
        BeamOptions(**{field: value})


def test_skfem_backend_is_euler_only():
    with pytest.raises(ValueError, match="backend"):
        BeamOptions(beam="timoshenko", backend="skfem")


@pytest.mark.parametrize("name", ["youngs_modulus_pa", "shear_modulus_pa", "density_kg_m3", "diameter_m"])
@pytest.mark.parametrize("value", [0.0, -1.0, float("nan")])
def test_non_positive_section_properties(name, value):
    kw = dict(youngs_modulus_pa=2.1e11, shear_modulus_pa=8e10, density_kg_m3=7850.0, diameter_m=1e-3)
    kw[name] = value
    with pytest.raises(ValueError, match=name):
        circular_section(**kw)


@pytest.mark.parametrize(
    "name",
    [
        "axial_stiffness_n",
        "bending_stiffness_n_m2",
        "torsional_stiffness_n_m2",
        "shear_stiffness_n",
        "line_density_kg_m",
    ],
)
def test_frame_section_resultants_must_be_positive(name):
    good = circular_section(2.1e11, 8e10, 7850.0, 1e-3)
    with pytest.raises(ValueError, match=rf"FrameSection\.{name} must be > 0"):
        dataclasses.replace(good, **{name: 0.0})


def test_non_positive_modulus_in_the_design_is_refused():
    with pytest.raises(ValueError, match="youngs_modulus_pa"):
        bare_wire(material=dataclasses.replace(STEEL_A228, youngs_modulus_pa=-2.1e11))
    with pytest.raises(ValueError, match="youngs_modulus_pa"):
        Material(name="x", youngs_modulus_pa=0.0, density_kg_m3=1.0, poisson_ratio=0.3)


def test_zero_length_elements_are_refused():
    sec = circular_section(2.1e11, 8e10, 7850.0, 1e-3)
    with pytest.raises(ValueError, match="strictly increasing"):
        assemble_line([0.0, 0.1, 0.1], [sec, sec])
    with pytest.raises(ValueError, match="at least 2 nodes"):
        assemble_line([0.0], [])
    with pytest.raises(ValueError, match="one FrameSection per element"):
        assemble_line([0.0, 0.1, 0.2], [sec])


def test_table1_inertia_needs_published_values():
    design = prototype().with_segments(published_radial_inertia_kg_m2=None)
    with pytest.raises(ValueError, match="published_radial_inertia_kg_m2"):
        build_beam_model(design, BeamOptions(disk_inertia="table1"))


def test_too_many_modes_for_the_model():
    with pytest.raises(ValueError, match="n_modes"):
        solve_modes(bare_wire(stations=1), n_modes=10, options=BeamOptions(elements_per_spacing=1))


def test_constraint_set_refuses_double_constraints():
    cs = ConstraintSet(12)
    cs.fix([0])
    with pytest.raises(ValueError, match="already constrained"):
        cs.tie(0, {6: 1.0})
    cs.tie(7, {1: 1.0})
    with pytest.raises(ValueError, match="already a slave"):
        cs.fix([7])
    cs.tie(8, {7: 1.0})  # chained: 7 is itself a slave
    with pytest.raises(ValueError, match="chained"):
        cs.transformation()


def test_linear_model_outside_its_validity_says_so():
    """A 0.6 m bare wire sags about 15 % of its length under its own weight in the linear beam
    model: the result carries a small-deflection warning; the prototype (1.8 %) does not."""
    from fea_reference.beam import solve_static
    from vp_model import LoadCase, prototype
    from vp_model.design import bare_wire

    long = solve_static(bare_wire(length_m=0.6, stations=6), LoadCase())
    assert -long.tip_position_m[0] > 0.1 * 0.6
    assert long.details["warnings"] and "small-deflection" in long.message
    ok = solve_static(prototype(), LoadCase())
    assert ok.details["warnings"] == [] and "small-deflection" not in ok.message
