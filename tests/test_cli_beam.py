"""``vpfea static|modes --model beam`` in-process, ``--json`` parsed from stdout."""

from __future__ import annotations

import math

import pytest

from fea_reference.beam import BeamOptions, solve_modes, solve_static
from vp_model.design import STEEL_A228, bare_wire, prototype
from vp_model.design_io import save_design

from conftest import run_cli_json
from validation.cli import main

#: Closed-form accuracy demanded from the command line as from the API (test_beam_closed_form):
#: the static tip is exact to round-off, a frequency to the elements' discretisation and the
#: section's rotary inertia (measured <= 1.4e-5).
REL_TOL_EXACT = 1e-9
REL_TOL_FREQUENCY = 5e-5
#: beta_n L of the clamped-free Euler-Bernoulli beam: the roots of 1 + cos x cosh x.
BETA_L = (1.8751040687119611, 4.694091132974175, 7.854757438237613)


def _run_json(capsys, argv):
    return run_cli_json(capsys, *argv)[1]


@pytest.fixture
def bare_toml(tmp_path):
    return save_design(bare_wire(length_m=0.24, diameter_m=1.04e-3, stations=8), tmp_path / "bare.toml")


def test_static_beam_json_keys_and_values(capsys):
    data = _run_json(capsys, ["static", "--model", "beam", "--json"])
    for key in ("model", "converged", "disk_positions_m", "tip_position_m", "wall_time_s", "dofs"):
        assert key in data
    assert data["model"] == "beam" and data["converged"] is True
    assert len(data["disk_positions_m"]) == 8 and len(data["disk_positions_m"][0]) == 3
    ref = solve_static(prototype(), options=BeamOptions())
    assert data["tip_position_m"] == pytest.approx(ref.tip_position_m.tolist(), rel=1e-12, abs=1e-15)
    assert data["dofs"] == ref.dofs
    assert data["rods"] == "sliding" and data["elements_per_spacing"] == BeamOptions().elements_per_spacing == 2


def test_modes_beam_json_keys_and_flags(capsys):
    argv = [
        "modes",
        "--model",
        "beam",
        "--json",
        "--n-modes",
        "4",
        "--rods",
        "smeared",
        "--mass",
        "lumped",
        "--elements-per-spacing",
        "3",
        "--beam",
        "timoshenko",
        "--disk-inertia",
        "table1",
    ]
    data = _run_json(capsys, argv)
    for key in ("model", "frequencies_hz", "dofs", "wall_time_s", "mode_labels"):
        assert key in data
    assert len(data["frequencies_hz"]) == 4
    ref = solve_modes(
        prototype(),
        None,
        4,
        BeamOptions(rods="smeared", mass="lumped", elements_per_spacing=3, beam="timoshenko", disk_inertia="table1"),
    )
    assert data["frequencies_hz"] == pytest.approx(ref.frequencies_hz.tolist(), rel=1e-9)
    assert data["dofs"] == 6 * (8 * 3 + 1) - 6
    assert (data["rods"], data["mass_model"], data["beam"], data["disk_inertia"]) == (
        "smeared",
        "lumped",
        "timoshenko",
        "table1",
    )


def test_rods_flag_changes_the_answer(capsys):
    f = {}
    for c in ("free", "sliding", "bonded"):
        f[c] = _run_json(
            capsys, ["modes", "--model", "beam", "--json", "--n-modes", "2", "--rods", c, "--elements-per-spacing", "2"]
        )["frequencies_hz"][0]
    assert f["free"] < f["sliding"] < f["bonded"]


def test_bare_wire_toml_against_closed_forms(capsys, bare_toml):
    wire = bare_wire().segments[0].core
    L = 0.24
    data = _run_json(capsys, ["static", "--model", "beam", "--robot", str(bare_toml), "--json"])
    sag = wire.line_density_kg_m * 9.81 * L**4 / (8 * wire.bending_stiffness_n_m2)
    assert -data["tip_position_m"][0] == pytest.approx(sag, rel=REL_TOL_EXACT)
    data = _run_json(capsys, ["modes", "--model", "beam", "--robot", str(bare_toml), "--json", "--n-modes", "6"])
    c = math.sqrt(wire.bending_stiffness_n_m2 / wire.line_density_kg_m) / (2 * math.pi * L**2)
    for n, b in enumerate(BETA_L):
        assert data["frequencies_hz"][2 * n] == pytest.approx(b**2 * c, rel=REL_TOL_FREQUENCY)
    assert data["mode_labels"][:2] == ["bending-x", "bending-y"]


def test_gravity_flag_scales_the_sag(capsys, bare_toml):
    a = _run_json(capsys, ["static", "--model", "beam", "--robot", str(bare_toml), "--json"])
    b = _run_json(capsys, ["static", "--model", "beam", "--robot", str(bare_toml), "--json", "--gravity", "4.905"])
    assert b["tip_position_m"][0] == pytest.approx(0.5 * a["tip_position_m"][0], rel=1e-10)


def test_human_output(capsys):
    assert main(["modes", "--model", "beam", "--n-modes", "2", "--elements-per-spacing", "1"]) == 0
    out = capsys.readouterr().out
    assert "beam modes: dofs=" in out and "bending-x" in out


@pytest.mark.parametrize(
    "argv, flag",
    [
        (["static", "--model", "beam", "--rods", "glued"], "--rods"),
        (["static", "--model", "beam", "--elements-per-spacing", "0"], "--elements-per-spacing"),
        (["modes", "--model", "beam", "--mass", "diagonal"], "--mass"),
        (["modes", "--model", "beam", "--beam", "reissner"], "--beam"),
    ],
)
def test_bad_flags_exit_2_naming_the_flag(capsys, argv, flag):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    assert flag in capsys.readouterr().err


def test_tension_is_refused_by_the_beam_model(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["static", "--model", "beam", "--tension", "1-1=10", "--json"])
    assert exc.value.code == 2
    captured = capsys.readouterr()
    assert "gravity only" in captured.err and "1-1" in captured.err
    assert captured.out == ""


def test_non_positive_modulus_in_toml_is_a_clear_error(capsys, tmp_path):
    path = save_design(bare_wire(), tmp_path / "bad.toml")
    text = path.read_text().replace(repr(STEEL_A228.youngs_modulus_pa), "0.0")
    assert "youngs_modulus_pa = 0.0" in text
    path.write_text(text)
    with pytest.raises(SystemExit) as exc:
        main(["static", "--model", "beam", "--robot", str(path)])
    assert exc.value.code == 2
    assert "youngs_modulus_pa" in capsys.readouterr().err
