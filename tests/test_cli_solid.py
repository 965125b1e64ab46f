"""``vpfea static|modes|mesh --model solid`` in-process."""

import math

from vp_model.design import bare_wire
from vp_model.design_io import save_design


def test_cli_solid_json_and_export(tmp_path, capsys):
    import json

    import meshio

    from validation.cli import main

    robot = save_design(bare_wire(length_m=0.06), tmp_path / "w.toml")
    out = tmp_path / "modes.vtu"
    assert (
        main(
            [
                "modes",
                "--model",
                "solid",
                "--robot",
                str(robot),
                "--json",
                "--n-modes",
                "2",
                "--mesh-size",
                "3e-3",
                "--cache-dir",
                str(tmp_path / "c"),
                "--export",
                str(out),
            ]
        )
        == 0
    )
    data = json.loads(capsys.readouterr().out)
    for key in ("model", "frequencies_hz", "dofs", "wall_time_s", "elements", "peak_memory_mb"):
        assert key in data
    assert data["model"] == "solid" and len(data["frequencies_hz"]) == 2
    # a 60 mm wire: Euler-Bernoulli's f1, approached from above (P2 tetrahedra stiffen: measured
    # +0.75 % at 3 mm elements), both bending directions alike (measured 1.4e-4 apart)
    w, L = bare_wire(length_m=0.06).segments[0].core, 0.06
    f_eb = 1.8751040687119611**2 / (2 * math.pi * L**2) * math.sqrt(w.bending_stiffness_n_m2 / w.line_density_kg_m)
    f = data["frequencies_hz"]
    assert 0 < f[0] / f_eb - 1 < 0.02 and abs(f[1] / f[0] - 1) < 1e-3, (f, f_eb)
    assert data["mode_labels"] == ["bending-x", "bending-y"] and data["stable"] is True
    assert any(k.startswith("mode_1") for k in meshio.read(out).point_data)
    assert (
        main(
            [
                "static",
                "--model",
                "solid",
                "--robot",
                str(robot),
                "--json",
                "--mesh-size",
                "3e-3",
                "--cache-dir",
                str(tmp_path / "c"),
            ]
        )
        == 0
    )
    st = json.loads(capsys.readouterr().out)
    assert st["converged"] and st["mesh_cached"] is True  # same mesh as the modes run
    assert len(st["disk_positions_m"]) == 8
    # the tip sag below w L^4 / (8 E I), as stiff as the modes (measured -1.48 %), along -x only
    sag = w.line_density_kg_m * 9.81 * L**4 / (8 * w.bending_stiffness_n_m2)
    assert -0.03 < -st["tip_position_m"][0] / sag - 1 < 0
    assert abs(st["tip_position_m"][1]) < 1e-3 * sag
    assert (
        main(
            [
                "mesh",
                "--robot",
                str(robot),
                "--json",
                "--out",
                str(tmp_path / "w.msh"),
                "--cache-dir",
                str(tmp_path / "c"),
            ]
        )
        == 0
    )
    me = json.loads(capsys.readouterr().out)
    assert set(me) >= {"path", "elements", "nodes", "order"} and me["order"] == 2
