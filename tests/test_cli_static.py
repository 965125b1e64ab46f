"""``vpfea static`` (VP model) through the in-process CLI."""

import numpy as np
import pytest

from conftest import run_cli_json
from validation.cli import main


def run_json(capsys, *argv):
    return run_cli_json(capsys, *argv, expect=None)


def test_static_zero_actuation_json(capsys):
    code, d = run_json(capsys, "static", "--case", "zero-actuation", "--contact-model", "paper")
    assert code == 0
    for key in (
        "model",
        "converged",
        "iterations",
        "residual",
        "curvatures_per_m",
        "disk_positions_m",
        "tip_position_m",
        "wall_time_s",
        "dofs",
        "contact_forces",
        "lumping",
    ):
        assert key in d
    assert d["model"] == "vp" and d["converged"] and d["dofs"] == 8
    # the command line adds nothing to the API's answer (the paper's contact, the defaults)
    from vp_model import LoadCase, VPOptions, prototype, solve_static

    api = solve_static(prototype(), LoadCase(), VPOptions(contact="paper"))
    np.testing.assert_allclose(d["disk_positions_m"], api.disk_positions_m, rtol=0, atol=1e-15)
    np.testing.assert_allclose(d["curvatures_per_m"], api.curvatures_per_m, rtol=0, atol=1e-12)
    # the default (tributary) lumping: the gravity sag within 0.5 % of the beam FE at one subsegment
    # (issue 22's target; measured -0.35 %); the paper's lumping by name: -4.669 mm, 6.26 % above it
    from fea_reference.beam import BeamOptions
    from fea_reference.beam import solve_static as beam_static

    beam_x = beam_static(prototype(), LoadCase(), BeamOptions(elements_per_spacing=8)).tip_position_m[0]
    assert abs(d["tip_position_m"][0] / beam_x - 1.0) < 0.005
    code, p = run_json(capsys, "static", "--case", "zero-actuation", "--contact-model", "paper", "--lumping", "paper")
    assert code == 0 and p["tip_position_m"][0] == pytest.approx(-4.669e-3, abs=1e-6)


def test_static_tension_flags_and_friction(capsys):
    code, d = run_json(
        capsys,
        "static",
        "--contact-model",
        "paper",
        "--tension",
        "1-1=10",
        "--mu",
        "0.2",
        "--friction-iterations",
        "4",
        "--subsegments",
        "2",
        "--wire",
        "tributary",
    )
    assert code == 0 and d["dofs"] == 16 and d["friction"]["iterations"] == 4
    c = d["contact_forces"]["1-1"]
    from vp_model import Friction, LoadCase, Lumping, VPOptions, prototype, solve_static

    opts = VPOptions(
        contact="paper", friction=Friction(mu=0.2, iterations=4), subsegments=2, lumping=Lumping(wire="tributary")
    )
    api = solve_static(prototype(), LoadCase(tensions_n={"1-1": 10.0}), opts)
    np.testing.assert_allclose(d["tip_position_m"], api.tip_position_m, rtol=0, atol=1e-15)
    ref = api.details["contact_forces"]["1-1"]
    assert c["disks"] == [1, 2, 3] and c["T_end_n"] == pytest.approx(ref["T_end_n"], abs=1e-12)
    # Eq. (41): the tension left at the end disk is T less the friction taken at the holes (2.95 %)
    assert c["T_end_n"] == pytest.approx(10.0 - sum(c["friction_forces_n"]), abs=1e-12)
    assert 0.02 < 1 - c["T_end_n"] / 10.0 < 0.04


def test_gravity_off_and_robot_file(capsys, tmp_path):
    from vp_model.design import prototype
    from vp_model.design_io import save_design

    path = save_design(prototype(), tmp_path / "r.toml")
    code, d = run_json(capsys, "static", "--robot", str(path), "--gravity", "0")
    assert code == 0 and np.allclose(d["tip_position_m"], [0, 0, 0.24])


def test_list_cases(capsys):
    assert main(["static", "--list-cases"]) == 0
    out = capsys.readouterr().out
    for name in ("zero-actuation", "rod11-10N", "rod22-30N", "rod11-25N-rod22-15N"):
        assert name in out


@pytest.mark.parametrize(
    "argv, flag",
    [
        (["static", "--subsegments", "0"], "--subsegments"),
        (["static", "--tension", "9-9=3"], "--tension"),
        (["static", "--tension", "1-1"], "--tension"),
        (["static", "--case", "nope"], "--case"),
        (["static", "--gravity", "-1"], "--gravity"),
        (["static", "--mu", "-0.5"], "--mu"),
        (["static", "--robot", "/nonexistent.toml"], "--robot"),
        (["static", "--model", "vp", "--rods", "bonded"], "--rods"),
    ],
)
def test_bad_arguments_name_the_flag(argv, flag, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    assert flag in capsys.readouterr().err


def test_static_default_is_the_coupled_contact_close_to_the_reference(cli_json, prototype):
    """vpfea static's default VP contact is the well-posed one: on rod 2-2 30 N (g = 9.81, mu = 0)
    within 1 mm of the exact free-hole rods reference, where the paper's contact is ~15 mm off."""
    from fea_reference.rods import solve_static as rods
    from vp_model import LoadCase

    ref = rods(prototype, LoadCase(tensions_n={"2-2": 30.0})).tip_position_m
    _, d = cli_json("static", "--case", "rod22-30N", "--mu", "0")
    _, paper = cli_json("static", "--case", "rod22-30N", "--mu", "0", "--contact-model", "paper")
    assert d["defaults"]["contact_model"]["value"] == "coupled" and d["converged"]
    err = np.linalg.norm(np.array(d["tip_position_m"]) - ref)
    err_paper = np.linalg.norm(np.array(paper["tip_position_m"]) - ref)
    assert err < 1e-3 and err_paper > 10e-3
