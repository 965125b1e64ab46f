"""``vpfea warmup``: every step runs, reports what it compiled or loaded, and a second run compiles nothing."""

from __future__ import annotations

import pytest

from conftest import run_cli_json


def _one_step(monkeypatch):
    """Only the first step (the paper's planar statics): the fast test's kernels are the ones most
    tests compile anyway; the whole list is the slow test's."""
    from validation.cli import warmup

    full = warmup._steps
    monkeypatch.setattr(warmup, "_steps", lambda: full()[:1])


def test_warmup_reports_each_step_and_a_second_run_compiles_nothing(capsys, monkeypatch):
    from vp_model import backend

    _one_step(monkeypatch)
    _, first = run_cli_json(capsys, "warmup")
    (row,) = first["steps"]
    assert row["step"].startswith("statics, paper contact, planar") and row["success"]
    assert row["wall_time_s"] >= 0 and first["wall_time_s"] >= row["wall_time_s"]
    if not backend.numba_importable()[0]:
        assert first["numba"] is False and first["kernels_compiled"] == 0
        return
    assert first["numba"] is True
    _, second = run_cli_json(capsys, "warmup")
    # the kernels are in memory now: nothing compiled or loaded again
    assert second["kernels_compiled"] == 0 and second["steps"][0]["compiled"] == []


@pytest.mark.slow
def test_every_warmup_step_runs(capsys):
    from validation.cli.warmup import STEPS

    _, out = run_cli_json(capsys, "warmup")
    assert [r["step"][: len(s)] for r, s in zip(out["steps"], STEPS)] == list(STEPS)
    assert all(r["success"] for r in out["steps"])
    _, again = run_cli_json(capsys, "warmup")
    assert again["kernels_compiled"] == 0


def test_lanes_partition_the_steps():
    """Every step is in exactly one lane (the parallel warmup runs each once)."""
    from validation.cli.warmup import LANES, STEPS, _steps

    flat = sorted(i for lane in LANES for i in lane)
    assert flat == list(range(len(STEPS))) == list(range(len(_steps())))


@pytest.mark.parametrize("jobs", ["0", "3"])
def test_jobs_out_of_range_is_refused_before_any_work(capsys, jobs):
    from validation.cli import main

    with pytest.raises(SystemExit) as exit_:
        main(["warmup", "--jobs", jobs])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert "--jobs must be 1 to 2" in err and f"got {jobs}" in err


def test_two_lanes_run_in_two_processes_in_step_order():
    """The parallel path on two cheap steps (the tendon robot's and the paper's spatial statics):
    each lane in its own process, the rows back in step order, every solve converged."""
    import os

    from validation.cli.warmup import _run_lanes

    rows = _run_lanes(((9,), (1,)), 2, quiet=True)
    assert [r["index"] for r in rows] == [1, 9]
    assert all(r["success"] for r in rows)
    pids = {r["process"] for r in rows}
    assert len(pids) == 2 and os.getpid() not in pids
