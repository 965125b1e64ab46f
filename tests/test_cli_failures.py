"""Every failure of ``vpfea`` ends in one line naming the input, with exit 2 (bad input), 1 (a
computation that failed) or 130 (interrupted); never a traceback, never after the work."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from validation.cli import main


def _fails(capsys, argv, code=2):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    err = capsys.readouterr().err
    assert exc.value.code == code, err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    return err


def _no_work(monkeypatch, keep: tuple = ()) -> list:
    """Make every entry point of the work (a solve, a simulation, a mesh, a study grid) fail the
    test if it is called, but those named in ``keep``; returns the list of the calls (empty:
    every refusal came first)."""
    import functools
    import importlib

    calls: list = []

    def never(name, real):
        @functools.wraps(real)  # the signature stays (the parsers read simulate's defaults)
        def fail(*args, **kw):
            calls.append(name)
            raise AssertionError(f"{name} ran before the bad input was refused")

        return fail

    from validation.registry import ModelSpec

    for meth in sorted({"solve_static", "solve_modes", "simulate"} - set(keep)):
        monkeypatch.setattr(ModelSpec, meth, never(f"ModelSpec.{meth}", getattr(ModelSpec, meth)))
    targets = (
        "vp_model.dynamics.simulation.simulate",
        "meshes.cache.get_mesh",
        "validation.cli.execution.make_runner",
        "validation.cli.validate.make_runner",
    )
    # import every module first: a module imported while another is patched would bind the
    # stand-in for good (``from .execution import make_runner``), and monkeypatch would
    # "restore" that stand-in afterwards, failing later tests
    reals = {t: getattr(importlib.import_module(t.rsplit(".", 1)[0]), t.rsplit(".", 1)[1]) for t in targets}
    for target in targets:
        monkeypatch.setattr(target, never(target, reals[target]))
    return calls


@pytest.mark.parametrize("make", ["missing-dir", "is-dir", "parent-is-file"])
def test_output_paths_are_checked_before_the_work(capsys, tmp_path, make, monkeypatch):
    f = tmp_path / "a-file"
    f.write_text("x")
    bad = {"missing-dir": tmp_path / "no" / "such" / "out", "is-dir": tmp_path, "parent-is-file": f / "out"}[make]
    calls = _no_work(monkeypatch)
    for argv, flag, suffix in (
        (["dynamic", "--t-end", "5"], "--out", ".npz"),
        (["static", "--model", "solid"], "--export", ".vtu"),
        (["mesh"], "--out", ".msh"),
    ):
        target = str(bad) if make == "is-dir" else f"{bad}{suffix}"
        err = _fails(capsys, argv + [flag, target])
        assert flag in err
    for argv, flag in (
        (["validate", "--quick"], "--out"),
        (["select", "--tol", "1"], "--cache"),
        (["static", "--model", "solid"], "--cache-dir"),
    ):
        if flag == "--out" or make != "missing-dir":  # a missing cache/out folder is created
            target = str(f if make != "parent-is-file" else f / "sub")
            err = _fails(
                capsys,
                argv
                + [flag, target]
                + (["--out", str(tmp_path / "r")] if flag == "--cache" and argv[0] == "validate" else []),
            )
            assert flag in err
    assert calls == []  # refused up front: the 5 s simulation never started


def test_unusable_cache_variable_is_named(capsys, tmp_path, monkeypatch):
    f = tmp_path / "file"
    f.write_text("x")
    monkeypatch.setenv("VPFEA_CACHE", str(f))
    err = _fails(capsys, ["select", "--tol", "1"])
    assert "VPFEA_CACHE" in err


def test_repeated_tension_and_overridden_cases(capsys, cli_json):
    err = _fails(capsys, ["static", "--tension", "1-1=5", "--tension", "1-1=6"])
    assert "1-1" in err and "more than once" in err
    _, named = cli_json("static", "--case", "rod11-10N")
    _, changed = cli_json("static", "--case", "rod11-10N", "--gravity", "0")
    _, same = cli_json("static", "--case", "rod11-10N", "--tension", "1-1=10")
    assert named["load_case"] == "rod11-10N" and same["load_case"] == "rod11-10N"
    assert changed["load_case"] != "rod11-10N" and "rod11-10N" not in changed["load_case"]


def test_list_cases_honours_json(cli_json):
    _, d = cli_json("static", "--list-cases")
    assert d["cases"]["rod11-30N"]["tensions_n"] == {"1-1": 30.0}
    _, d = cli_json("dynamic", "--list-cases")
    assert set(d["cases"]) == {"zero-actuation", "rod11-10N", "rod22-10N"}


def test_solver_failure_is_exit_1_with_iterations_and_residual(capsys):
    """A VP static solve that cannot converge (exact contact, rod 2-2 at 30 N, no continuation)
    reports converged = false and exit 1 with the iterations and the residual."""
    code = main(
        ["static", "--case", "rod22-30N", "--contact-model", "paper", "--contact-regularization", "0", "--json"]
    )
    d = json.loads(capsys.readouterr().out)
    assert code == 1 and d["converged"] is False
    assert "iterations" in d["message"] and "residual" in d["message"]


def test_strict_json_never_has_nan_tokens(cli_json):
    """Every command's JSON output parses as standard JSON (no NaN/Infinity tokens)."""
    for argv in (
        ["static"],
        ["modes", "--n-modes", "3"],
        ["static", "--model", "beam"],
        ["modes", "--model", "beam", "--n-modes", "2"],
        ["dynamic", "--t-end", "0.02"],
    ):
        cli_json(*argv)  # run_cli_json refuses NaN/Infinity tokens


def test_to_strict_json_lists_what_it_replaced():
    from vp_model.results import to_strict_json

    nulls = {}
    out = to_strict_json({"a": float("nan"), "b": [1.0, float("inf")], "c": 2}, "", nulls)
    assert out == {"a": None, "b": [1.0, None], "c": 2}
    assert nulls == {"/a": "NaN", "/b[1]": "Infinity"}
    json.dumps(out, allow_nan=False)


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
def test_sigint_is_one_line_and_exit_130(tmp_path):
    # the numpy backend: the first grid point then waits for no numba import and kernel loading
    # (compilation on a fresh clone); an interrupt inside numba is tests/test_rel24_resources.py's
    env = dict(os.environ, MPLBACKEND="Agg", VPFEA_CACHE=str(tmp_path / "cache"), VPFEA_BACKEND="numpy")
    proc = subprocess.Popen(
        [sys.executable, "-m", "validation.cli", "validate", "--quick", "--out", str(tmp_path / "r"), "--no-render"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    # interrupt once the run is inside its grids: a grid point's record is in the cache (written
    # atomically; ".tmp-" files are records being written), not at start-up.  stderr (the progress
    # bars) is drained meanwhile so the child never blocks on a full pipe.
    import selectors

    grids = tmp_path / "cache" / "validation"

    def finished_points():
        return [f for f in grids.glob("*/*.json") if not f.name.startswith(".")] if grids.is_dir() else []

    sel = selectors.DefaultSelector()
    sel.register(proc.stderr, selectors.EVENT_READ)
    seen, deadline = "", time.monotonic() + 600  # generous: a fresh clone compiles the kernels first
    while not finished_points() and proc.poll() is None and time.monotonic() < deadline:
        if sel.select(timeout=0.05):
            seen += os.read(proc.stderr.fileno(), 4096).decode(errors="replace")
    assert finished_points() and proc.poll() is None, f"no grid point finished while running:\n{seen[-2000:]}"
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=600)  # the point being computed finishes first (not cached)
    err = seen + err
    # 130, not -2: on a cold kernel cache (the compiled backend) the interrupt lands in numba's
    # compilation, where it can be swallowed (a ctypes callback of LLVM), wrapped, or pass through
    # an exec() of generated code (which makes a `python -m` process kill itself with SIGINT at
    # exit); see
    # validation/execution/interrupts.py and tests/test_rel24_resources.py for each path
    assert proc.returncode == 130, err[-2000:]
    last = [ln for ln in err.replace("\r", "\n").splitlines() if ln.strip()][-1]
    assert last == "vpfea validate: interrupted; finished results are cached, rerun to resume", err[-2000:]
    assert "Traceback" not in err and "Exception ignored" not in err
    assert not list(grids.glob("*/.tmp-*"))  # every record whole or absent


@pytest.mark.parametrize(
    "argv, flag, words",
    [
        (["static", "--subsegments", "1000000"], "--subsegments", "GB"),
        (["modes", "--model", "beam", "--elements-per-spacing", "10000000"], "--elements-per-spacing", "dofs"),
        (["static", "--model", "solid", "--mesh-size", "1e-6"], "--mesh-size", "tetrahedra"),
        (["dynamic", "--dt-out", "1e-9"], "--dt-out", "GB"),
        (["dynamic", "--period-tol", "1e-12"], "--period-tol", "steps"),
    ],
)
def test_absurd_resources_are_refused_with_the_estimate(capsys, monkeypatch, argv, flag, words):
    # the dynamics' step count is estimated from the lowest mode (a linearised solve, milliseconds)
    calls = _no_work(monkeypatch, keep=("solve_modes",) if argv[0] == "dynamic" else ())
    err = _fails(capsys, argv)
    assert flag in err and words in err and "limit" in err
    assert calls == []  # from the estimate, before any allocation or solve


def test_a_million_disks_are_refused(capsys, tmp_path):
    from vp_model import prototype, save_design

    path = save_design(prototype().with_segments(n_disks=500_000), tmp_path / "huge.toml")
    err = _fails(capsys, ["static", "--robot", str(path)])
    assert "1000000 disks" in err and "limit 1000" in err


def test_coarse_output_is_flagged(cli_json):
    _, d = cli_json("dynamic", "--t-end", "0.5", "--dt-out", "0.02")
    assert any("samples per period" in w for w in d["warnings"])
    _, ok = cli_json("dynamic", "--t-end", "0.05")
    assert ok["warnings"] == []


def test_defaults_with_a_cost_are_printed_with_the_reason(cli_json):
    _, d = cli_json("static", "--case", "rod11-30N", "--contact-model", "paper")
    assert (
        d["defaults"]["contact_regularization"]["value"] == 1e-3
        and "singular" in d["defaults"]["contact_regularization"]["reason"]
    )
    _, c = cli_json("static", "--case", "rod11-30N")
    assert c["defaults"]["contact_model"]["value"] == "coupled" and c["defaults"]["holes"]["value"] == "free"
    _, d = cli_json("static", "--case", "rod11-30N", "--contact-model", "paper", "--contact-regularization", "1e-6")
    assert "contact_regularization" not in d["defaults"]
    _, d = cli_json("dynamic", "--t-end", "0.02")
    assert d["defaults"]["method"]["value"] == "newmark"
    _, d = cli_json("static", "--model", "rods", "--tension", "1-1=5")
    assert d["defaults"]["holes"]["value"] == "free"


@pytest.mark.parametrize(
    "argv, words",
    [
        (["--contact-model", "paper", "--holes", "free"], "--holes free needs --contact-model coupled"),
        (["--contact-regularization", "1e-3"], "--contact-regularization applies to --contact-model paper"),
        (["--contact-model", "paper", "--rod-subsegments", "4"], "--rod-subsegments applies"),
    ],
)
def test_contact_flags_that_do_not_apply_are_refused(capsys, argv, words):
    err = _fails(capsys, ["static", "--tension", "1-1=5"] + argv)
    assert words in err


def test_unstable_linearisation_says_so(cli_json):
    """Rod 1-1 at 300 N (beyond the core spans' Euler load): negative omega^2 -> flagged, exit 1,
    never a '0.0000 Hz' mode with exit 0; a stable case is not flagged."""
    code, d = cli_json(
        "modes", "--tension", "1-1=300", "--mu", "0", "--n-modes", "3", "--contact-model", "paper", expect=1
    )
    assert d["unstable"] is True and min(d["unstable_omega2_rad2_s2"]) < 0
    _, ok = cli_json("modes", "--n-modes", "3", "--contact-model", "paper")
    assert ok["unstable"] is False and min(ok["frequencies_hz"]) > 1.0


def test_suspect_branches_are_flagged(cli_json):
    """The paper contact's answer for rod 2-1 at 10 N with gravity converges with sign-alternating
    contact forces (and a gravity response that points the wrong way): flagged; the coupled
    contact's answer for the same case is not."""
    _, paper = cli_json("static", "--tension", "2-1=10", "--contact-model", "paper", "--mu", "0")
    _, coupled = cli_json("static", "--tension", "2-1=10", "--mu", "0")
    assert paper["converged"] and paper["suspect_branch"] and "change sign" in paper["suspect_branch"][0]
    assert coupled["converged"] and coupled["suspect_branch"] == []


def test_sweep_jumps():
    from validation.diagnostics import sweep_jumps

    T = [5, 10, 15, 20, 25]
    smooth = [[0, 0, 0.24], [0.01, 0, 0.239], [0.02, 0, 0.238], [0.03, 0, 0.236], [0.04, 0, 0.233]]
    jump = [p[:] for p in smooth]
    jump[3][0] = -0.06
    jump[4][0] = -0.05
    assert sweep_jumps(T, smooth) == [] and sweep_jumps(T, jump) == [3]


def test_negative_stiffness_at_a_converged_solution_is_flagged(cli_json):
    """Rod 1-1 at 300 N converges (paper contact) to an equilibrium with negative tangent stiffness
    (two directions, the same instability vpfea modes reports); at 30 N the stiffness is positive."""
    _, bad = cli_json("static", "--tension", "1-1=300", "--contact-model", "paper", "--mu", "0")
    _, ok = cli_json("static", "--tension", "1-1=30", "--contact-model", "paper", "--mu", "0")
    assert bad["converged"] and any("negative tangent stiffness" in w for w in bad["suspect_branch"])
    assert ok["converged"] and not any("negative tangent stiffness" in w for w in ok["suspect_branch"])
