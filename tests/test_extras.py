"""Optional extras: the VP model runs on numpy and scipy alone, and a ``vpfea`` command whose
extra is missing says which one to install (one line, exit 2) instead of a traceback.

The "not installed" packages are hidden by a ``sys.meta_path`` finder in a child process
whose ``find_spec`` raises ``ModuleNotFoundError``, as an absent package would make any
probe (``import x``, ``importlib.util.find_spec``) fail.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

#: every package outside numpy/scipy that the suite may import
OPTIONAL = (
    "numba",
    "gmsh",
    "pyvista",
    "vtk",
    "vtkmodules",
    "dask",
    "distributed",
    "skfem",
    "meshio",
    "matplotlib",
    "tqdm",
    "kvxopt",
    "pyamg",
)

ROOT = Path(__file__).resolve().parent.parent

BLOCKER = textwrap.dedent("""
    import importlib.abc, sys
    BLOCKED = set({blocked!r})
    ASKED = []

    class _Absent(importlib.abc.MetaPathFinder):
        def find_spec(self, name, path=None, target=None):
            if name.partition(".")[0] in BLOCKED:
                ASKED.append(name)
                raise ModuleNotFoundError(f"No module named {{name!r}}", name=name)
            return None

    sys.meta_path.insert(0, _Absent())
""")

#: statics (paper and coupled contact), modes and two integrators, as JSON on stdout
VP_SCRIPT = textwrap.dedent("""
    import json, sys
    from vp_model import LoadCase, VPOptions, prototype, simulate, solve_modes, solve_static

    design, load = prototype(), LoadCase(tensions_n={"1-1": 10.0})
    out = {}
    r = solve_static(design, load, contact="paper")
    out["static"] = r.tip_position_m.tolist()
    out["static_backend"] = (r.backend or {}).get("ran")
    out["asked"] = sorted({m.partition(".")[0] for m in globals().get("ASKED", [])})
    out["coupled"] = solve_static(design, load, VPOptions(contact="coupled", holes="tied")).tip_position_m.tolist()
    out["modes_hz"] = [float(f) for f in solve_modes(design, None, 4, contact="paper").frequencies_hz]
    # Radau at rtol 1e-5: its Newton stopping rule scales with rtol, so at the default 1e-3 the
    # compiled and numpy loops end 2e-8 m apart (round-off inside that tolerance); at 1e-5, 7e-12 m
    # after 0.05 s.  Radau runs 0.01 s (the tip has moved 3.2 mm; the loops end 2e-16 m apart):
    # scipy's Radau on the numpy right-hand side is the slow part of this test (about 0.5 s of
    # wall time per simulated ms), the compiled run takes 0.1 s; newmark (0.5 s in numpy) 0.05 s
    for method, rtol, t_end in (("Radau", 1e-5, 0.01), ("newmark", 1e-3, 0.05)):
        dyn = simulate(design, load, t_end, method=method, rtol=rtol, contact="paper")
        assert dyn.success, dyn.message
        out["dynamic_" + method] = dyn.tip_path_m[-1].tolist()
    out["loaded"] = sorted({m.partition(".")[0] for m in sys.modules} & set(BLOCKED_NAMES))
    print(json.dumps(out))
""")


def _child_env() -> dict:
    env = dict(os.environ)
    for var in ("VPFEA_BACKEND", "VPFEA_KERNELS"):  # both processes decide for themselves ("auto")
        env.pop(var, None)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT)] + [p for p in [env.get("PYTHONPATH")] if p])
    env.setdefault("MPLBACKEND", "Agg")
    return env


def _python(code: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-c", code],
        cwd=ROOT,
        env=_child_env(),
        text=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )


def _finish(proc: subprocess.Popen, timeout: float = 900) -> tuple[int, str, str]:
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
    return proc.returncode, out, err


def _vp_script_here(monkeypatch) -> dict:
    """VP_SCRIPT run in this process (which has every package), its backend decided as the bare
    child's is: ``auto``, VPFEA_BACKEND not read (the child's environment drops it)."""
    from vp_model import backend

    monkeypatch.setattr(backend, "_ENV", [None])
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        exec(compile(VP_SCRIPT, "<VP_SCRIPT>", "exec"), {"BLOCKED_NAMES": OPTIONAL, "__name__": "vp_script"})
    return json.loads(buf.getvalue().splitlines()[-1])


def test_vp_model_runs_on_numpy_and_scipy_alone(monkeypatch):
    """statics, modes and dynamics with every optional package hidden: the same tips (to 1e-9 m)
    and frequencies as a process that has them all (this one, whose backend may be the compiled
    one; it computes while the child does)."""
    names = f"BLOCKED_NAMES = {OPTIONAL!r}\n"
    bare = _python(BLOCKER.format(blocked=OPTIONAL) + names + VP_SCRIPT)
    try:
        full_r = _vp_script_here(monkeypatch)
    except BaseException:
        bare.kill()
        bare.communicate()
        raise
    rc_b, out_b, err_b = _finish(bare)
    assert rc_b == 0, f"without the optional packages:\n{err_b[-3000:]}"
    bare_r = json.loads(out_b.splitlines()[-1])
    assert bare_r["loaded"] == []
    assert "numba" in bare_r["asked"]  # the backend rule looked for numba and fell back
    if bare_r["static_backend"] is not None:  # results that record their backend
        assert bare_r["static_backend"] == "numpy"
    for key in ("static", "coupled", "dynamic_Radau", "dynamic_newmark"):
        np.testing.assert_allclose(bare_r[key], full_r[key], rtol=0, atol=1e-9, err_msg=key)
    np.testing.assert_allclose(bare_r["modes_hz"], full_r["modes_hz"], rtol=1e-9)


def test_blocker_hides_the_packages():
    """The child's finder really hides them (the test above would pass vacuously otherwise)."""
    code = BLOCKER.format(blocked=OPTIONAL) + textwrap.dedent("""
        import importlib.util
        for name in BLOCKED:
            try:
                __import__(name)
            except ModuleNotFoundError:
                pass
            else:
                raise SystemExit(f"{name} imported")
        try:
            importlib.util.find_spec("numba")
        except ModuleNotFoundError:
            print("ok")
    """)
    rc, out, err = _finish(_python(code), timeout=120)
    assert rc == 0 and out.strip() == "ok", err


def test_cli_missing_extra_is_one_line_exit_2(tmp_path):
    """``vpfea mesh`` without gmsh: one line on stderr naming gmsh and the extra, exit 2, no traceback."""
    code = BLOCKER.format(blocked=("gmsh",)) + textwrap.dedent(f"""
        from validation.cli import main
        sys.exit(main(["mesh", "--out", {str(tmp_path / "robot.msh")!r}]))
    """)
    env_cache = {"VPFEA_CACHE": str(tmp_path / "cache")}
    proc = subprocess.Popen(
        [sys.executable, "-c", code],
        cwd=ROOT,
        env={**_child_env(), **env_cache},
        text=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    rc, out, err = _finish(proc, timeout=300)
    assert rc == 2, err
    assert out == ""
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert err == "vpfea mesh: error: needs gmsh (not installed): pip install 'vpfea[mesh]'\n"
    assert not (tmp_path / "robot.msh").exists()


# --- the table of what each command needs, in-process (installed() faked) --------------------------------------


@pytest.mark.parametrize(
    "argv, absent, message",
    [
        (["static", "--model", "beam"], {"skfem"}, "needs scikit-fem (not installed): pip install 'vpfea[fea]'"),
        (["modes", "--model", "solid"], {"gmsh"}, "needs gmsh (not installed): pip install 'vpfea[mesh]'"),
        (
            ["modes", "--model", "solid"],
            {"skfem", "gmsh"},
            "needs scikit-fem, gmsh (not installed): pip install 'vpfea[fea,mesh]'",
        ),
        (["mesh"], {"skfem"}, "needs scikit-fem (not installed): pip install 'vpfea[mesh]'"),
        (
            ["validate", "--quick", "--out", "{tmp}"],
            {"tqdm"},
            "needs tqdm (not installed): pip install 'vpfea[validation]'",
        ),
        (
            ["validate", "--quick", "--out", "{tmp}", "--scheduler", "tcp://127.0.0.1:1"],
            {"distributed"},
            "needs dask[distributed] (not installed): pip install 'vpfea[validation]'",
        ),
    ],
)
def test_cli_names_the_extra(monkeypatch, capsys, tmp_path, argv, absent, message):
    from validation.cli import extras, main

    monkeypatch.setattr(extras, "installed", lambda m: m not in absent)
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    assert capsys.readouterr().err == f"vpfea {argv[0]}: error: {message}\n"


@pytest.mark.parametrize(
    "argv",
    [
        ["static"],
        ["static", "--model", "rods"],
        ["dynamic"],
        ["modes"],
        ["validate", "--quick", "--out", "x", "--no-render", "--json"],
    ],
)
def test_commands_that_need_no_extra(argv):
    """The VP and the rods reference need nothing optional; --json and --no-render drop tqdm and pyvista."""
    from validation.cli import build_parser, extras

    args = build_parser(argv).parse_args(argv)
    needs = extras.needs(args)
    if argv[0] == "validate":
        assert "tqdm" not in needs and "pyvista" not in needs and "gmsh" not in needs
    else:
        assert needs == []


def test_import_error_deep_in_a_command(monkeypatch, capsys):
    """A lazily imported optional package that the table did not foresee gives the same line;
    a missing module of the suite itself stays a traceback (a bug, not a missing extra)."""
    from validation.cli import main, static

    def needs_pyvista(args):
        raise ModuleNotFoundError("No module named 'pyvista'", name="pyvista")

    monkeypatch.setattr(static, "run", needs_pyvista)
    with pytest.raises(SystemExit) as exc:
        main(["static"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err == "vpfea static: error: needs pyvista (not installed): pip install 'vpfea[render]'\n"

    def broken(args):
        raise ModuleNotFoundError("No module named 'validation.nowhere'", name="validation.nowhere")

    monkeypatch.setattr(static, "run", broken)
    with pytest.raises(ModuleNotFoundError):
        main(["static"])


def test_gmsh_job_without_gmsh(monkeypatch):
    """run_gmsh_job refuses before starting a child that could not import gmsh."""
    import importlib.util

    from meshes import _gmsh

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "gmsh" else real(name, *a))
    monkeypatch.setattr(_gmsh.subprocess, "run", lambda *a, **k: pytest.fail("a child was started"))
    with pytest.raises(ModuleNotFoundError) as exc:
        _gmsh.run_gmsh_job("cross_section", {})
    assert exc.value.name == "gmsh"


def test_cached_mesh_kept_when_meshio_is_missing(monkeypatch, tmp_path):
    """A cached mesh that cannot be read because meshio is not installed is not deleted as broken."""
    from meshes import cache
    from meshes.params import MeshParams
    from vp_model import prototype

    design, params = prototype(), MeshParams()
    path = tmp_path / f"{cache.cache_key(design, params)}.msh"
    path.write_text("a cached mesh")
    monkeypatch.setattr(cache, "_valid", lambda p: True)

    def read_msh(p):
        raise ModuleNotFoundError("No module named 'meshio'", name="meshio")

    monkeypatch.setattr(cache, "read_msh", read_msh)
    with pytest.raises(ModuleNotFoundError):
        cache.get_mesh(design, params, cache_dir_override=tmp_path)
    assert path.read_text() == "a cached mesh"
