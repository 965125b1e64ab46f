"""The one backend decision (vp_model.backend) and the kernels' stale-cache rule (vp_model.kernels.jit).

Rule: ``auto`` is numba when numba can be imported (not "when something imported it
before"); ``VPFEA_BACKEND=numpy|numba`` overrides ``auto`` only, never an explicit option;
an explicit ``numba`` without numba is an InputError naming ``backend``.  Cache: a kernel's
source stamp covers the stage modules it imports, and only those.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import vp_model
from vp_model import LoadCase, VPOptions, backend, prototype, solve_static
from vp_model.results import InputError

NUMBA = backend.numba_importable()[0]
needs_numba = pytest.mark.skipif(not NUMBA, reason="numba unavailable")
LOAD = LoadCase(tensions_n={"2-2": 10.0})


def _env(**extra):
    env = {k: v for k, v in os.environ.items() if k not in (backend.ENV_VAR, "VPFEA_KERNELS")}
    env.update(extra)
    return env


def _py(code, env, cwd=None):
    out = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)], env=env, cwd=cwd, capture_output=True, text=True, check=True
    )
    return json.loads(out.stdout.splitlines()[-1])


@needs_numba
def test_auto_is_numba_when_importable_whatever_was_imported_before():
    code = """
        import json, sys
        from vp_model import LoadCase, backend, prototype, solve_static
        first = backend.decide("auto")                  # numba not imported yet
        res = solve_static(prototype(), LoadCase(tensions_n={"2-2": 10.0}), contact="paper")
        print(json.dumps([first, res.backend["ran"], res.backend["reason"], "numba" in sys.modules]))
    """
    first, ran, reason, imported = _py(code, _env())
    assert first == ["numba", "auto: numba is importable"]
    assert ran == "numba" and reason == "auto: numba is importable" and imported


@needs_numba
def test_env_numpy_overrides_auto_but_not_an_explicit_option():
    code = """
        import json, sys
        from vp_model import LoadCase, prototype, solve_static
        load = LoadCase(tensions_n={"2-2": 10.0})
        a = solve_static(prototype(), load, contact="paper")
        lean = "numba" not in sys.modules              # the numpy statics never import numba
        b = solve_static(prototype(), load, contact="paper", backend="numba")
        c = solve_static(prototype(), load, contact="paper", backend="numpy")
        print(json.dumps([a.backend, lean, b.backend["ran"], b.backend["reason"], c.backend["ran"],
                          float(abs(a.tip_position_m - b.tip_position_m).max())]))
    """
    a, lean, b_ran, b_reason, c_ran, diff = _py(code, _env(VPFEA_BACKEND="numpy"))
    assert a["requested"] == "auto" and a["ran"] == "numpy" and a["reason"] == "VPFEA_BACKEND=numpy"
    assert lean and a["kernels"] == {}
    assert b_ran == "numba" and b_reason == "requested" and c_ran == "numpy"
    assert diff < 1e-10


@needs_numba
def test_env_numba_steers_auto_but_not_an_explicit_option(monkeypatch):
    """VPFEA_BACKEND=numba steers auto too (in this process: the variable is read once, into
    backend._ENV, which a fresh process starts empty as this test does)."""
    monkeypatch.setattr(backend, "_ENV", [])
    monkeypatch.setenv(backend.ENV_VAR, "numba")
    assert [backend.decide("auto"), backend.decide("numpy")] == [
        ("numba", "VPFEA_BACKEND=numba"),
        ("numpy", "requested"),
    ]


def test_bad_env_value_is_an_input_error_naming_the_variable(monkeypatch):
    monkeypatch.setattr(backend, "_ENV", [])
    monkeypatch.setenv(backend.ENV_VAR, "gpu")
    with pytest.raises(InputError) as err:
        backend.decide("auto")
    assert err.value.field == backend.ENV_VAR
    assert backend.decide("numpy") == ("numpy", "requested")  # an explicit option does not read it


def test_explicit_numba_without_numba_is_an_input_error_naming_backend(monkeypatch):
    monkeypatch.setattr(backend, "_NUMBA", [(False, "numba cannot be imported (ImportError: test)")])
    monkeypatch.setattr(backend, "_ENV", [None])
    with pytest.raises(InputError) as err:
        backend.resolve("numba")
    assert err.value.field == "backend" and "numba" in str(err.value)
    with pytest.raises(InputError) as err:
        solve_static(prototype(), LOAD, contact="paper", backend="numba")
    assert err.value.field == "backend"
    assert backend.decide("auto") == ("numpy", "auto: numba cannot be imported (ImportError: test)")
    res = solve_static(prototype(), LOAD, contact="paper")
    assert res.backend["ran"] == "numpy" and res.backend["reason"].startswith("auto: numba cannot")


def test_unknown_backend_option_is_an_input_error():
    with pytest.raises(InputError) as err:
        VPOptions(backend="gpu")
    assert err.value.field == "backend"


class _Stamper:
    """One child process importing the package copy at ``root_pkg``: :meth:`stamps` has it compute
    source_stamp of vp_model.kernels.<mod> afresh (its memo cleared) from the files as they are now,
    so the copy can be edited between calls without starting another process (numba's import)."""

    CODE = """
        import json, os, sys
        from vp_model.kernels import jit
        assert jit.__file__.startswith(sys.argv[1]), jit.__file__       # the copy, not the installed package
        d = os.path.dirname(jit.__file__)
        for line in sys.stdin:                                          # one request per line: module names
            jit._STAMPS.clear()
            print(json.dumps({m: jit.source_stamp(os.path.join(d, m + ".py")) for m in line.split()}), flush=True)
    """

    def __init__(self, root_pkg):
        self.proc = subprocess.Popen(
            [sys.executable, "-c", textwrap.dedent(self.CODE), str(root_pkg)],
            env=_env(PYTHONPATH=str(root_pkg)),
            cwd=str(root_pkg),
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )

    def stamps(self, mods) -> dict:
        self.proc.stdin.write(" ".join(mods) + "\n")
        self.proc.stdin.flush()
        line = self.proc.stdout.readline()
        if not line:
            self.proc.kill()
            raise AssertionError(f"the stamping child died: {self.proc.communicate()[1][-3000:]}")
        return json.loads(line)

    def close(self) -> None:
        self.proc.stdin.close()
        try:
            self.proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        self.proc.stdout.close()
        self.proc.stderr.close()


def _edit_docstring(path, marker):
    with open(path, encoding="utf-8") as fh:
        src = fh.read()
    assert src.startswith('"""')
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(f'"""({marker}) ' + src[3:])


@needs_numba
def test_source_stamp_covers_exactly_the_imported_stages(tmp_path):
    """Editing a stage changes the stamp (so the on-disk cache) of every kernel module that imports
    it, directly or through other stages, and of no other: a copy of the package, edited."""
    from vp_model.kernels import jit

    pkg = os.path.dirname(vp_model.__file__)
    shutil.copytree(pkg, tmp_path / "vp_model", ignore=shutil.ignore_patterns("__pycache__"))
    kdir = tmp_path / "vp_model" / "kernels"
    mods = ["static", "static_newton", "static_spatial", "spatial", "chain_spatial", "bias_spatial", "linalg"]
    child = _Stamper(tmp_path)
    try:
        _check_stamps(child.stamps, kdir, mods, jit)
    finally:
        child.close()
    assert child.proc.returncode == 0


def _check_stamps(_stamps, kdir, mods, jit):
    s0 = _stamps(mods)
    # stamps hash paths relative to the package: the unedited copy stamps as the package does
    real = {m: jit.source_stamp(os.path.join(os.path.dirname(jit.__file__), m + ".py")) for m in mods}
    assert s0 == real
    _edit_docstring(kdir / "linalg.py", "edited")  # imported by the static and spatial kernels
    s1 = _stamps(mods)
    for m in ("static", "static_newton", "static_spatial", "spatial", "linalg"):
        assert s1[m] != s0[m], m
    for m in ("chain_spatial", "bias_spatial"):  # they do not import linalg
        assert s1[m] == s0[m], m
    _edit_docstring(kdir / "bias_spatial.py", "edited")  # imported by the dynamics only
    s2 = _stamps(mods)
    for m in ("spatial", "bias_spatial"):
        assert s2[m] != s1[m], m
    for m in ("static", "static_newton", "static_spatial", "chain_spatial", "linalg"):
        assert s2[m] == s1[m], m


@pytest.mark.skipif(not backend.numba_importable()[0], reason="numba unavailable")
def test_a_cold_cache_compiles_then_a_second_process_loads(tmp_path):
    """The kernels' cache locator on a small stage (linalg.gauss_solve): a fresh NUMBA_CACHE_DIR is
    written by the first process ("compiled", numba's dispatcher statistics) and read by the second
    ("loaded"), with the same answer; index files carry the stage's name."""
    code = textwrap.dedent("""
        import json
        import numpy as np
        from vp_model.kernels import jit, linalg
        K = np.array([[4.0, 1.0], [2.0, 3.0]]); B = np.array([[1.0], [2.0]])
        ok = linalg.gauss_solve(K, B)
        print(json.dumps({"ok": bool(ok), "x": B[:, 0].tolist(), "status": jit.status(["linalg.gauss_solve"])}))
    """)
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "nbcache"))
    first, second = (json.loads(_run_py(code, env)[-1]) for _ in range(2))
    assert first["status"] == {"linalg.gauss_solve": "compiled"}
    assert second["status"] == {"linalg.gauss_solve": "loaded"}
    assert first["ok"] and first["x"] == second["x"]
    np.testing.assert_allclose(first["x"], np.linalg.solve([[4.0, 1.0], [2.0, 3.0]], [1.0, 2.0]), rtol=1e-15)
    files = [f for _, _, fs in os.walk(tmp_path / "nbcache") for f in fs]
    assert any(f.startswith("linalg.gauss_solve-") and f.endswith(".nbi") for f in files)


def _run_py(code: str, env: dict) -> list[str]:
    return subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    ).stdout.splitlines()
