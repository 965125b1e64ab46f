"""The rods reference's dynamics through the command line: ``vpfea modes --model rods``,
``vpfea dynamic --model rods``, the flags each refuses, and :class:`RodsDynamicResult` on
synthetic records."""

from __future__ import annotations

import json

import numpy as np
import pytest

from fea_reference.rods.dynamic_result import RodsDynamicResult

from validation.cli import main


def _has_simulate() -> bool:
    try:
        from fea_reference.rods import simulate  # noqa: F401
    except ImportError:
        return False
    return True


needs_simulate = pytest.mark.skipif(not _has_simulate(), reason="fea_reference.rods.simulate not available yet")


# --- RodsDynamicResult on a synthetic record ---------------------------------------------------


def _synthetic(f_hz=9.3, T=2.56, dt=1e-3, drift_j=0.0, tension_j=0.0, nd=8, wall_s=0.5):
    """Disks swinging in x at ``f_hz`` about an offset; kinetic + elastic = const (1 g at unit
    amplitude); the tension's work ``tension_j`` (1 - cos) added to the elastic energy, so the
    balance is exactly ``drift_j`` sin(t)."""
    t = np.arange(0.0, T + 0.5 * dt, dt)
    pos = np.zeros((t.size, nd, 3))
    pos[:, :, 2] = np.linspace(0.03, 0.24, nd)
    shape = np.linspace(0.1, 1.0, nd)
    pos[:, :, 0] = 5e-3 * shape + 2e-3 * shape[None, :] * np.cos(2 * np.pi * f_hz * t)[:, None]
    w = 2 * np.pi * f_hz
    kin = 0.5e-3 * (w * np.sin(w * t)) ** 2
    work = tension_j * (1 - np.cos(2 * np.pi * t / T))
    ela = 0.5e-3 * (w * np.cos(w * t)) ** 2 + work + drift_j * np.sin(t)
    zero = np.zeros_like(t)
    return RodsDynamicResult(
        success=True,
        message="ok",
        method="test",
        t=t,
        disk_positions_m=pos,
        kinetic_j=kin,
        elastic_j=ela,
        gravity_j=zero,
        tension_work_j=work,
        friction_work_j=zero,
        steps=t.size - 1,
        newton_iterations=3 * (t.size - 1),
        dofs=120,
        wall_time_s=wall_s,
        planar=True,
        details={"dt_s": dt},
    )


def _vp_summary_keys() -> set:
    """The keys of the VP's DynamicResult.summary on a synthetic record (no details, no backend)."""
    from vp_model.dynamics.result import DynamicResult

    r = _synthetic()
    n = r.t.size
    vp = DynamicResult(
        True, "ok", "newmark", r.t, np.zeros((n, 8, 2)), np.zeros((n, 8, 2)), r.disk_positions_m,
        r.kinetic_j, r.elastic_j, r.gravity_j, r.friction_work_j, r.tension_work_j,
        0, 0, 0, n, 16, 0.1, 0.0, 1e-3, 1e-6, True,
    )  # fmt: skip
    s = vp.summary()
    return set(s), set(s["energy_j"])


def test_rods_result_summary_has_the_vp_keys_and_the_frequency():
    r = _synthetic(f_hz=9.3)  # off the FFT grid: bins of 1/2.56 s = 0.390625 Hz
    s = r.summary()
    keys, energy_keys = _vp_summary_keys()
    assert keys <= set(s) and energy_keys <= set(s["energy_j"])
    assert s["model"] == "rods" and s["nfev"] is None and s["newton_iterations"] == 3 * 2560
    assert s["fft_bin_hz"] == pytest.approx(0.390625)
    assert s["fft_peak_hz"] == pytest.approx(24 * 0.390625)  # the nearest bin, 9.375 Hz
    assert s["fft_refined_hz"] == pytest.approx(9.3, rel=5e-3)
    assert abs(s["fft_refined_hz"] - 9.3) < 1e-4  # the sine fit is exact on a clean tone
    assert s["fft_disk"] == 8 and s["dt_s"] == 1e-3
    assert s["real_time_factor"] == pytest.approx(2.56 / 0.5)
    # tip x: mean over the record (23.8 whole periods: within 1 % of the amplitude of the offset)
    assert s["tip_x_mean_m"] == pytest.approx(5e-3, abs=2e-5) and s["tip_x_peak_to_peak_m"] == pytest.approx(4e-3)
    assert r.steady_state_disk_positions_m()[-1, 0] == pytest.approx(5e-3, abs=1e-4)
    assert r.fft_peak(disk=1).refined_hz == pytest.approx(9.3, abs=1e-4)
    json.dumps(s, allow_nan=False)  # plain JSON


def test_rods_result_energy_balance_and_its_relative_measure():
    exact = _synthetic(tension_j=1.0)
    assert np.max(np.abs(exact.energy_balance_j)) < 1e-12 and exact.energy_balance_relative < 1e-12
    r = _synthetic(tension_j=1.0, drift_j=1e-4)
    e = r.summary()["energy_j"]
    # the balance is 1e-4 sin(t): its max over [0, 2.56] s is 1e-4 (t = pi/2)
    assert e["max_abs_balance_error"] == pytest.approx(1e-4, rel=1e-5)
    # the scale is the tension's work, max 2 J (more than the swing's kinetic 0.5e-3 w^2 = 1.71 J)
    assert e["balance_scale"] == pytest.approx(2.0, rel=1e-6) and e["tension_work_final"] == pytest.approx(0.0)
    assert e["max_abs_balance_relative"] == pytest.approx(1e-4 / 2.0, rel=1e-5) == r.energy_balance_relative
    # energies sampled every 10th output only (NaN between, as the rods' energy_every_s): the
    # same measures over the finite samples
    sparse = {k: np.where(np.arange(r.t.size) % 10 == 0, getattr(r, k), np.nan) for k in ("kinetic_j", "elastic_j")}
    rs = RodsDynamicResult(**{**r.__dict__, **sparse})
    es = rs.summary()["energy_j"]
    assert es["samples"] == 257 and es["balance_scale"] == pytest.approx(2.0, rel=1e-6)
    assert es["max_abs_balance_error"] == pytest.approx(1e-4, rel=1e-4) and es["initial"] == e["initial"]
    assert es["final"] == pytest.approx(e["final"]) and json.dumps(rs.summary(), allow_nan=False)
    free = _synthetic(drift_j=1e-6)  # no tension: the scale is the kinetic energy of the swing
    w = 2 * np.pi * 9.3
    assert free.energy_scale_j == pytest.approx(0.5e-3 * w**2, rel=1e-3)
    still = _synthetic(f_hz=9.3)
    still = RodsDynamicResult(
        **{**still.__dict__, "kinetic_j": 0 * still.t, "elastic_j": 0 * still.t, "tension_work_j": 0 * still.t}
    )
    assert still.energy_balance_relative == 0.0


def test_rods_result_files(tmp_path):
    r = _synthetic(T=0.05)
    npz, csvf = tmp_path / "r.npz", tmp_path / "r.csv"
    assert r.save(npz) == "npz" and r.save(csvf) == "csv"
    data = np.load(npz)
    assert data["disk_positions_m"].shape == (51, 8, 3) and "q" not in data.files
    assert json.loads(str(data["summary_json"]))["model"] == "rods"
    head, first = csvf.read_text().splitlines()[:2]
    cols = head.split(",")
    assert cols[:4] == ["t_s", "disk1_x_m", "disk1_y_m", "disk1_z_m"] and not any("beta" in c for c in cols)
    assert cols[-6:] == ["kinetic_j", "elastic_j", "gravity_j", "energy_j", "friction_work_j", "tension_work_j"]
    assert len(cols) == 1 + 24 + 6 and float(first.split(",")[1]) == pytest.approx(5e-4 + 2e-4)
    with pytest.raises(ValueError, match="npz or .csv"):
        r.save(tmp_path / "r.txt")


# --- vpfea modes --model rods ------------------------------------------------------------------


def test_modes_rods_on_the_prototype(cli_json):
    _, d = cli_json("modes", "--model", "rods", "--tension", "1-1=10", "--n-modes", "4")
    f = d["frequencies_hz"]
    assert d["model"] and len(f) == 4 and np.all(np.diff(f) >= 0) and f[0] > 5
    assert d["stable"] is True and d["unstable"] is False and d["unstable_modes"] == []
    for key in ("mode_labels", "mode_shapes", "dofs", "wall_time_s", "eigenvalues_rad2_s2", "holes", "rod_control"):
        assert key in d, key
    assert d["holes"] == "free" and d["rod_control"] == "force"
    assert {"rod_control", "damping", "dyn_elements", "holes"} <= set(d["defaults"])
    # zero tension, no gravity: the rods' first frequency is the beam reference's 9.199 Hz (0.3 %)
    _, z = cli_json("modes", "--model", "rods", "--gravity", "0", "--n-modes", "2")
    assert z["frequencies_hz"][0] == pytest.approx(9.199, rel=3e-3)
    # the flags reach the model: tied holes and a coarse director model change f1, and say so
    _, t = cli_json("modes", "--model", "rods", "--tension", "1-1=10", "--holes", "tied", "--dyn-elements", "2")
    assert t["holes"] == "tied" and t["elements_per_spacing"] == 2 and "dyn_elements" not in t["defaults"]
    assert abs(t["frequencies_hz"][0] - f[0]) > 0.01


def test_modes_rods_unstable_is_flagged_never_a_frequency(capsys, monkeypatch):
    """An unstable rods equilibrium (here a stand-in result: one divergent direction) ends with
    exit 1, ``stable`` false in the JSON with the negative omega^2, and one line on stderr."""
    import fea_reference.rods as rods
    from vp_model.results import ModalResult

    def fake(design, load, n_modes, options):
        return ModalResult(
            model="rods",
            frequencies_hz=np.array([0.0, 8.7]),
            mode_shapes=np.zeros((2, design.n_disks, 3)),
            dofs=300,
            wall_time_s=0.1,
            labels=("bending-x", "bending-y"),
            details={"stable": False, "eigenvalues_rad2_s2": [[-50.0, 0.0], [2988.0, 0.0]], "unstable_modes": [0]},
        )

    monkeypatch.setattr(rods, "solve_modes", fake)
    assert main(["modes", "--model", "rods", "--tension", "2-1=30", "--n-modes", "2", "--json"]) == 1
    cap = capsys.readouterr()
    d = json.loads(cap.out)
    assert d["stable"] is False and d["unstable"] is True and d["unstable_omega2_rad2_s2"] == [-50.0]
    assert "UNSTABLE equilibrium: 1 negative omega^2" in cap.err and len(cap.err.strip().splitlines()) == 1


def _refused(capsys, argv, *words):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    err = capsys.readouterr().err
    assert exc.value.code == 2, err
    last = err.strip().splitlines()[-1]  # argparse's own refusals print the usage above it
    assert "Traceback" not in err and last.startswith("vpfea "), err
    for w in words:
        assert w in last, (w, err)


@pytest.mark.parametrize(
    "argv,words",
    [
        (["modes", "--model", "rods", "--subsegments", "2"], ("--subsegments does not apply to --model rods",)),
        (["modes", "--model", "rods", "--rods", "bonded"], ("--rods does not apply to --model rods",)),
        (["modes", "--model", "beam", "--rayleigh-alpha", "1"], ("--rayleigh-alpha does not apply to --model beam",)),
        (["modes", "--model", "vp", "--dyn-elements", "2"], ("--dyn-elements does not apply to --model vp",)),
        (["static", "--model", "rods", "--dyn-elements", "2"], ("--dyn-elements", "not static")),
        (["static", "--model", "rods", "--rod-control", "displacement"], ("--rod-control", "not static")),
        (["modes", "--model", "rods", "--dyn-elements", "100"], ("--dyn-elements", "1..64")),
        (["modes", "--model", "rods", "--rayleigh-beta", "-1"], ("--rayleigh-beta",)),
        (["modes", "--model", "rods", "--rod-control", "position"], ("--rod-control",)),
        (["dynamic", "--model", "rods", "--method", "RK45"], ("--method does not apply to --model rods",)),
        (["dynamic", "--model", "rods", "--rho-inf", "0.5"], ("--rho-inf does not apply to --model rods",)),
        (["dynamic", "--model", "rods", "--rtol", "1e-6"], ("--rtol does not apply to --model rods",)),
        (["dynamic", "--model", "rods", "--d-sat", "0.1"], ("--d-sat does not apply to --model rods",)),
        (["dynamic", "--model", "rods", "--no-jac"], ("--no-jac does not apply to --model rods",)),
        (["dynamic", "--model", "rods", "--subsegments", "2"], ("--subsegments does not apply to --model rods",)),
        (["dynamic", "--model", "rods", "--dt", "1", "--t-end", "0.1"], ("--dt", "--t-end")),
        (["dynamic", "--model", "vp", "--dt", "1e-3"], ("--dt applies to --model rods",)),
        (["dynamic", "--model", "rods", "--dt", "2e-3"], ("--dt", "--dt-out 0.001")),
        (["dynamic", "--model", "rods", "--mu", "0.2", "--t-end", "0.01"], ("--mu",)),
        (["dynamic", "--model", "rods", "--fft-disk", "12"], ("--fft-disk",)),
    ],
)
def test_flags_that_do_not_apply_are_refused(capsys, argv, words):
    """Exit 2, one line naming the flag, before any work (the dynamics are never started)."""
    _refused(capsys, argv, *words)


# --- vpfea dynamic --model rods ----------------------------------------------------------------


@needs_simulate
def test_dynamic_rods_short_step(cli_json, tmp_path):
    npz, csvf = tmp_path / "r.npz", tmp_path / "r.csv"
    # 0.1 s (100 steps; 0.2 s cost twice): the tip swings past the 10 N pose (max 58.6 mm, final -1.0 mm)
    argv = ("dynamic", "--model", "rods", "--case", "rod11-10N", "--t-end", "0.1", "--dyn-elements", "2")
    _, d = cli_json(*argv, "--out", str(npz))
    for key in ("fft_peak_hz", "fft_bin_hz", "fft_refined_hz", "fft_uncertainty_hz", "tip_x_mean_m", "steps"):
        assert key in d, key
    assert d["model"] == "rods" and d["success"] and d["start"] == "equilibrium" and d["case"] == "rod11-10N"
    assert d["t_end_s"] == pytest.approx(0.1) and d["samples"] == 101 and d["fft_bin_hz"] == pytest.approx(10.0)
    e = d["energy_j"]
    assert {"initial", "final", "max_abs_balance_error", "max_abs_balance_relative", "tension_work_final"} <= set(e)
    assert e["tension_work_final"] > 0  # the 10 N step pulls rod 1-1 in
    assert e["max_abs_balance_relative"] < 2e-3  # undamped, frictionless: balanced (1.1e-4 measured; 0.2 s: 2.1e-4)
    assert d["defaults"]["dt"]["value"] == d["dt_s"] and "rod_control" in d["defaults"]
    # the tip swings toward +x (rod 1-1 bends the robot) about the 10 N static answer, first mode ~9 Hz
    assert d["tip_x_max_m"] > d["final_disk_positions_m"][-1][0] - 1e-9 and d["tip_x_peak_to_peak_m"] > 5e-3
    assert np.load(npz)["disk_positions_m"].shape == (101, 8, 3)
    _, c = cli_json(*argv, "--t-end", "0.02", "--dt", "2.5e-3", "--dt-out", "5e-3", "--out", str(csvf))
    assert (
        c["dt_s"] == 2.5e-3
        and c["samples"] == 5
        and "dt" not in c["defaults"]
        and csvf.read_text().startswith("t_s,disk1_x_m")
    )
