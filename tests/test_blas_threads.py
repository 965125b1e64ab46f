"""vp_model.blas_threads: the bundled OpenBLAS's thread count, read and set; vpfea's default of one."""

from __future__ import annotations

import subprocess
import sys

import pytest

from vp_model import blas_threads
from vp_model.results import InputError


def test_set_threads_changes_what_openblas_reports_and_back():
    before = blas_threads.threads()
    if not before:
        pytest.skip("no bundled OpenBLAS in this numpy/scipy")
    try:
        assert blas_threads.set_threads(2)
        assert set(blas_threads.threads().values()) == {2}
        assert blas_threads.set_threads(1)
        assert set(blas_threads.threads().values()) == {1}
    finally:
        for n in set(before.values()):
            blas_threads.set_threads(n)


@pytest.mark.parametrize("bad", [0, -1, 1.5, True, "2"])
def test_bad_thread_counts_are_refused_naming_the_range(bad):
    with pytest.raises(InputError, match="positive integer"):
        blas_threads.set_threads(bad)


def test_cli_default_is_one_thread_and_the_users_choice_wins():
    env: dict = {}
    assert "1" in blas_threads.default_for_cli(env) and env["OPENBLAS_NUM_THREADS"] == "1"
    assert blas_threads.default_for_cli({"OMP_NUM_THREADS": "2"}).startswith("as set by the user")
    env = {"VPFEA_BLAS_THREADS": "2", "OPENBLAS_NUM_THREADS": "4"}
    try:
        assert blas_threads.default_for_cli(env).startswith("2") and env["OPENBLAS_NUM_THREADS"] == "2"
    finally:
        blas_threads.set_threads(1)
    with pytest.raises(InputError, match="VPFEA_BLAS_THREADS"):
        blas_threads.default_for_cli({"VPFEA_BLAS_THREADS": "many"})


def test_a_vpfea_process_runs_on_one_thread_and_refuses_a_bad_variable():
    code = (
        "import sys; from validation.cli import _blas_default; from vp_model.blas_threads import threads; "
        "_blas_default(); print(sorted(set(threads().values())))"
    )
    env = {k: v for k, v in __import__("os").environ.items() if k not in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() in ("[1]", "[]")
    env["VPFEA_BLAS_THREADS"] = "0"
    bad = subprocess.run(
        [sys.executable, "-m", "validation.cli", "static"], capture_output=True, text=True, env=env, timeout=120
    )
    assert bad.returncode == 2 and "VPFEA_BLAS_THREADS" in bad.stderr and "positive integer" in bad.stderr


def test_bench_refuses_a_bad_thread_count_before_any_work(monkeypatch, capsys):
    from validation.bench.__main__ import main

    monkeypatch.setenv("VPFEA_BLAS_THREADS", "0")
    assert main(["coupled", "--repeat", "1"]) == 2
    assert "VPFEA_BLAS_THREADS" in capsys.readouterr().err
