"""Issue 24, security/data, unbounded resources, interrupts: atomic mesh output that follows no
planted link, output directories that are vpfea's own, cost estimates before the work, and
Ctrl-C/SIGTERM ending in one line and exit 130/143 whatever the work was doing."""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from validation.cli import main

ROOT = Path(__file__).resolve().parents[1]
POSIX = pytest.mark.skipif(os.name != "posix", reason="POSIX signals and symbolic links")


def _exit(capsys, argv, code=2):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    err = capsys.readouterr().err
    assert exc.value.code == code, err
    assert "Traceback" not in err
    return err


def _never(monkeypatch, target: str) -> list:
    """Replace ``module.attr`` by a function that records that the work started."""
    import importlib

    calls: list = []
    mod, name = target.rsplit(".", 1)

    def fail(*a, **k):
        calls.append(target)
        raise AssertionError(f"{target} ran before the refusal")

    monkeypatch.setattr(importlib.import_module(mod), name, fail)
    return calls


# --- interrupts: a wrapper module run as `python -m` (the path of the flaky test) -------------

_WRAPPER = """
import atexit, os, signal, sys
import validation.cli.{command} as cmd

def run(args):
{body}

cmd.run = run
from validation.cli import main
sys.exit(main())
"""


def _run_wrapped(tmp_path, body: str, command: str = "static", setup: str = "") -> subprocess.CompletedProcess:
    """``python -m wrapper COMMAND`` whose handler is ``body`` (the real main, argv from the
    command line as for ``vpfea``); the interrupt is raised by the body itself (os.kill), so
    nothing depends on timing."""
    src = _WRAPPER.format(command=command, body=textwrap.indent(textwrap.dedent(body), "    "))
    (tmp_path / "wrapper_mod.py").write_text(setup + src)
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
    return subprocess.run(
        [sys.executable, "-m", "wrapper_mod", command],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )


def _one_line(proc, code: int, word: str) -> None:
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert proc.returncode == code, proc.stderr[-2000:]
    assert lines == [f"vpfea static: {word}; finished results are cached, rerun to resume"], proc.stderr[-2000:]


@POSIX
def test_sigint_inside_exec_of_generated_code_exits_130_not_by_the_signal(tmp_path):
    # numba (and dataclasses) exec generated source; CPython marks a plain KeyboardInterrupt that
    # ends such an exec as "unhandled" even if it is caught later, and a `python -m` process then
    # kills itself with SIGINT at exit (return code -2): the flaky test's failure
    proc = _run_wrapped(
        tmp_path, 'exec("import os, signal\\nos.kill(os.getpid(), signal.SIGINT)\\nwhile True:\\n    pass")'
    )
    _one_line(proc, 130, "interrupted")


@POSIX
def test_sigterm_is_one_line_and_exit_143(tmp_path):
    proc = _run_wrapped(tmp_path, "os.kill(os.getpid(), signal.SIGTERM)\nwhile True:\n    pass")
    _one_line(proc, 143, "terminated")


@POSIX
def test_a_swallowed_interrupt_still_exits_130(tmp_path):
    # a ctypes callback of LLVM (numba's object cache) drops the KeyboardInterrupt raised in it
    body = """
    try:
        os.kill(os.getpid(), signal.SIGINT)
        while True:
            pass
    except KeyboardInterrupt:
        pass  # swallowed, as by 'Exception ignored on calling ctypes callback function'
    return 0
    """
    _one_line(_run_wrapped(tmp_path, body), 130, "interrupted")


@POSIX
def test_an_interrupt_inside_a_callback_from_c_is_one_line_and_130(tmp_path):
    # the path measured on a cold kernel cache: LLVM calls numba's object-cache notifier through
    # ctypes; a Ctrl-C landing there is printed as "Exception ignored on calling ctypes callback
    # function" with a traceback and dropped, and the run went on
    body = """
    import ctypes

    def notify():
        os.kill(os.getpid(), signal.SIGINT)
        for _ in range(10**7):
            pass

    ctypes.CFUNCTYPE(None)(notify)()
    return 0
    """
    _one_line(_run_wrapped(tmp_path, body), 130, "interrupted")


@POSIX
def test_an_interrupt_that_comes_back_as_another_error_exits_130(tmp_path):
    # a compilation cut short: numba then fails with "RuntimeError: no compiled object yet"
    body = """
    try:
        os.kill(os.getpid(), signal.SIGINT)
        while True:
            pass
    except KeyboardInterrupt:
        pass
    raise RuntimeError("no compiled object yet for <Library 'planar_residual'>")
    """
    _one_line(_run_wrapped(tmp_path, body), 130, "interrupted")


@POSIX
def test_a_second_signal_during_the_exit_changes_nothing(tmp_path):
    # an impatient second Ctrl-C while the process shuts down (atexit: Dask, tqdm)
    setup = (
        "import atexit, os, signal\n"
        "atexit.register(lambda: [os.kill(os.getpid(), s) for s in (signal.SIGINT, signal.SIGTERM)])\n"
    )
    proc = _run_wrapped(tmp_path, "os.kill(os.getpid(), signal.SIGINT)\nwhile True:\n    pass", setup=setup)
    _one_line(proc, 130, "interrupted")


def test_a_point_computed_while_an_interrupt_was_pending_is_not_cached(tmp_path):
    from validation.execution import interrupts
    from validation.execution.runner import GridRunner

    done = []

    def point(p):
        if p["x"] == 1:
            try:
                signal.raise_signal(signal.SIGINT)  # delivered to the handler at once
            except KeyboardInterrupt:
                pass  # swallowed by a library
        done.append(p["x"])
        return {"y": 2 * p["x"]}

    with interrupts.handle_signals(), GridRunner(tmp_path, "fp") as r:
        with pytest.raises(interrupts.Interrupted):
            r.run("s", [{"x": 0}, {"x": 1}, {"x": 2}], point)
    assert done == [0, 1]  # stopped after the point that saw the signal, before the next one
    cached = sorted(tmp_path.glob("s/*.json"))
    assert len(cached) == 1 and '"y": 0' in cached[0].read_text()
    assert interrupts.requested() is None  # the record is cleared when the block ends


def test_an_error_after_a_signal_is_an_interrupt_not_a_failed_point():
    from validation.execution import interrupts
    from validation.execution.executors import call_point

    def point(p):
        try:
            signal.raise_signal(signal.SIGTERM)
        except KeyboardInterrupt:
            pass
        raise RuntimeError("state left half-done by the interrupt")

    with interrupts.handle_signals():
        with pytest.raises(interrupts.Terminated):
            call_point(point, {})
    assert "RuntimeError: boom" in call_point(_boom, {})["error"]  # outside a command: a failure is data


def _boom(p):
    raise RuntimeError("boom")


def test_deferred_signals_are_delivered_when_the_block_ends():
    from validation.execution import interrupts

    seen = []
    with interrupts.handle_signals():
        with pytest.raises(interrupts.Terminated):
            with interrupts.sigint_deferred():
                signal.raise_signal(signal.SIGTERM)
                seen.append("block finished")
    assert seen == ["block finished"]
    # outside a command: the default Ctrl-C (installed here: an imported library, e.g. dask_jobqueue's
    # runner, may have replaced the process's SIGINT handler in an earlier test)
    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt):
            with interrupts.sigint_deferred():
                signal.raise_signal(signal.SIGINT)
    finally:
        signal.signal(signal.SIGINT, old)


# --- Dask -------------------------------------------------------------------------------------


def _double(p):
    return {"y": 2 * p["x"]}


def test_resubmitting_dask_points_right_after_an_abort_computes_them():
    pytest.importorskip("distributed")
    from validation.execution.dask_executor import DaskExecutor

    ex = DaskExecutor(n_workers=1)
    try:
        jobs = [(i, f"vpfea-race-{i}", _double, {"x": i}) for i in range(5)]
        it = ex.run(jobs)
        first = next(it)  # a Ctrl-C after the first point: the runner aborts the rest
        it.close()
        ex.abort()
        again = dict(ex.run(jobs))  # resubmitted at once (an in-process rerun)
    finally:
        ex.close()
    assert isinstance(first[1], dict)
    assert {k: (v.get("y") if isinstance(v, dict) else repr(v)) for k, v in again.items()} == {
        i: 2 * i for i in range(5)
    }


_GROUP_SCRIPT = """
import os, sys
from pathlib import Path

def point(p):
    import time
    Path(p["started"]).write_text(str(os.getpid()))
    t0 = time.monotonic()
    while not Path(p["gate"]).exists() and time.monotonic() - t0 < 120:  # polls for the test's gate
        time.sleep(0.01)
    return {"x": p["x"]}

def run(args):
    from validation.execution.dask_executor import DaskExecutor
    from validation.execution.runner import GridRunner

    d = Path(os.environ["GROUP_DIR"])
    pts = [{"x": i, "started": str(d / f"started-{i}"), "gate": str(d / f"gate-{i}")} for i in range(4)]
    with GridRunner(d / "cache", "fp", executor=DaskExecutor(n_workers=2)) as r:
        r.run("g", pts, point)
    return 0

if __name__ == "__main__":  # the workers' spawn imports this module again
    import validation.cli.static as cmd

    cmd.run = run
    from validation.cli import main

    sys.exit(main())
"""


@POSIX
@pytest.mark.slow
def test_ctrl_c_to_the_process_group_of_a_local_cluster_is_one_line(tmp_path):
    """A terminal's Ctrl-C reaches the client and the LocalCluster's workers.  The workers ignore
    it (the client stops them; a worker taking it would print its event loop's traceback): a
    SIGINT sent to the two busy workers alone leaves them computing, and the Ctrl-C of the whole
    process group then ends in the one line and 130."""
    pytest.importorskip("distributed")
    import time

    (tmp_path / "group_mod.py").write_text(_GROUP_SCRIPT)
    env = dict(os.environ, PYTHONPATH=str(ROOT), GROUP_DIR=str(tmp_path))
    proc = subprocess.Popen(
        [sys.executable, "-m", "group_mod", "static"],
        cwd=tmp_path,
        stderr=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
        text=True,
        env=env,
        start_new_session=True,
    )

    def wait_for(*names):
        deadline = time.monotonic() + 300  # generous: starting a cluster on a loaded machine
        while time.monotonic() < deadline and proc.poll() is None:
            if all((tmp_path / n).is_file() and (tmp_path / n).read_text() for n in names):
                return [int((tmp_path / n).read_text()) for n in names]
            try:
                proc.wait(timeout=0.05)
            except subprocess.TimeoutExpired:
                pass
        raise AssertionError(f"{names} never started: {proc.stderr.read()[-3000:] if proc.poll() is not None else ''}")

    try:
        workers = wait_for("started-0", "started-1")
        assert len(set(workers)) == 2 and os.getpid() not in workers
        for pid in workers:
            os.kill(pid, signal.SIGINT)  # the workers' share of a terminal's Ctrl-C
        (tmp_path / "gate-0").touch()
        (tmp_path / "gate-1").touch()
        assert set(wait_for("started-2", "started-3")) == set(workers)  # the same processes: alive
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert proc.returncode == 130, err[-3000:]
    assert lines == ["vpfea static: interrupted; finished results are cached, rerun to resume"], err[-3000:]
    assert len(list((tmp_path / "cache" / "g").glob("*.json"))) == 2  # points 0 and 1 were kept


# --- mesh output: atomic, never through a planted link ----------------------------------------


def _tiny_solid_mesh():
    import numpy as np
    from skfem import MeshTet1

    from meshes.io import SolidMesh

    m = MeshTet1()
    return SolidMesh(m, {"core": np.arange(m.t.shape[1])}, {}, 1, {})


@POSIX
def test_mesh_out_writes_atomically_and_follows_no_planted_link(tmp_path, monkeypatch, capsys):
    pytest.importorskip("meshio")
    from meshes.io import write_msh

    cached = write_msh(_tiny_solid_mesh(), tmp_path / "cached.msh")
    sm = _tiny_solid_mesh()
    sm.info.update(path=str(cached), cached=True)
    monkeypatch.setattr("meshes.cache.get_mesh", lambda *a, **k: sm)
    out = tmp_path / "out"
    out.mkdir()
    (out / "m.msh.tmp").symlink_to(tmp_path / "victim")  # the old predictable temporary name
    (out / "link.msh").symlink_to(tmp_path / "victim2")
    for name in ("m.msh", "link.msh"):
        assert main(["mesh", "--out", str(out / name), "--json"]) == 0
        assert (out / name).read_bytes() == cached.read_bytes() and not (out / name).is_symlink()
    assert not (tmp_path / "victim").exists() and not (tmp_path / "victim2").exists()
    assert os.readlink(out / "m.msh.tmp") == str(tmp_path / "victim")
    assert sorted(p.name for p in out.iterdir()) == ["link.msh", "m.msh", "m.msh.tmp"]  # no temporary left
    umask = os.umask(0)
    os.umask(umask)
    assert (out / "m.msh").stat().st_mode & 0o777 == 0o666 & ~umask  # as a plain open() would make it
    # another file of the user's in the way: refused without --force
    (out / "notes.msh").write_text("my notes")
    capsys.readouterr()
    err = _exit(capsys, ["mesh", "--out", str(out / "notes.msh")])
    assert "--out" in err and "--force" in err and (out / "notes.msh").read_text() == "my notes"
    assert main(["mesh", "--out", str(out / "notes.msh"), "--force", "--json"]) == 0
    assert (out / "notes.msh").read_bytes() == cached.read_bytes()


def test_an_interrupted_write_leaves_the_old_file_and_no_temporary(tmp_path):
    from meshes.io import atomic_output

    target = tmp_path / "m.msh"
    target.write_text("old")
    with pytest.raises(KeyboardInterrupt):
        with atomic_output(target) as tmp:
            Path(tmp).write_text("half")
            raise KeyboardInterrupt
    assert target.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["m.msh"]


@POSIX
def test_vtu_export_and_mesh_checksum_follow_no_planted_link(tmp_path):
    """The other writers of the class: export_vtu's and the cache checksum's temporary names
    were predictable too (``FILE.tmp.vtu``, ``KEY.msh.sha256.tmp``)."""
    pytest.importorskip("meshio")
    from meshes.cache import _write_checksum
    from meshes.io import export_vtu, write_msh

    (tmp_path / "r.vtu.tmp.vtu").symlink_to(tmp_path / "victim")
    export_vtu(tmp_path / "r.vtu", _tiny_solid_mesh())
    msh = write_msh(_tiny_solid_mesh(), tmp_path / "k.msh")
    (tmp_path / "k.msh.sha256.tmp").symlink_to(tmp_path / "victim2")
    _write_checksum(msh)
    import hashlib

    assert (tmp_path / "k.msh.sha256").read_text() == hashlib.sha256(msh.read_bytes()).hexdigest()
    assert (tmp_path / "r.vtu").read_bytes().lstrip().startswith(b"<")
    assert not (tmp_path / "victim").exists() and not (tmp_path / "victim2").exists()


# --- output directories that are not vpfea's -------------------------------------------------


@pytest.mark.parametrize("command", ["validate", "sweep"])
def test_out_dir_with_the_users_files_is_refused_before_any_work(capsys, tmp_path, monkeypatch, command):
    calls = _never(monkeypatch, "validation.report.build_report") + _never(monkeypatch, "validation.sweep.run_sweep")
    d = tmp_path / "docs"
    d.mkdir()
    (d / "report.md").write_text("my own report")
    argv = [command, "--quick", "--out", str(d), "--cache", str(tmp_path / "c")]
    err = _exit(capsys, argv)
    assert "--out" in err and "report.md" in err and "--force" in err
    assert calls == [] and (d / "report.md").read_text() == "my own report"


def test_out_dir_claims(tmp_path):
    from validation.cli.common import CLIError
    from validation.cli.validate import OUTPUT_MARKER, claim_output_dir

    new = claim_output_dir(tmp_path / "new", "--out", "validate")
    assert (new / OUTPUT_MARKER).is_file()
    (new / "report.md").write_text("ours")
    claim_output_dir(new, "--out", "validate")  # vpfea's own directory: reused
    empty = tmp_path / "empty"
    empty.mkdir()
    claim_output_dir(empty, "--out", "sweep")
    theirs = tmp_path / "theirs"
    theirs.mkdir()
    (theirs / "thesis.tex").write_text("x")
    with pytest.raises(CLIError, match="thesis.tex"):
        claim_output_dir(theirs, "--out", "validate")
    claim_output_dir(theirs, "--out", "validate", force=True)
    assert (theirs / OUTPUT_MARKER).is_file() and (theirs / "thesis.tex").read_text() == "x"


# --- estimates before the work ----------------------------------------------------------------


def test_mesh_size_guard_refuses_and_announces_before_gmsh(capsys, monkeypatch, tmp_path):
    calls = _never(monkeypatch, "meshes.cache.get_mesh")
    err = _exit(capsys, ["mesh", "--mesh-size", "1e-6", "--out", str(tmp_path / "m.msh")])
    assert "--mesh-size" in err and "tetrahedra" in err and "limit" in err
    err = _exit(capsys, ["mesh", "--disk-layers", "100000", "--out", str(tmp_path / "m.msh")])
    assert "--disk-layers" in err and "tetrahedra" in err
    assert calls == []


def test_big_mesh_is_announced_with_its_estimate(monkeypatch):
    from meshes.params import MeshParams
    from vp_model.design import prototype

    from validation.cli import limits

    with pytest.warns(RuntimeWarning, match=r"about 2\.\de\+06 tetrahedra"):
        limits.check_solid(prototype(), MeshParams(element_length_m=1e-5))


@pytest.mark.parametrize(
    "kw, measured",
    [
        ({}, 34_713),
        ({"rods": "bonded"}, 83_151),
        ({"element_length_m": 0.0012}, 45_081),
        ({"circumferential": 36}, 61_572),
        ({"disk_size_m": 0.002}, 41_328),
        ({"route": "free"}, 118_005),
    ],
)
def test_mesh_estimate_against_measured_meshes(kw, measured):
    """The tetrahedra gmsh made for the prototype (vpfea mesh, Dec 2026) against the estimate."""
    from meshes.params import MeshParams
    from vp_model.design import prototype

    from validation.cli.limits import solid_element_estimate

    assert solid_element_estimate(prototype(), MeshParams(**kw)) == pytest.approx(measured, rel=0.15)


def test_vp_unknowns_against_the_solvers_counts():
    """The unknowns the coupled statics reported (dofs of `vpfea static --json`) for the prototype
    at --subsegments 2 and 64 and for designs of 16 and 128 disks."""
    from vp_model.design import prototype

    from validation.cli.limits import vp_unknowns

    p = prototype()
    assert vp_unknowns(p, 2) == 188 and vp_unknowns(p, 64) == 3660
    assert vp_unknowns(p.with_segments(n_disks=8), 1) == pytest.approx(260, rel=0.05)
    assert vp_unknowns(p.with_segments(n_disks=64), 1) == pytest.approx(2052, rel=0.05)
    assert vp_unknowns(p, 32, contact="paper") == 256


def _stub_handler(monkeypatch, command: str) -> list:
    import importlib

    ran: list = []
    monkeypatch.setattr(importlib.import_module(f"validation.cli.{command}"), "run", lambda args: ran.append(1) or 0)
    return ran


def test_subsegments_too_big_for_this_machine_are_refused_with_the_value_that_fits(capsys, monkeypatch):
    ran = _stub_handler(monkeypatch, "modes")
    monkeypatch.setattr("validation.execution.executors.physical_memory_gb", lambda: 24.0)
    err = _exit(capsys, ["modes", "--subsegments", "64"])
    assert "--subsegments 64" in err and "GB" in err and "this machine has 24 GB" in err
    assert "use --subsegments" in err and "or fewer" in err and ran == []
    fits = int(err.split("use --subsegments ")[1].split()[0])
    from vp_model.design import prototype

    from validation.cli.limits import vp_cost

    assert vp_cost("modes", prototype(), fits)[2] <= 0.8 * 24 < vp_cost("modes", prototype(), fits + 1)[2]


def test_slow_subsegments_are_announced_and_run(capsys, monkeypatch):
    ran = _stub_handler(monkeypatch, "static")
    monkeypatch.setattr("validation.execution.executors.physical_memory_gb", lambda: 64.0)
    assert main(["static", "--subsegments", "256"]) == 0 and ran == [1]
    err = capsys.readouterr().err
    assert "warning" in err and "256 subsegment" in err and "min" in err and "GB" in err
    assert main(["static"]) == 0  # the default: nothing to announce
    assert "warning" not in capsys.readouterr().err


def test_a_1000_disk_design_is_estimated_first(capsys, monkeypatch, tmp_path):
    from vp_model import prototype, save_design

    path = save_design(prototype().with_segments(n_disks=500), tmp_path / "long.toml")
    monkeypatch.setattr("validation.execution.executors.physical_memory_gb", lambda: 24.0)
    ran = _stub_handler(monkeypatch, "modes")
    err = _exit(capsys, ["modes", "--robot", str(path)])
    assert "1000 disks" in err and "--robot" in err and "GB" in err and ran == []
    ran = _stub_handler(monkeypatch, "static")
    assert main(["static", "--robot", str(path)]) == 0 and ran == [1]
    assert "1000 disks" in capsys.readouterr().err  # about 10 minutes: announced


def test_friction_iterations_beyond_the_bound_are_refused_before_work(capsys, monkeypatch):
    from validation.registry import ModelSpec

    monkeypatch.setattr(ModelSpec, "solve_static", lambda *a, **k: pytest.fail("solved"))
    err = _exit(capsys, ["static", "--contact-model", "paper", "--friction-iterations", "100000000"])
    assert "--friction-iterations" in err and "100000000" in err


def test_more_workers_than_cores_are_announced_and_absurd_counts_refused(monkeypatch):
    from validation.cli import execution
    from validation.cli.common import CLIError

    monkeypatch.setattr(execution, "available_cores", lambda: 2)
    monkeypatch.setattr("validation.execution.executors.physical_memory_gb", lambda: 16.0)
    with pytest.warns(RuntimeWarning, match="--workers 16 on 2 core"):
        ex = execution.make_executor(argparse.Namespace(workers=16, scheduler=None, executor="processes"))
    ex.close()
    with pytest.raises(CLIError, match=r"--workers 100000: .* GB"):
        execution.make_executor(argparse.Namespace(workers=100000, scheduler=None, executor="processes"))
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        execution.make_executor(argparse.Namespace(workers=2, scheduler=None, executor="processes")).close()


def test_sweep_design_count_is_bounded_and_long_sweeps_announced(capsys, monkeypatch, tmp_path):
    calls = _never(monkeypatch, "validation.sweep.run_sweep")
    base = ["sweep", "--out", str(tmp_path / "o"), "--cache", str(tmp_path / "c"), "--workers", "1"]
    err = _exit(capsys, [*base, "--designs", "1000000"])
    assert "--designs 1000000" in err and "limit" in err and "worker-hours" in err and calls == []
    with pytest.raises(AssertionError, match="before the refusal"):
        main([*base, "--designs", "2000"])
    assert "--designs 2000: about 13 worker-hours" in capsys.readouterr().err
