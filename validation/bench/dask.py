"""Benchmark of the grid executors: ``python -m validation.bench dask [options]``.

Runs a trivial grid (a point that squares a number), two realistic ones from the actuated
study's quick grid (its VP static solves, every scene x VP variant, three copies; and its
rods-reference solves, every scene x free/tied holes) and a grid of 0.1 s sleeps (ideal
scaling: what the machinery allows when points take time and the cores are not the limit)
through the
:class:`~validation.execution.runner.GridRunner` with each executor: serial, a process pool of
2, a Dask LocalCluster of 2 workers, and an external ``dask scheduler`` with two
``dask worker --nthreads 1`` processes on 127.0.0.1.  Each run writes a fresh cache (the
client writes every record, as in a real run).  Prints one table: start-up time of the
executor, points per second on each grid, the median round trip of one no-op point sent
alone (the per-task overhead a single point pays), and the throughput overhead per task on
the trivial grid (wall x workers / points: what a point costs beyond its computation when
the workers are kept busy).

:class:`DaskProcesses` (a scheduler and N workers as subprocesses on 127.0.0.1, always
killed on exit) is shared with the tests.
"""

from __future__ import annotations

import argparse
import functools
import os
import platform
import shutil
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


# --- point functions (module level: picklable, importable by every worker) ---------------------


def trivial_point(p: dict) -> dict:
    return {"y": p["x"] * p["x"]}


def sleep_point(p: dict, delay: float = 0.1) -> dict:
    """Sleeps ``delay`` s (``p["fail"]`` true: raises, to test failure records)."""
    time.sleep(delay)
    if p.get("fail"):
        raise RuntimeError(f"point {p['x']} fails on purpose")
    return {"y": p["x"] * p["x"], "pid": os.getpid()}


def dying_point(p: dict) -> dict:
    """Kills its own process when ``p["die"]`` is true (a worker lost mid-point, every time)."""
    if p.get("die"):
        os._exit(3)
    return {"y": p["x"] * p["x"]}


def counting_point(p: dict, log_dir: str, delay: float = 0.0) -> dict:
    """Leaves one file per computation in ``log_dir`` (to count computations across processes)."""
    time.sleep(delay)
    fd, _ = tempfile.mkstemp(dir=log_dir, prefix=f"x{p['x']}-")
    os.close(fd)
    return {"y": p["x"] * p["x"]}


# --- a scheduler and workers as subprocesses --------------------------------------------------


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class DaskProcesses:
    """``dask scheduler`` and ``n_workers`` ``dask worker`` subprocesses on 127.0.0.1.

    Workers run without a nanny (``--no-nanny``), one thread each, so killing one
    (:meth:`kill_worker`) is a real worker death the scheduler must recover from.  Used as a
    context manager; every process is killed on exit, whatever happened."""

    def __init__(
        self, n_workers: int = 2, nthreads: int = 1, resources: str | None = None, startup_timeout: float = 90.0
    ):
        self.n_workers = n_workers
        self.nthreads = nthreads
        self.resources = resources
        self.startup_timeout = startup_timeout
        self.procs: list[subprocess.Popen] = []
        self.workers: list[subprocess.Popen] = []
        self.address = ""
        self._logdir = tempfile.mkdtemp(prefix="vpfea-dask-")

    def _env(self) -> dict:
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join([str(ROOT)] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
        return env

    def _spawn(self, args: list[str], name: str) -> subprocess.Popen:
        exe = shutil.which("dask")
        cmd = [exe, *args] if exe else [sys.executable, "-m", "distributed.cli.dask_" + args[0], *args[1:]]
        log = open(os.path.join(self._logdir, f"{name}.log"), "w")
        p = subprocess.Popen(
            cmd, stdout=log, stderr=subprocess.STDOUT, env=self._env(), cwd=str(ROOT), start_new_session=True
        )
        log.close()
        self.procs.append(p)
        return p

    def start(self) -> DaskProcesses:
        port = free_port()
        self.address = f"tcp://127.0.0.1:{port}"
        self._spawn(["scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"], "scheduler")
        for _ in range(self.n_workers):
            self.add_worker()
        self.wait_for_workers(self.n_workers)
        return self

    def add_worker(self) -> subprocess.Popen:
        i = len(self.workers)
        args = [
            "worker",
            self.address,
            "--nthreads",
            str(self.nthreads),
            "--no-dashboard",
            "--no-nanny",
            "--host",
            "127.0.0.1",
            "--name",
            f"w{i}",
        ]
        if self.resources:
            args += ["--resources", self.resources]
        w = self._spawn(args, f"worker{i}")
        self.workers.append(w)
        return w

    def wait_for_workers(self, n: int) -> None:
        from distributed import Client

        deadline = time.monotonic() + self.startup_timeout
        while True:
            try:
                with Client(self.address, timeout=5, set_as_default=False) as c:
                    c.wait_for_workers(n, timeout=max(1.0, deadline - time.monotonic()))
                    return
            except Exception:  # noqa: BLE001 -- scheduler not up yet
                if time.monotonic() > deadline:
                    raise RuntimeError(
                        f"{n} Dask workers did not start within {self.startup_timeout:g} s; "
                        f"logs in {self._logdir}: {self.logs()}"
                    ) from None
                time.sleep(0.3)

    def kill_worker(self, i: int = 0) -> None:
        """SIGKILL worker ``i`` (no clean shutdown: a crash, as an out-of-memory kill)."""
        os.kill(self.workers[i].pid, signal.SIGKILL)
        self.workers[i].wait(timeout=10)

    def logs(self) -> str:
        out = []
        for f in sorted(Path(self._logdir).glob("*.log")):
            out.append(f"--- {f.name}\n{f.read_text()[-2000:]}")
        return "\n".join(out)

    def close(self) -> None:
        for p in self.procs:
            if p.poll() is None:
                try:
                    os.killpg(p.pid, signal.SIGKILL)
                except (ProcessLookupError, PermissionError):
                    p.kill()
        for p in self.procs:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                pass
        shutil.rmtree(self._logdir, ignore_errors=True)

    def __enter__(self):
        try:
            return self.start()
        except BaseException:
            self.close()
            raise

    def __exit__(self, *exc) -> None:
        self.close()


# --- the benchmark --------------------------------------------------------------------------------


def _realistic_grid(copies: int):
    """The actuated study's quick VP points (every scene x VP variant), ``copies`` times."""
    from validation.studies import Context
    from validation.studies.actuated import _vp_point, scenes, vp_variants

    ctx = Context(quick=True)
    pts = [{"kind": "vp", **s, **v, "copy": k} for k in range(copies) for s in scenes(ctx) for v in vp_variants(True)]
    return pts, functools.partial(_vp_point, design=ctx.design)


def _rods_grid():
    """The actuated study's quick rods-reference points (every scene x free/tied holes)."""
    from validation.studies import Context
    from validation.studies.actuated import HOLES, _ref_point, scenes

    ctx = Context(quick=True)
    pts = [{"kind": "rods", **s, "holes": h} for s in scenes(ctx) for h in HOLES]
    return pts, functools.partial(_ref_point, design=ctx.design)


def _timed_run(runner, study, points, fn, cache: Path) -> tuple[float, list[dict]]:
    runner.cache_dir = cache
    t0 = time.perf_counter()
    out = runner.run(study, points, fn)
    wall = time.perf_counter() - t0
    assert runner.computed == len(points) and not runner.serial_grids, (runner.computed, runner.serial_grids)
    bad = [o for o in out if "error" in o]
    if bad:
        raise RuntimeError(f"{len(bad)} points failed: {bad[0]['error']}")
    return wall, out


def _round_trip(executor, repeat: int) -> float:
    """Median wall time of one no-op point sent alone (minus its own compute time)."""
    from validation.execution.executors import call_point

    times = []
    for k in range(repeat):
        p = {"x": k, "rt": time.time_ns()}
        t0 = time.perf_counter()
        if executor.parallel:
            ((_, res),) = list(executor.run([(0, f"vpfea-rt-{p['rt']}-{k}", trivial_point, p)]))
        else:
            res = call_point(trivial_point, p)
        times.append(time.perf_counter() - t0 - res["point_wall_time_s"])
    return statistics.median(times)


def main(argv: list[str] | None = None) -> int:
    from validation.execution.dask_executor import DaskExecutor
    from validation.execution.executors import ProcessExecutor, SerialExecutor
    from validation.execution.runner import GridRunner

    ap = argparse.ArgumentParser(prog="python -m validation.bench dask")
    ap.add_argument("--points", type=int, default=400, help="points of the trivial grid (default 400)")
    ap.add_argument(
        "--copies", type=int, default=3, help="copies of the realistic grid (distinct points, same solves; default 3)"
    )
    ap.add_argument("--sleep-points", type=int, default=40, help="points of the 0.1 s sleep grid (default 40)")
    ap.add_argument("--repeat", type=int, default=30, help="round trips for the per-task overhead (default 30)")
    ap.add_argument("--workers", type=int, default=2, help="workers of each parallel executor (default 2)")
    ap.add_argument(
        "--skip",
        action="append",
        default=[],
        choices=["serial", "processes", "local", "scheduler"],
        help="leave an executor out (repeatable)",
    )
    args = ap.parse_args(argv)
    W = args.workers

    trivial = [{"x": i} for i in range(args.points)]
    real_pts, real_fn = _realistic_grid(args.copies)
    rods_pts, rods_fn = _rods_grid()
    sleep_pts = [{"x": i} for i in range(args.sleep_points)]
    sleep_fn = functools.partial(sleep_point, delay=0.1)
    tmp = Path(tempfile.mkdtemp(prefix="vpfea-bench-dask-"))
    print(
        f"grid executors on {platform.processor() or platform.machine()} ({os.cpu_count()} cores), "
        f"Python {platform.python_version()}; trivial grid {len(trivial)} points, realistic grid "
        f"{len(real_pts)} VP static solves (actuated, quick, x{args.copies}), rods grid {len(rods_pts)} rods-reference "
        f"solves (actuated, quick), sleep grid {len(sleep_pts)} points of 0.1 s"
    )
    rows = []
    ext = None

    def make(kind):
        nonlocal ext
        if kind == "serial":
            return SerialExecutor(), "serial"
        if kind == "processes":
            return ProcessExecutor(W), f"process pool x{W}"
        if kind == "local":
            return DaskExecutor(n_workers=W), f"LocalCluster x{W}"
        ext = DaskProcesses(W).start()
        return DaskExecutor(address=ext.address), f"scheduler + {W} workers"

    try:
        for kind in ("serial", "processes", "local", "scheduler"):
            if kind in args.skip:
                continue
            t0 = time.perf_counter()
            ex, label = make(kind)
            with GridRunner(None, "bench", executor=ex) as r:
                # start-up: the pool or cluster, and workers importing the model on a first grid
                r.cache_dir = tmp / kind / "warm"
                r.run("warm", [{"x": -1 - i, "w": kind} for i in range(2 * W)], trivial_point)
                r.run("warm-real", real_pts[: 2 * W], real_fn)
                startup = time.perf_counter() - t0
                wt, _ = _timed_run(r, "trivial", trivial, trivial_point, tmp / kind / "t")
                wr, out = _timed_run(r, "real", real_pts, real_fn, tmp / kind / "r")
                compute = sum(o["point_wall_time_s"] for o in out)
                wrods, out_rods = _timed_run(r, "rods", rods_pts, rods_fn, tmp / kind / "rods")
                rods_compute = sum(o["point_wall_time_s"] for o in out_rods)
                ws, _ = _timed_run(r, "sleep", sleep_pts, sleep_fn, tmp / kind / "s")
                rt = _round_trip(ex, args.repeat)
            if ext is not None:
                ext.close()
                ext = None
            nw = 1 if kind == "serial" else W
            rows.append(
                (
                    label,
                    startup,
                    len(trivial) / wt,
                    len(real_pts) / wr,
                    compute / len(real_pts),
                    len(rods_pts) / wrods,
                    rods_compute / len(rods_pts),
                    len(sleep_pts) / ws,
                    rt,
                    wt * nw / len(trivial),
                )
            )
    finally:
        if ext is not None:
            ext.close()
        shutil.rmtree(tmp, ignore_errors=True)
    print(
        f"{'executor':22s} {'start s':>7s} {'trivial pt/s':>12s} {'VP pt/s':>8s} {'VP ms/pt':>8s} "
        f"{'rods pt/s':>9s} {'rods ms/pt':>10s} {'sleep pt/s':>10s} {'round trip ms':>13s} {'overhead ms/task':>16s}"
    )
    for label, st, tps, rps, cpp, ods, ocp, sps, rt, ov in rows:
        print(
            f"{label:22s} {st:7.2f} {tps:12.1f} {rps:8.2f} {cpp * 1e3:8.1f} {ods:9.2f} {ocp * 1e3:10.1f} "
            f"{sps:10.2f} {rt * 1e3:13.2f} {ov * 1e3:16.2f}"
        )
    print(
        "start s: executor start-up plus two first grids (workers import the models); pt/s: points per second "
        "of the whole grid, written into a fresh cache by the client; ms/pt: mean compute time per point inside "
        "its process; round trip: median of one no-op point sent alone, minus its compute; overhead/task: "
        "trivial-grid wall x workers / points"
    )
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
