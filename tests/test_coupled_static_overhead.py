"""The coupled statics' lean Python (issue 25): the same result, field for field, as the previous
code run fresh (its memos emptied), and no stale memo for a changed design or gravity.

``vp_model.coupled.result.LEAN["on"] = False`` selects the previous result assembly
(:func:`vp_model.coupled.result_reference.assemble_result_reference`, with the previous checks,
twist entries and :func:`vp_model.backend.record_reference`); ``clear_caches`` empties the
statics' and the result's memos.  Equality here is exact: arrays bit for bit (signs of zeros
included), floats by value, text by character, dict keys in order."""

from __future__ import annotations

import dataclasses as dc

import numpy as np
import pytest

import vp_model as vp
from vp_model import backend
from vp_model.coupled import result as cres
from vp_model.coupled import statics as cstat
from vp_model.statics import checks

DESIGN = vp.prototype()
_S0 = DESIGN.segments[0]
_THIN = dc.replace(_S0.core, diameter_m=0.0004)
#: core and rods of 0.4 mm: a few newtons bend the arcs near Eq. (26)'s limit
THIN = dc.replace(DESIGN, segments=tuple(dc.replace(s, core=_THIN, rod=_THIN) for s in DESIGN.segments))
_HEAVY = dc.replace(_S0.disk.material, density_kg_m3=10500.0)
#: disks ten times denser: Table 1's masses are far from the design's own (the mass-ratio warning)
HEAVY = dc.replace(
    DESIGN, segments=tuple(dc.replace(s, disk=dc.replace(s.disk, material=_HEAVY)) for s in DESIGN.segments)
)
LUMP = vp.Lumping(mass="geometry", inertia="geometry", wire="tributary")


def _opts(holes, **kw):
    return vp.VPOptions(**{"contact": "coupled", "holes": holes, "lumping": LUMP, "backend": "numba", **kw})


def _load(t, g=9.81):
    return vp.LoadCase(tensions_n=t, gravity_m_s2=g)


CASES = {
    "planar tied": (DESIGN, _load({"1-1": 30.0}), _opts("tied")),
    "planar free": (DESIGN, _load({"1-1": 30.0}), _opts("free")),
    "spatial tied": (DESIGN, _load({"1-1": 30.0, "2-1": 20.0}), _opts("tied")),
    "spatial free": (DESIGN, _load({"1-1": 30.0, "2-1": 20.0}), _opts("free")),
    "planar friction": (DESIGN, _load({"1-1": 20.0}), _opts("free", friction=vp.Friction(mu=0.2))),
    "planar numpy": (DESIGN, _load({"2-2": 10.0}), dc.replace(_opts("tied"), backend="numpy")),
    "near limit": (THIN, _load({"2-1": 8.0}), _opts("tied")),
    "near limit, overlap": (THIN, _load({"2-1": 4.0}), _opts("free")),
    "mass ratio": (HEAVY, _load({"1-1": 30.0}), _opts("free", lumping=vp.Lumping(mass="table1"))),
}


def same(a, b, path="result"):
    """Exact equality of two results' parts (types, shapes, dtypes, bits of the floats)."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        assert isinstance(a, np.ndarray) and isinstance(b, np.ndarray), path
        assert a.shape == b.shape and a.dtype == b.dtype, path
        assert np.array_equal(a, b, equal_nan=True), path
        assert np.array_equal(np.signbit(a), np.signbit(b)), path
        return
    assert type(a) is type(b), (path, type(a), type(b))
    if isinstance(a, dict):
        assert list(a) == list(b), path
        for k in a:
            same(a[k], b[k], f"{path}[{k!r}]")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            same(x, y, f"{path}[{i}]")
    elif isinstance(a, float):
        assert (a == b and np.signbit(a) == np.signbit(b)) or (a != a and b != b), (path, a, b)
    else:
        assert a == b, (path, a, b)


def same_result(a, b):
    for f in dc.fields(a):
        if f.name != "wall_time_s":
            same(getattr(a, f.name), getattr(b, f.name), f.name)


def fresh_reference(design, load, opts):
    """The previous code with every memo of the statics and the result emptied."""
    cres.LEAN["on"] = False
    try:
        cstat.clear_caches()
        cres.clear_caches()
        return vp.solve_static(design, load, opts)
    finally:
        cres.LEAN["on"] = True


@pytest.mark.parametrize("name", list(CASES))
def test_lean_result_is_the_previous_result(name):
    design, load, opts = CASES[name]
    vp.solve_static(design, load, opts)  # the kernels' first status ("loaded") out of the way
    new = vp.solve_static(design, load, opts)
    again = vp.solve_static(design, load, opts)  # memos warm
    ref = fresh_reference(design, load, opts)
    same_result(new, ref)
    same_result(again, ref)


def test_cases_reach_the_paths_they_name():
    """The cases above do what their names say (planarity, warnings, friction)."""
    out = {k: vp.solve_static(*v) for k, v in CASES.items()}
    assert out["planar tied"].details["planar"] and not out["spatial free"].details["planar"]
    assert all(r.converged for r in out.values())
    assert any("near its limit" in w for w in out["near limit"].warnings)
    assert any("overlap at their rims" in w for w in out["near limit, overlap"].warnings)
    assert any("Table 1's published disk masses" in w for w in out["mass ratio"].warnings)
    assert out["planar friction"].details["friction"]["iterations"] > 0
    assert out["planar numpy"].backend["ran"] == "numpy"
    merged = [r for r in out["planar tied"].details["rods"].values() if r["merged_with"]]
    assert merged  # the prototype merges rods: each keeps its own lists
    a, b = merged[0], out["planar tied"].details["rods"][merged[0]["merged_with"][0]]
    assert a["curvatures_per_m"] == b["curvatures_per_m"] and a["curvatures_per_m"] is not b["curvatures_per_m"]
    assert a["curvatures_per_m"][0] is not b["curvatures_per_m"][0]


def test_changed_design_or_gravity_is_not_served_a_stale_answer():
    opts = _opts("free", lumping=vp.Lumping(mass="table1"))
    load = _load({"1-1": 30.0})
    first = vp.solve_static(DESIGN, load, opts)
    heavy = vp.solve_static(HEAVY, load, opts)  # same options, a new design
    same_result(heavy, fresh_reference(HEAVY, load, opts))
    assert heavy.warnings != first.warnings
    calm = vp.solve_static(HEAVY, _load({"1-1": 30.0}, g=0.0), opts)  # the mass warning needs gravity
    same_result(calm, fresh_reference(HEAVY, _load({"1-1": 30.0}, g=0.0), opts))
    assert not calm.warnings and heavy.warnings
    again = vp.solve_static(DESIGN, load, opts)
    same_result(again, first)
    # an equal but new design object is the same system (value key) and the same answer
    clone = dc.replace(DESIGN)
    same_result(vp.solve_static(clone, load, opts), first)


def test_curvature_checks_lean_is_curvature_checks():
    """Random arcs around Eq. (26)'s limit and the disks' overlap: the same error and warnings."""
    rng = np.random.default_rng(3)
    for design, sub in ((DESIGN, 1), (THIN, 2)):
        fr = vp.model.cached_model(design, sub, LUMP).frames
        for scale in (1.0, 30.0, 45.0, 80.0):
            for nq in (2, 3):
                q = scale * rng.standard_normal((fr.n_frames, nq))
                want = checks.curvature_checks(fr, q[:, :2])
                assert checks._curvature_checks_lean(fr, q) == want
                g = np.array([0.0, 0.0, -9.81])
                kw = {"newton_ok": True, "residual": 2e-9, "tol": 1e-9, "gravity": g}
                want = checks.answer_checks(fr, q[:, :2], subsegments=sub, **kw)
                assert checks.answer_checks_lean(fr, q, **kw) == want


def test_record_is_record_reference():
    vp.solve_static(*CASES["planar tied"])
    for args in (("numba", "numba", ""), ("auto", "numba", ""), ("numpy", "numpy", ""), ("numba", "numpy", "why")):
        same(backend.record(*args), backend.record_reference(*args))
        same(backend.record(*args), backend.record_reference(*args))  # memo warm


def test_resolve_without_overrides_is_the_options():
    o = _opts("tied")
    assert vp.VPOptions.resolve(o) is o
    assert vp.VPOptions.resolve(o, holes="free").holes == "free"
    with pytest.raises(TypeError):
        vp.VPOptions.resolve("tied")


def test_record_sees_a_kernel_run_after_its_memo(monkeypatch):
    """The memoised status of every kernel run so far takes in a kernel first run later."""
    numba = pytest.importorskip("numba")
    from vp_model.kernels import jit

    vp.solve_static(*CASES["planar tied"])
    backend.record("numba", "numba")
    backend.record("numba", "numba")  # the memo stands
    monkeypatch.setattr(jit, "_SEEN", dict(jit._SEEN))
    kernel = numba.njit(lambda a: a + 1.0)
    monkeypatch.setitem(jit.KERNELS, "test.late_kernel", kernel)
    assert "test.late_kernel" not in backend.record("numba", "numba")["kernels"]  # registered, not run
    kernel(1.0)
    assert backend.record("numba", "numba")["kernels"]["test.late_kernel"] == "compiled"
    same(backend.record("numba", "numba"), backend.record_reference("numba", "numba"))
