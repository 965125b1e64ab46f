"""A design sweep through a dask-jobqueue cluster (issue 14): the path a user on an HPC cluster
takes (``JobQueueCluster`` -> its scheduler address -> ``vpfea sweep --scheduler``), here with
dask-jobqueue's own ``LocalCluster`` (its job scripts run as local bash jobs, as a batch
system would run them).  Every design lands in the cache once, equal to the serial run."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("distributed")
jq = pytest.importorskip("dask_jobqueue")

from conftest import cheap_design_params  # noqa: E402
from validation import sweep as ds  # noqa: E402

TIMING_KEYS = ("point_wall_time_s", "wall_time_s", "traceback")


_cheap = cheap_design_params


def _strip(value):
    if isinstance(value, dict):
        return {k: _strip(v) for k, v in value.items() if k not in TIMING_KEYS and not k.startswith("time_")}
    if isinstance(value, list):
        return [_strip(v) for v in value]
    return value


def _records(cache):
    out = {}
    for f in sorted((cache / ds.NAME).glob("*.json")):
        rec = json.loads(f.read_text())
        out[rec["params"]["id"]] = _strip(rec)
    return out


def test_sweep_through_a_jobqueue_cluster_equals_the_serial_sweep(tmp_path, monkeypatch, capsys):
    from dask_jobqueue.local import LocalCluster
    from distributed import Client

    from validation.cli import main

    designs = [{"id": "a", **_cheap()}, {"id": "b", **_cheap(n_segments=2)}, {"id": "c", **_cheap(spacing_m=0.02)}]
    monkeypatch.setattr(
        "validation.sweep.run.plan_sweep",
        lambda n=None, explicit=None, seed=ds.SEED, max_disks=None: ds.SweepPlan(
            designs=[dict(d) for d in designs], drawn=len(designs)
        ),
    )
    cluster = LocalCluster(cores=1, processes=1, memory="2GB", scheduler_options={"host": "127.0.0.1"})
    try:
        cluster.scale(jobs=2)
        # the serial sweep (this process) while the two jobs start their workers: their start-up
        # (a bash job, a Python with distributed, the kernels loaded at the first point) is most
        # of this test, and the serial run needs no cluster
        rc = main(
            [
                "sweep",
                "--out",
                str(tmp_path / "out-serial"),
                "--quick",
                "--cache",
                str(tmp_path / "serial"),
                "--no-figures",
                "--json",
            ]
        )
        capsys.readouterr()
        assert rc == 0
        with Client(cluster) as client:
            client.wait_for_workers(2, timeout=120)
            assert "dask_worker" in cluster.job_script() or "dask-worker" in cluster.job_script()
            rc = main(
                [
                    "sweep",
                    "--out",
                    str(tmp_path / "out"),
                    "--quick",
                    "--cache",
                    str(tmp_path / "jq"),
                    "--no-figures",
                    "--json",
                    "--scheduler",
                    cluster.scheduler_address,
                ]
            )
            d = json.loads(capsys.readouterr().out)
            assert rc == 0 and d["designs"] == 3
            ran_on = {w["name"] for w in client.scheduler_info()["workers"].values()}
            assert len(ran_on) == 2
    finally:
        cluster.close()
    jqr, ser = _records(tmp_path / "jq"), _records(tmp_path / "serial")
    assert sorted(jqr) == ["a", "b", "c"] and len(list((tmp_path / "jq" / ds.NAME).glob("*.json"))) == 3

    def diff(a, b, path=""):
        if isinstance(a, dict) and isinstance(b, dict):
            return [d for k in sorted(set(a) | set(b)) for d in diff(a.get(k), b.get(k), f"{path}/{k}")]
        return [] if a == b else [(path, a, b)]

    assert not diff(jqr, ser), diff(jqr, ser)[:5]
