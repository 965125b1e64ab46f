"""Rule 2 of the backend decision (vp_model.backend): a one-off ``vpfea static`` / ``vpfea modes``
of a small model runs numpy under ``auto``, without importing numba, and gives the compiled path's
numbers to round-off; the declaration ends with the command, never reaches an explicit option and
yields to ``VPFEA_BACKEND``."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from vp_model import LoadCase, backend, prototype, solve_static
from vp_model.results import InputError

NUMBA = backend.numba_importable()[0]
needs_numba = pytest.mark.skipif(not NUMBA, reason="numba unavailable")


@pytest.fixture
def fresh_rule(monkeypatch):
    """The rule's process state as if nothing were declared and VPFEA_BACKEND unset."""
    monkeypatch.setattr(backend, "_ENV", [None])
    monkeypatch.setattr(backend, "_ONE_OFF", [])
    monkeypatch.setattr(backend, "_REASONS", {})
    yield
    backend.end_one_off()


def test_arcs_count_the_core_and_every_rod_up_to_its_end_disk():
    d = prototype()
    ends = [r.termination_disk for r in d.rods]
    assert sorted(ends) == [4, 4, 4, 8, 8, 8] and d.n_disks == 8
    for s in (1, 2, 4):
        assert backend.one_off_arcs(d, s, None) == 8 * s + 36 * 2 * s
        assert backend.one_off_arcs(d, s, 3) == 8 * s + 36 * 3
        assert backend.one_off_arcs(d, s, None, "paper") == 8 * s


@needs_numba
def test_a_declared_one_off_decides_numpy_up_to_its_limit_only(fresh_rule):
    lim = backend.ONE_OFF_ARCS["static"]
    assert backend.declare_one_off("static", lim) is True
    ran, why = backend.decide("auto")
    assert ran == "numpy" and f"{lim} arcs" in why and "one-off vpfea static" in why
    assert backend.decide("numba") == ("numba", "requested")  # an explicit option is obeyed
    assert backend.declare_one_off("static", lim + 1) is False  # too large: the kernels pay off
    assert backend.decide("auto")[0] == "numba"
    assert backend.declare_one_off("modes", backend.ONE_OFF_ARCS["modes"] + 1) is False
    backend.declare_one_off("modes", 10)
    backend.end_one_off()
    assert backend.decide("auto")[0] == "numba"
    with pytest.raises(InputError, match="command must be one of static, modes"):
        backend.declare_one_off("dynamic", 10)


@needs_numba
def test_the_environment_variable_comes_before_the_one_off_rule(fresh_rule, monkeypatch):
    monkeypatch.setattr(backend, "_ENV", ["numba"])
    backend.declare_one_off("static", 10)
    assert backend.decide("auto") == ("numba", f"{backend.ENV_VAR}=numba")


def _cli_json(argv):
    """``vpfea`` in a fresh process: (its JSON, was numba imported)."""
    code = f"""
        import contextlib, io, json, sys
        from validation.cli import main
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            rc = main({argv!r})
        text = buf.getvalue()
        print(json.dumps([rc, json.loads(text[: text.rindex("}}") + 1]), "numba" in sys.modules]))
    """
    env = {k: v for k, v in os.environ.items() if k not in (backend.ENV_VAR, "VPFEA_KERNELS")}
    out = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-2000:]
    return json.loads(out.stdout.splitlines()[-1])


@needs_numba
def test_one_off_static_runs_numpy_without_numba_and_matches_the_compiled_path():
    rc, payload, imported = _cli_json(["static", "--tension", "2-1=10", "--json"])
    assert rc == 0 and not imported
    b = payload["backend"]
    assert b["requested"] == "auto" and b["ran"] == "numpy" and "one-off vpfea static of 80 arcs" in b["reason"]
    ref = solve_static(prototype(), LoadCase(tensions_n={"2-1": 10.0}), backend="numba")
    assert ref.backend["ran"] == "numba"
    tip = np.asarray(payload["tip_position_m"])
    assert np.max(np.abs(tip - ref.tip_position_m)) < 1e-10  # m: the same numbers to round-off
    # a larger model pays for its kernels: the compiled path (4 subsegments: 8 * 4 + 36 * 8 = 320 arcs)
    rc, payload, imported = _cli_json(["static", "--tension", "2-1=10", "--subsegments", "4", "--json"])
    assert rc == 0 and imported and payload["backend"]["ran"] == "numba"


@needs_numba
def test_the_one_off_rule_ends_with_the_command(fresh_rule, capsys):
    from validation.cli import main

    assert main(["modes", "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["backend"]["ran"] == "numpy" and "one-off vpfea modes" in payload["backend"]["reason"]
    assert backend._ONE_OFF == [] and backend.decide("auto")[0] == "numba"
    assert main(["static", "--backend", "numba", "--json"]) == 0  # explicit: never the one-off rule
    assert json.loads(capsys.readouterr().out)["backend"]["ran"] == "numba"
