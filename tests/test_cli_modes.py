"""``vpfea modes`` in-process (VP; the beam and solid modes are in test_cli_beam/test_cli_solid)."""

import json

from validation.cli import main


def test_cli_modes_vp_json(capsys):
    assert main(["modes", "--model", "vp", "--n-modes", "4", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["model"] == "vp" and out["dofs"] == 16 and len(out["frequencies_hz"]) == 4
    assert out["wall_time_s"] >= 0 and out["frequencies_hz"][0] > 0
    assert (
        main(
            [
                "modes",
                "--model",
                "vp",
                "--case",
                "rod11-10N",
                "--subsegments",
                "2",
                "--wire",
                "tributary",
                "--n-modes",
                "2",
                "--json",
            ]
        )
        == 0
    )
    out2 = json.loads(capsys.readouterr().out)
    assert out2["dofs"] == 32 and out2["frequencies_hz"][0] != out["frequencies_hz"][0]
