"""Shared fixtures: the paper's prototype and the in-process ``vpfea ... --json`` runner."""

from __future__ import annotations

import json
import os

import pytest

from vp_model import prototype as _prototype


@pytest.fixture(scope="session", autouse=True)
def _private_cache(tmp_path_factory):
    """Every cache (meshes, validation grid points) in a per-session folder, never the user's."""
    old = os.environ.get("VPFEA_CACHE")
    os.environ["VPFEA_CACHE"] = str(tmp_path_factory.mktemp("vpfea-cache"))
    yield
    if old is None:
        os.environ.pop("VPFEA_CACHE", None)
    else:
        os.environ["VPFEA_CACHE"] = old


@pytest.fixture(scope="session")
def prototype():
    """The paper's prototype design (frozen, so one instance serves every test)."""
    return _prototype()


def run_cli_json(capsys, *argv, expect: int | None = 0):
    """Run ``vpfea ARGV --json`` in-process; return (exit code, the parsed JSON object).

    ``expect`` (default 0) asserts the exit code; None accepts any.  The JSON is parsed
    strictly: ``NaN``/``Infinity`` tokens are refused, stdout must hold one object only.
    """
    from validation.cli import main

    argv = list(argv)
    if "--json" not in argv:
        argv.append("--json")
    code = main(argv)
    out = capsys.readouterr().out

    def refuse(token):
        raise ValueError(f"non-standard JSON token {token} in the output of vpfea {' '.join(argv)}")

    data = json.loads(out, parse_constant=refuse)
    if expect is not None:
        assert code == expect, f"vpfea {' '.join(argv)} exited {code}, expected {expect}"
    return code, data


@pytest.fixture
def cli_json(capsys):
    """``cli_json(*argv, expect=0) -> (code, data)``: see :func:`run_cli_json`."""

    def run(*argv, expect: int | None = 0):
        return run_cli_json(capsys, *argv, expect=expect)

    return run


def cheap_design_params(**kw) -> dict:
    """Parameters of a small, fast sweep design (validation.sweep.space), overridden by ``kw``."""
    p = {
        "n_segments": 1,
        "disks_per_segment": 2,
        "spacing_m": 0.03,
        "hole_radius_m": 0.0125,
        "core_diameter_m": 1.04e-3,
        "rod_diameter_m": 1.04e-3,
        "tension_fraction": 0.3,
    }
    p.update(kw)
    return p
