"""``vpfea static --model rods``: the exact reference through the command line."""

import numpy as np
import pytest

from fea_reference.rods import RodsOptions, solve_static
from vp_model import LoadCase


def test_static_rods_json_has_the_reference_outputs(cli_json, prototype):
    code, d = cli_json("static", "--model", "rods", "--case", "rod11-10N", "--gravity", "0")
    for key in (
        "model",
        "converged",
        "disk_positions_m",
        "tip_position_m",
        "wall_time_s",
        "dofs",
        "curvatures_per_m",
        "contact_forces_n",
        "rod_pull_in_m",
        "base_reactions",
        "holes",
        "tension_at",
    ):
        assert key in d, key
    assert d["model"] == "rods" and d["converged"] and d["holes"] == "free" and d["tension_at"] == "actuator"
    ref = solve_static(prototype, LoadCase(tensions_n={"1-1": 10.0}, gravity_m_s2=0.0), RodsOptions())
    assert d["tip_position_m"] == pytest.approx(ref.tip_position_m.tolist(), abs=1e-12)
    assert len(d["curvatures_per_m"]) == prototype.n_disks
    # every output is the API's (the command line adds nothing): pull-in, curvatures, contact rows
    assert d["rod_pull_in_m"]["1-1"] == pytest.approx(ref.details["rod_pull_in_m"]["1-1"], abs=1e-15)
    assert d["rod_pull_in_m"]["1-1"] > 1e-4
    np.testing.assert_allclose(d["curvatures_per_m"], ref.curvatures_per_m, rtol=0, atol=1e-12)
    for name, rows in ref.contact_forces_n.items():
        np.testing.assert_allclose(d["contact_forces_n"][name], rows, rtol=0, atol=1e-12, err_msg=name)
    # each rod is in equilibrium: its contact rows (the last one the end-disk reaction) and its
    # guide force at the base plate sum to zero (no gravity; measured 1e-16 N)
    for name, rows in d["contact_forces_n"].items():
        guide = d["base_reactions"]["rod_guide_force_n"][name]
        assert np.max(np.abs(np.sum(rows, axis=0) + guide)) < 1e-12, name
    # the end-disk reaction of the pulled rod: T less the friction-free configurational loss (0.1 %)
    assert np.linalg.norm(d["contact_forces_n"]["1-1"][-1]) == pytest.approx(9.9903, abs=1e-4)


def test_rods_flags_reach_the_model(cli_json):
    _, free = cli_json("static", "--model", "rods", "--tension", "1-1=20", "--gravity", "0")
    _, tied = cli_json("static", "--model", "rods", "--tension", "1-1=20", "--gravity", "0", "--holes", "tied")
    _, plate = cli_json("static", "--model", "rods", "--tension", "1-1=20", "--gravity", "0", "--tension-at", "plate")
    assert tied["holes"] == "tied" and plate["tension_at"] == "plate"
    # tied holes stiffen the passive rods' path: the tip differs by a few tenths of a mm to mm
    assert 0.1e-3 < abs(tied["tip_position_m"][0] - free["tip_position_m"][0]) < 5e-3
    # the plate reading pulls harder (the configurational force is not subtracted): the tip goes further
    assert plate["tip_position_m"][0] > free["tip_position_m"][0]


def test_rods_refuses_fe_flags_and_bad_values(capsys):
    from validation.cli import main

    for argv in (["--rods", "bonded"], ["--holes", "glued"], ["--elements-per-spacing", "8"]):
        with pytest.raises(SystemExit) as exc:
            main(["static", "--model", "rods", "--tension", "1-1=5"] + argv)
        assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "--rods does not apply to --model rods" in err and "--holes" in err
