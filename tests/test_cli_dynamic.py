"""``vpfea dynamic`` in-process: JSON, output files, flags, errors."""

import json

import numpy as np
import pytest

from validation.cli import main


def test_cli_dynamic_json_and_files(capsys, tmp_path):
    npz = tmp_path / "run.npz"
    assert main(["dynamic", "--t-end", "0.03", "--json", "--out", str(npz)]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in (
        "success",
        "t_end_s",
        "tip_x_mean_m",
        "tip_x_peak_to_peak_m",
        "fft_peak_hz",
        "fft_bin_hz",
        "wall_time_s",
        "nfev",
        "njev",
        "steady_state_disk_positions_m",
        "dofs",
    ):
        assert key in out
    assert out["success"] and out["t_end_s"] == pytest.approx(0.03) and out["dofs"] == 16
    assert out["fft_bin_hz"] == pytest.approx(1 / 0.03) and out["start"] == "straight"
    assert len(out["steady_state_disk_positions_m"]) == 8 and out["tip_x_mean_m"] < 0
    assert np.load(npz)["q"].shape == (31, 8, 2)
    csvf = tmp_path / "run.csv"
    assert main(["dynamic", "--case", "rod11-10N", "--t-end", "0.01", "--mu", "0.3", "--out", str(csvf), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["start"] == "equilibrium" and out["friction"]["mu"] == 0.3 and out["energy_j"]["tension_work_final"] != 0
    assert csvf.read_text().startswith("t_s,beta_1_per_m")
    tcsv = tmp_path / "tension.csv"
    tcsv.write_text("t_s,2-2\n0,0\n0.005,5\n0.01,5\n")
    assert main(["dynamic", "--tension-csv", str(tcsv), "--t-end", "0.01", "--method", "BDF", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["tension_input"]["kind"] == "samples" and out["method"] == "BDF"


@pytest.mark.parametrize(
    "argv,flag",
    [
        (["--case", "nope"], "--case"),
        (["--tension", "9-9=3"], "--tension"),
        (["--fft-disk", "12"], "--fft-disk"),
        (["--subsegments", "4", "--wire", "paper"], "--wire"),  # massless frames: the paper's wire lumping
        (["--out", "x.txt"], "--out"),
    ],
)
def test_cli_dynamic_errors_name_the_flag(capsys, argv, flag):
    with pytest.raises(SystemExit) as exc:
        main(["dynamic", "--t-end", "0.01"] + argv)
    assert exc.value.code == 2
    assert flag in capsys.readouterr().err


def test_cli_dynamic_newmark(capsys):
    assert main(["dynamic", "--method", "newmark", "--t-end", "0.2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["success"] and out["method"] == "newmark"
    assert out["integrator"]["rho_inf"] == 1.0 and out["integrator"]["step_s"] > 1e-3
    assert (
        main(
            ["dynamic", "--method", "newmark", "--rho-inf", "0.8", "--period-tol", "1e-4", "--t-end", "0.05", "--json"]
        )
        == 0
    )
    out = json.loads(capsys.readouterr().out)
    assert out["integrator"]["rho_inf"] == 0.8 and out["integrator"]["step_s"] < 1e-3
