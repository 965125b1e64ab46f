"""``vpfea select`` in-process."""

import json

import pytest


def test_select_cli(tmp_path, capsys):
    from validation.cli import main

    rc = main(["select", "--case", "rod22-10N", "--output", "tip", "--tol", "1", "--cache", str(tmp_path), "--json"])
    d = json.loads(capsys.readouterr().out)
    assert rc == 0 and d["choice"]["error_pct"] <= 1.0
    with pytest.raises(SystemExit):
        main(["select", "--tol", "-1"])


def test_select_takes_the_execution_flags(tmp_path, capsys):
    """The studies select needs run where --workers/--executor/--scheduler say (here: a process
    pool of 2), into the same cache; a contradictory pair of flags is refused naming them."""
    from validation.cli import main

    args = ["select", "--case", "zero-actuation", "--output", "f1", "--tol", "5", "--cache", str(tmp_path), "--json"]
    rc = main(args + ["--workers", "2", "--executor", "processes"])
    d = json.loads(capsys.readouterr().out)
    assert rc == 0 and d["choice"]["error_pct"] <= 5.0
    assert any(tmp_path.rglob("*.json"))  # the grid points landed in the cache
    rc2 = main(args + ["--executor", "serial"])  # served from that cache
    assert rc2 == 0 and json.loads(capsys.readouterr().out)["choice"] == d["choice"]
    with pytest.raises(SystemExit) as e:
        main(args + ["--scheduler", "tcp://127.0.0.1:1", "--workers", "2"])
    assert e.value.code == 2
    assert "--scheduler" in capsys.readouterr().err
