"""The validation grid in a process pool: same results as the serial run, resumable, ordered."""

from __future__ import annotations

import csv
import functools
import math
import time

import pytest

from validation.execution.runner import GridRunner


def _paired_point(p: dict, *, records: str = "") -> dict:
    """Point ``x``; with ``records`` (the grid's cache folder) an even point waits until the parent
    has written the record of point ``x + 1`` (polled, at most 60 s), so x + 1 finishes first on
    any machine, loaded or not (an event, not a sleep)."""
    import json
    import os

    if records and p["x"] % 2 == 0:

        def written(x):
            for f in os.listdir(records) if os.path.isdir(records) else ():
                if f.endswith(".json") and not f.startswith("."):
                    with open(os.path.join(records, f)) as fh:
                        if json.load(fh)["params"]["x"] == x:
                            return True
            return False

        deadline = time.monotonic() + 60
        while not written(p["x"] + 1):
            if time.monotonic() > deadline:
                raise TimeoutError(f"point {p['x'] + 1} never finished")
            time.sleep(0.01)
    if p["x"] == 3:
        raise ValueError("three is bad")
    return {"y": p["x"] ** 2, "pair": [p["x"], -p["x"]]}


def _interrupting_point(p: dict, *, marker: str, records: str = "") -> dict:
    """Point 4 interrupts (while ``marker`` exists) once the parent has written another point's
    record in ``records`` (polled, at most 60 s), so some points are finished, whatever the speed."""
    import os

    if p["x"] == 4 and os.path.exists(marker):
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not any(
            f.endswith(".json") and not f.startswith(".") for f in os.listdir(records or ".")
        ):
            time.sleep(0.01)
        raise KeyboardInterrupt
    return {"y": p["x"] ** 2}


def _strip(rec: dict) -> dict:
    return {k: v for k, v in rec.items() if k not in ("point_wall_time_s", "traceback")}


POINTS = [{"x": x} for x in range(6)]


def test_parallel_results_equal_the_serial_ones_in_point_order(tmp_path):
    """Two workers finish the points in the order 1, 0, 3, 2, 5, 4 (each even point waits for the
    next one's record); the results come back in point order, equal to the serial run's."""
    serial = GridRunner(tmp_path / "a", "fp").run("demo", POINTS, _paired_point)
    fn = functools.partial(_paired_point, records=str(tmp_path / "b" / "demo"))
    with GridRunner(tmp_path / "b", "fp", workers=2) as r:
        ticks, finished = [], []

        class Bar:
            def __init__(self, it, total=None, desc=None, leave=True):
                self.n = 0

            def update(self, n=1):
                self.n += n
                ticks.append(self.n)

            def close(self):
                ticks.append("closed")

        r.progress = Bar
        store = r._store
        r._store = lambda study, p, res: finished.append(p["x"]) or store(study, p, res)
        par = r.run("demo", POINTS, fn)
        assert r.computed == 6 and not r.serial_grids
    assert finished == [1, 0, 3, 2, 5, 4]  # out of order: the reordering below is exercised
    assert [_strip(a) for a in serial] == [_strip(b) for b in par]
    assert [p["params"] for p in par] == POINTS
    assert par[3]["error"].startswith("ValueError: three is bad")  # recorded as data, as serially
    assert ticks == [1, 2, 3, 4, 5, 6, "closed"]
    # the parent wrote every point's record: a rerun loads them all
    again = GridRunner(tmp_path / "b", "fp", workers=2)
    assert [_strip(x) for x in again.run("demo", POINTS, fn)] == [_strip(x) for x in par]
    assert again.loaded == 6 and again.computed == 0


def test_unpicklable_or_marked_grids_run_serially(tmp_path):
    with GridRunner(tmp_path, "fp", workers=2) as r:
        out = r.run("lam", POINTS[:3], lambda p: {"y": p["x"]})
        assert [o["y"] for o in out] == [0, 1, 2]
        r.run("marked", POINTS[:3], _paired_point, desc="timed", serial=True)
        assert [(s, d) for s, d, _ in r.serial_grids] == [("lam", "lam"), ("marked", "timed")]
        assert r._pool is None  # no pool was ever started
    with pytest.raises(ValueError, match="workers"):
        GridRunner(tmp_path, "fp", workers=0)


def test_an_interrupted_parallel_run_resumes_from_its_cache(tmp_path):
    marker = tmp_path / "interrupt"
    marker.write_text("1")
    (tmp_path / "cache" / "int").mkdir(parents=True)
    fn = functools.partial(_interrupting_point, marker=str(marker), records=str(tmp_path / "cache" / "int"))
    r = GridRunner(tmp_path / "cache", "fp", workers=2)
    with pytest.raises(KeyboardInterrupt):
        r.run("int", POINTS, fn)
    assert r._pool is None
    done = list((tmp_path / "cache" / "int").glob("*.json"))
    assert 1 <= len(done) < 6
    marker.unlink()
    with GridRunner(tmp_path / "cache", "fp", workers=2) as r2:
        out = r2.run("int", POINTS, fn)
    assert r2.loaded == len(done) and r2.computed == 6 - len(done)
    assert [o["y"] for o in out] == [x * x for x in range(6)]


TIMING = ("time", "_s", "speed", "real_time", "rtf")


def _tables(out) -> dict:
    tabs = {}
    for f in sorted((out / "tables").glob("*.csv")):
        with open(f, newline="") as fh:
            rows = list(csv.DictReader(fh))
        tabs[f.name] = [{k: v for k, v in row.items() if not any(t in k.lower() for t in TIMING)} for row in rows]
    return tabs


def test_parallel_quick_report_has_the_serial_tables(tmp_path, monkeypatch):
    from conftest import stub_rasterisation
    from validation.report import build_report

    # the stability figures are drawn from each run's tables, but not rasterised: the tables are
    # compared here, the pixels are the session quick report's business
    stub_rasterisation(monkeypatch)
    # the stability study: 60 cheap points of both contacts (the VP's planar and spatial statics,
    # friction, the coupled contact), so a worker's result is compared with the serial one many times
    only = ["stability"]
    s = build_report(tmp_path / "s", quick=True, only=only, cache_dir=tmp_path / "cs", render=False)
    p = build_report(tmp_path / "p", quick=True, only=only, cache_dir=tmp_path / "cp", render=False, workers=2)
    assert s["studies"]["stability"]["points_computed"] == p["studies"]["stability"]["points_computed"] > 0
    ts, tp = _tables(tmp_path / "s"), _tables(tmp_path / "p")
    assert ts and ts.keys() == tp.keys()
    for name in ts:
        assert len(ts[name]) == len(tp[name]), name
        for a, b in zip(ts[name], tp[name]):
            assert a.keys() == b.keys(), name
            for k in a:  # the same to round-off: LAPACK in a worker process may differ in the last bits
                assert _same(a[k], b[k]), (name, k, a[k], b[k])
    assert "worker processes" in (tmp_path / "p" / "report.md").read_text()


def _same(x: str, y: str) -> bool:
    """Two CSV cells equal, numbers (also inside lists) to 1e-9 relative."""
    import re

    if x == y:
        return True
    num = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
    if re.sub(num, "#", x) != re.sub(num, "#", y):
        return False
    return all(
        math.isclose(float(a), float(b), rel_tol=1e-9, abs_tol=1e-12)
        for a, b in zip(re.findall(num, x), re.findall(num, y))
    )


def test_validate_defaults_to_a_process_pool_on_every_core_for_the_full_run(monkeypatch):
    """--workers left unset: the full validate run takes a process pool of every available core
    (at most MAX_DEFAULT_WORKERS), --quick and --scheduler runs stay as they were; an explicit
    --workers is kept."""
    import argparse

    from validation.cli import execution as ex

    monkeypatch.setattr(ex, "available_cores", lambda: 2)

    def resolved(parallel, **kw):
        a = argparse.Namespace(**{"workers": None, "executor": "auto", "scheduler": None, **kw})
        ex.default_workers(a, parallel)
        return a.workers, a.executor

    assert resolved(True) == (2, "processes")
    assert resolved(False) == (1, "auto")
    assert resolved(True, scheduler="tcp://127.0.0.1:1") == (1, "auto")
    assert resolved(True, executor="serial") == (1, "serial")
    assert resolved(True, workers=3) == (3, "auto")
    monkeypatch.setattr(ex, "available_cores", lambda: 64)
    assert resolved(True) == (ex.MAX_DEFAULT_WORKERS, "processes")
    monkeypatch.setattr(ex, "available_cores", lambda: 1)
    assert resolved(True) == (1, "auto")


def test_a_ctrl_c_wrapped_by_compiled_code_is_an_interrupt_not_a_failed_point():
    """numba reports a KeyboardInterrupt raised in one of its callbacks as a SystemError whose
    context is the interrupt; call_point re-raises it instead of recording a failed point (that
    swallowed a Ctrl-C of vpfea validate about one time in six); other errors stay data."""
    from validation.execution.executors import call_point

    def wrapped(p):
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt:
            raise SystemError("CPUDispatcher(<function _newton>) returned a result with an exception set")

    with pytest.raises(KeyboardInterrupt):
        call_point(wrapped, {"x": 1})

    def failing(p):
        try:
            raise ValueError("inner")
        except ValueError:
            raise SystemError("outer")

    rec = call_point(failing, {"x": 1})
    assert rec["error"] == "SystemError: outer" and "point_wall_time_s" in rec
