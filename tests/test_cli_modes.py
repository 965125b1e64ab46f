"""``vpfea modes`` in-process (VP; the beam and solid modes are in test_cli_beam/test_cli_solid)."""

import json

import pytest

from vp_model import LoadCase, Lumping, VPOptions, prototype, solve_modes

from validation.cli import main


def test_cli_modes_vp_json(capsys):
    assert main(["modes", "--model", "vp", "--n-modes", "4", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    # 3 S unknowns: the spatial modes carry the twist by default (VPOptions.torsion)
    assert out["model"] == "vp" and out["dofs"] == 24 and len(out["frequencies_hz"]) == 4
    # the command line's defaults are the API's (VPOptions): the same frequencies, to round-off, on
    # the backend the command ran (a one-off vpfea modes runs numpy, vp_model.backend's rule 2;
    # the compiled kernels differ from numpy in round-off, 3e-12 relative on mode 1 measured on an
    # AMD EPYC with AVX2: the near-double bending pair amplifies it)
    ran = out["backend"]["ran"]
    api = solve_modes(prototype(), None, 4, VPOptions(backend=ran)).frequencies_hz
    assert out["frequencies_hz"] == pytest.approx(api, rel=1e-12)
    assert out["frequencies_hz"][1] == pytest.approx(out["frequencies_hz"][0], rel=1e-3)  # the bending pair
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
    api = solve_modes(
        prototype(), LoadCase(tensions_n={"1-1": 10.0}), 2, VPOptions(subsegments=2, lumping=Lumping(wire="tributary"))
    )
    assert out2["dofs"] == 48 and out2["frequencies_hz"] == pytest.approx(api.frequencies_hz, rel=1e-12)
    assert abs(out2["frequencies_hz"][0] / out["frequencies_hz"][0] - 1) > 1e-3  # the flags changed the answer
