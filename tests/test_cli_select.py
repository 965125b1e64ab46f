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
