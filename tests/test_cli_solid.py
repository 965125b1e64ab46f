"""``vpfea static|modes|mesh --model solid`` in-process."""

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
    assert len(st["disk_positions_m"]) == 8 and "tip_position_m" in st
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
