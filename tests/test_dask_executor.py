"""Grid points as Dask tasks: a LocalCluster and a real scheduler with two workers give the
serial results, in point order, each point cached once; dead workers are survived, failures
recorded, interrupted runs resumed; a scheduler that does not answer is a clear error."""

from __future__ import annotations

import argparse
import csv
import functools
import json
import os
import time

import pytest

pytest.importorskip("distributed")

from validation.bench.dask import DaskProcesses, counting_point, dying_point, free_port, sleep_point  # noqa: E402
from validation.cli.execution import add_execution_args, make_runner  # noqa: E402
from validation.execution.dask_executor import DaskExecutor  # noqa: E402
from validation.execution.runner import GridRunner  # noqa: E402

# timings and what depends on them: a warm-timed point records its first call, how many timed
# repeats fit its budget and where it ran (validation.metrics.warm_timed)
TIMING_KEYS = ("point_wall_time_s", "wall_time_s", "traceback", "first_call_s", "warm_up", "repeats", "timed_in")


def _strip(rec: dict) -> dict:
    return {k: v for k, v in rec.items() if k not in TIMING_KEYS}


def _args(*argv) -> argparse.Namespace:
    p = argparse.ArgumentParser()
    add_execution_args(p)
    return p.parse_args(list(argv))


def _records(cache_dir, study) -> list[dict]:
    return [json.loads(f.read_text()) for f in sorted((cache_dir / study).glob("*.json")) if not f.name.startswith(".")]


class _Bar:
    """A tqdm-like progress bar that calls ``hook(n_done)`` as points finish."""

    def __init__(self, hook):
        self.hook, self.n, self.closed = hook, 0, False

    def __call__(self, it, total=None, desc=None, leave=True):
        self.n, self.total = 0, total
        return self

    def update(self, n=1):
        self.n += n
        self.hook(self.n)

    def close(self):
        self.closed = True


@pytest.fixture(scope="module")
def local_cluster():
    """One LocalCluster of 2 workers for the module (dead workers are given up on after one
    retry, to keep the dying-point test short).  The VP's backend rule does not depend on a
    process's history (vp_model.backend), so the workers and this process run the same path."""
    ex = DaskExecutor(n_workers=2, allowed_failures=1)
    try:
        ex.connect()
        yield ex
    finally:
        ex.close()


def test_local_cluster_gives_the_serial_results_bit_for_bit(tmp_path, local_cluster):
    from validation.bench.dask import _realistic_grid

    pts, fn = _realistic_grid(1)
    pts = pts[:6]
    serial = GridRunner(tmp_path / "s", "fp").run("vp", pts, fn)
    r = GridRunner(tmp_path / "d", "fp", executor=local_cluster)
    par = r.run("vp", pts, fn)
    assert r.computed == 6 and not r.serial_grids
    assert [p["params"] for p in par] == pts
    assert [_strip(a) for a in serial] == [_strip(b) for b in par]
    # the client wrote the same records, byte for byte apart from the timings
    assert [_strip(a) for a in _records(tmp_path / "s", "vp")] == [_strip(b) for b in _records(tmp_path / "d", "vp")]


TIMING = ("time", "_s", "speed", "real_time", "rtf", "repeats", "timed_in")
#: columns decided by measured times (timed in this process in both runs, but a loaded machine
#: moves a cost ratio across the 25 % tie margin between any two runs, serial or not): the
#: selection's choice among models of similar cost, and the speed study's and the ladder's Pareto
#: flags (the ladder's flipped once in a parallel slow run: ('True', 'False') for one rung)
TIMING_DERIVED = {
    "ladder_ladder_summary.csv": ("pareto",),
    "selection_choices.csv": ("model", "level", "expected_error_pct", "dofs", "reference", "message"),
    "speed_pareto_f1_hz.csv": ("pareto",),
    "speed_pareto_tip_sag_mm.csv": ("pareto",),
    "speed_pareto_actuated_tip.csv": ("pareto", "timing"),
}


def _tables(out) -> dict:
    tabs = {}
    for f in sorted((out / "tables").glob("*.csv")):
        with open(f, newline="") as fh:
            rows = list(csv.DictReader(fh))
        drop = TIMING_DERIVED.get(f.name, ())
        tabs[f.name] = [
            {k: v for k, v in row.items() if not any(t in k.lower() for t in TIMING) and k not in drop} for row in rows
        ]
    return tabs


def _validate_same_tables(cli_json, tmp_path, monkeypatch, only: list[str], execution: list[str], described: str):
    # One backend rule (vp_model.backend: auto = numba wherever it is importable) in this
    # process and in the cluster's workers, so "same tables" can mean equal strings.
    sel = [a for s in only for a in ("--only", s)]
    _, s = cli_json(
        "validate", "--quick", "--no-render", "--out", str(tmp_path / "s"), "--cache", str(tmp_path / "cs"), *sel
    )
    _, p = cli_json(
        "validate",
        "--quick",
        "--no-render",
        "--out",
        str(tmp_path / "p"),
        "--cache",
        str(tmp_path / "cp"),
        *execution,
        *sel,
    )
    for name in s["studies"]:
        assert s["studies"][name]["points_computed"] == p["studies"][name]["points_computed"]
    ts, tp = _tables(tmp_path / "s"), _tables(tmp_path / "p")
    assert ts and ts.keys() == tp.keys()
    differ = {}
    for name in ts:
        if ts[name] != tp[name]:
            rows = [(a, b) for a, b in zip(ts[name], tp[name]) if a != b]
            differ[name] = {k: (a[k], b[k]) for a, b in rows[:1] for k in a if a[k] != b.get(k)}
    assert not differ, differ
    assert described in (tmp_path / "p" / "report.md").read_text()


def test_validate_workers_2_on_a_local_cluster_has_the_serial_tables(cli_json, tmp_path, monkeypatch, local_cluster):
    """The friction study through ``--scheduler`` on the module's LocalCluster of 2 workers (started
    once, its workers' kernels loaded by the first test: with a cluster of its own this test took
    20 s against 8.5 s, side by side on a loaded 2-core machine), every grid on it (an external
    scheduler takes one-point grids too); ``--workers 2``, which starts a LocalCluster of its own,
    is the slow full-report test below, the Ctrl-C test at the end and the test after this one."""
    address = local_cluster.connect().scheduler.address
    _validate_same_tables(
        cli_json,
        tmp_path,
        monkeypatch,
        ["friction"],
        ["--scheduler", address],
        f"as Dask tasks on the scheduler at {address}",
    )


def test_validate_workers_2_is_a_local_cluster_of_2_workers(tmp_path):
    """``--workers 2`` (no scheduler) is the Dask executor starting a LocalCluster of 2 workers at its
    first parallel grid (not here: describing the runner starts nothing)."""
    from validation.execution.dask_executor import DaskExecutor

    with make_runner(_args("--workers", "2"), tmp_path / "cache", "fp") as r:
        assert isinstance(r.executor, DaskExecutor) and r.executor.address is None and r.executor.cluster is None
        assert r.executor.n_workers == 2
        assert r.describe() == "as Dask tasks on a LocalCluster of 2 worker processes"
        assert r.executor.cluster is None


def test_timed_and_memory_heavy_grids_are_placed_as_declared(tmp_path, local_cluster):
    from validation.bench.dask import trivial_point

    r = GridRunner(tmp_path, "fp", executor=local_cluster)
    pts = [{"x": i} for i in range(4)]
    r.run("timed", pts, trivial_point, desc="timed", serial=True)
    assert r.serial_grids == [("timed", "timed", "marked serial")]  # timings taken in the client
    # the LocalCluster's workers declare MEMORY_GB (their memory limit): 1 GB points are tasks
    assert [o["y"] for o in r.run("heavy", pts, trivial_point, memory_gb=1.0)] == [0, 1, 4, 9]
    assert len(r.serial_grids) == 1
    # more than any worker declares: in the client, never a task that waits forever
    assert [o["y"] for o in r.run("huge", pts, trivial_point, memory_gb=1e6)] == [0, 1, 4, 9]
    assert r.serial_grids[-1][0] == "huge" and "MEMORY_GB" in r.serial_grids[-1][2]


def test_failing_points_are_recorded_and_dead_workers_never_lose_a_point(tmp_path, local_cluster):
    r = GridRunner(tmp_path, "fp", executor=local_cluster)
    pts = [{"x": i, "fail": i == 2} for i in range(5)]
    out = r.run("fails", pts, functools.partial(sleep_point, delay=0.01))
    assert out[2]["error"] == "RuntimeError: point 2 fails on purpose"  # recorded as data, cached
    assert [o.get("y") for o in out] == [0, 1, None, 9, 16]
    assert len(_records(tmp_path, "fails")) == 5
    # a point whose worker dies every time: KilledWorker, recorded, not cached (a rerun retries it).
    # A point queued on the dying worker may be blamed too: then it is recorded the same way.
    pts = [{"x": i, "die": i == 1} for i in range(4)]
    out = r.run("dies", pts, dying_point)
    assert [o["params"] for o in out] == pts  # none missing
    assert out[1]["lost"] and "KilledWorker" in out[1]["error"]
    ok = [o["params"]["x"] for o in out if "error" not in o]
    assert all(o["y"] == o["params"]["x"] ** 2 for o in out if "error" not in o)
    assert all(o["lost"] for o in out if "error" in o)
    assert r.total_lost == 4 - len(ok)
    assert sorted(rec["params"]["x"] for rec in _records(tmp_path, "dies")) == sorted(ok)
    out = r.run("dies", [dict(p, die=False) for p in pts], dying_point)  # the rerun fills the gaps
    assert (r.loaded, r.computed) == (len(ok), 4 - len(ok))
    assert [o.get("y") for o in out] == [0, 1, 4, 9], [o.get("error") for o in out]


def test_an_interrupted_dask_run_resumes_without_recomputing(tmp_path, local_cluster):
    log = tmp_path / "log"
    log.mkdir()
    pts = [{"x": i} for i in range(10)]
    fn = functools.partial(counting_point, log_dir=str(log), delay=0.2)

    def interrupt(n):
        if n >= 3:
            raise KeyboardInterrupt

    r = GridRunner(tmp_path / "c", "fp", progress=_Bar(interrupt), executor=local_cluster)
    with pytest.raises(KeyboardInterrupt):
        r.run("int", pts, fn)
    done = {rec["params"]["x"] for rec in _records(tmp_path / "c", "int")}
    assert 3 <= len(done) < 10
    # a finished point left its log file before its result came back, and nothing runs a point
    # twice here (no worker dies): each finished point has exactly one, now and after the resume
    # (cancelled tasks still running on a worker are unfinished points: they may log later)
    once = {x: 1 for x in done}
    assert {x: len(list(log.glob(f"x{x}-*"))) for x in done} == once
    # the same keys submitted again before the scheduler has processed the interrupted run's
    # cancellation come back "cancelled": wait until neither the client nor the scheduler holds
    # a task of this grid any more (a state, not a fixed sleep)
    client = local_cluster.connect()

    def held():
        on_scheduler = client.run_on_scheduler(lambda dask_scheduler: [str(k) for k in dask_scheduler.tasks])
        return [k for k in list(client.futures) + on_scheduler if "int" in str(k)]

    deadline = time.monotonic() + 60
    while held() and time.monotonic() < deadline:
        time.sleep(0.01)
    assert not held(), held()
    # resumed on the cluster: only the missing points run
    r2 = GridRunner(tmp_path / "c", "fp", executor=local_cluster)
    out = r2.run("int", pts, fn)
    assert (r2.loaded, r2.computed) == (len(done), 10 - len(done))
    assert {x: len(list(log.glob(f"x{x}-*"))) for x in done} == once  # finished points not rerun
    assert [o["y"] for o in out] == [x * x for x in range(10)]
    # and the same cache serves a serial run (another machine, another executor)
    r3 = GridRunner(tmp_path / "c", "fp")
    r3.run("int", pts, fn)
    assert (r3.loaded, r3.computed) == (10, 0)


def test_scheduler_with_two_workers_survives_a_killed_worker(tmp_path):
    log = tmp_path / "log"
    log.mkdir()
    # 8 points of 0.2 s: the kill comes after 3 finished, while both workers are inside a point
    # (12 points of 0.3 s took 2 s longer for the same checks)
    n_pts = 8
    pts = [{"x": i} for i in range(n_pts)]
    fn = functools.partial(counting_point, log_dir=str(log), delay=0.2)
    with DaskProcesses(n_workers=2) as procs:
        killed = []

        def kill_midway(n):
            if n == 3 and not killed:
                procs.kill_worker(0)
                killed.append(n)

        with make_runner(
            _args("--scheduler", procs.address), tmp_path / "cache", "fp", progress=_Bar(kill_midway)
        ) as r:
            assert r.describe() == f"as Dask tasks on the scheduler at {procs.address}"
            out = r.run("sweep", pts, fn)
            assert killed and procs.workers[0].poll() is not None
            assert procs.workers[1].poll() is None
            # the external workers declare no MEMORY_GB: a memory-heavy grid runs in the client
            heavy = r.run("heavy", pts[:3], fn, memory_gb=1.0)
            assert [o["y"] for o in heavy] == [0, 1, 4] and r.serial_grids[-1][0] == "heavy"
    assert [o["params"] for o in out] == pts
    assert all("error" not in o for o in out), [o.get("error") for o in out]
    assert [o["y"] for o in out] == [x * x for x in range(n_pts)]
    recs = _records(tmp_path / "cache", "sweep")
    assert sorted(rec["params"]["x"] for rec in recs) == list(range(n_pts))  # each point once
    assert not list((tmp_path / "cache" / "sweep").glob(".tmp-*"))
    # a point the dead worker was running was computed again elsewhere (or a result it held)
    computed = len(list(log.iterdir())) - 3
    assert n_pts <= computed <= n_pts + 2


def test_bad_execution_flags_are_clear_errors(capsys, tmp_path, monkeypatch):
    from validation.cli import main

    ran = []
    monkeypatch.setattr(GridRunner, "run", lambda self, *a, **k: ran.append(a) or pytest.fail("a grid ran"))
    port = free_port()  # nothing listens there
    for argv, words in (
        (
            ["--scheduler", f"tcp://127.0.0.1:{port}", "--scheduler-timeout", "1"],
            ["--scheduler", "no Dask scheduler answered", "within 1 s"],
        ),
        (["--scheduler", "nonsense"], ["--scheduler", "not a scheduler address"]),
        (["--scheduler", "tcp://127.0.0.1:1", "--workers", "2"], ["--workers", "--scheduler"]),
        (["--executor", "serial", "--workers", "2"], ["--executor serial"]),
        (["--workers", "0"], ["--workers", ">= 1"]),
    ):
        with pytest.raises(SystemExit) as exc:
            main(["validate", "--quick", "--out", str(tmp_path / "o"), *argv])
        err = capsys.readouterr().err
        assert exc.value.code == 2, err
        assert "Traceback" not in err and all(w in err for w in words), err
    assert ran == [] and not (tmp_path / "o" / "report.md").exists()  # refused before any point


@pytest.mark.slow
def test_full_quick_validate_workers_2_has_the_serial_tables(cli_json, tmp_path, monkeypatch):
    _validate_same_tables(
        cli_json,
        tmp_path,
        monkeypatch,
        [],
        ["--workers", "2"],
        "as Dask tasks on a LocalCluster of 2 worker processes",
    )


@pytest.mark.skipif(not hasattr(__import__("signal"), "SIGINT") or os.name != "posix", reason="POSIX signals")
def test_ctrl_c_on_a_local_cluster_keeps_finished_points_and_exits_130(tmp_path):
    import signal
    import subprocess
    import sys

    # the numpy backend (the client's and, inherited, the workers'): the first record then waits
    # for no numba import and kernel loading in three processes (compilation on a fresh clone),
    # and a friction point takes about 0.4 s there, so the grid is still running at the signal
    env = dict(os.environ, MPLBACKEND="Agg", VPFEA_CACHE=str(tmp_path / "cache"), VPFEA_BACKEND="numpy")
    grid = tmp_path / "cache" / "validation" / "friction"
    errfile = tmp_path / "stderr.txt"

    def records():  # finished records (pathlib's "*" also matches the .tmp- files being written)
        return [f for f in grid.glob("*.json") if not f.name.startswith(".")]

    with open(errfile, "w") as err_fh:
        proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "validation.cli",
                "validate",
                "--quick",
                "--only",
                "friction",
                "--no-render",
                "--workers",
                "2",
                "--out",
                str(tmp_path / "r"),
            ],
            stdout=subprocess.DEVNULL,
            stderr=err_fh,
            text=True,
            env=env,
        )
        try:
            deadline = time.monotonic() + 600  # generous: workers may compile the kernels first
            while not records() and time.monotonic() < deadline:
                try:
                    proc.wait(timeout=0.05)  # poll; returns at once if the run ended
                    break
                except subprocess.TimeoutExpired:
                    pass
            assert records() and proc.poll() is None, f"no point finished while running: {errfile.read_text()[-2000:]}"
            proc.send_signal(signal.SIGINT)  # mid-grid: points have finished on the cluster
            proc.wait(timeout=60)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    err = errfile.read_text()
    assert proc.returncode == 130, err[-2000:]
    assert "Traceback" not in err and "rerun to resume" in err, err[-2000:]
    assert 1 <= len(records()) < 38
    assert not list(grid.glob(".tmp-*"))
