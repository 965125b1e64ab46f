"""The figure cache (validation.execution.figure_cache): a study drawn before from the same inputs
gets the very PNG bytes of that drawing back, without drawing; any change of its inputs (a table
value, the render switch, the design) is another key; a key is the same in another process (other
hash seed); a drawing whose notes report a failure, a file outside the figure directory, or a
result naming a file to copy is never stored.  And model_availability is registry.availability
restricted to the named models."""

from __future__ import annotations

import copy
import pickle
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("matplotlib")


@pytest.fixture(scope="module")
def friction(tmp_path_factory):
    from validation.studies import Context, run_study

    ctx = Context(quick=True, cache_dir=tmp_path_factory.mktemp("cache"))
    res = run_study("friction", ctx)
    ctx.close()
    return ctx, res


def _drawer(ctx, figdir, cache):
    from validation.report_drawing import FigureDrawer

    figdir.mkdir(parents=True, exist_ok=True)
    return FigureDrawer(ctx, figdir, render=False, figure_cache=cache)


def test_second_drawing_is_the_first_one_byte_for_byte_without_drawing(friction, tmp_path, monkeypatch):
    from validation import report_drawing
    from validation.execution.figure_cache import REUSED_NOTE, FigureCache

    ctx, res = friction
    cache = FigureCache(tmp_path / "figs")
    d = _drawer(ctx, tmp_path / "a", cache)
    d.submit("friction", res)
    files, notes, _ = d.collect()["friction"]
    assert [Path(f).name for f in files] == ["friction_table2.png"] and len(cache.stored) == 1
    drawn = Path(files[0]).read_bytes()

    def refuse(*a, **k):
        raise AssertionError("drawn although the figure cache holds the same inputs")

    monkeypatch.setattr(report_drawing, "_draw", refuse)
    again = FigureCache(tmp_path / "figs")
    d2 = _drawer(ctx, tmp_path / "b", again)
    d2.submit("friction", res)
    files2, notes2, _ = d2.collect()["friction"]
    assert [Path(f).parent for f in files2] == [tmp_path / "b"]
    assert Path(files2[0]).read_bytes() == drawn
    assert notes2 == notes + [REUSED_NOTE] and again.hits and not again.stored


def test_any_changed_input_is_another_key(friction):
    from dataclasses import replace

    from validation.execution.figure_cache import FigureCache

    ctx, res = friction
    c = FigureCache("unused")
    k = c.key("friction", res, ctx.design, {}, False)
    assert k == c.key("friction", copy.deepcopy(res), ctx.design, {}, False)
    changed = copy.deepcopy(res)
    name, rows = next(iter(changed.tables.items()))
    col = next(key for key, v in rows[0].items() if isinstance(v, float))
    rows[0][col] = rows[0][col] * (1 + 1e-12) + 1e-300
    seg = ctx.design.segments[0]
    heavier = replace(
        ctx.design, segments=(replace(seg, disk_spacing_m=seg.disk_spacing_m * 1.01), *ctx.design.segments[1:])
    )
    others = {
        c.key("friction", changed, ctx.design, {}, False),
        c.key("friction", res, ctx.design, {}, True),
        c.key("stability", res, ctx.design, {}, False),
        c.key("friction", res, heavier, {}, False),
        c.key("friction", res, ctx.design, {"convergence": res}, False),
    }
    assert k not in others and len(others) == 5


def test_key_is_the_same_in_another_process(friction, tmp_path):
    """Other hash seeds, matplotlib imported or not yet: this process's key; an rcParam changed
    there: another key."""
    import os

    from validation.execution.figure_cache import FigureCache

    ctx, res = friction
    blob = tmp_path / "res.pkl"
    blob.write_bytes(pickle.dumps((res, ctx.design)))

    def key_there(seed: str, pre: str) -> str:
        code = (
            f"{pre}import pickle,sys; from validation.execution.figure_cache import FigureCache; "
            "res, d = pickle.loads(open(sys.argv[1], 'rb').read()); "
            "print(FigureCache('x').key('friction', res, d, {}, False))"
        )
        env = {**os.environ, "PYTHONHASHSEED": seed}
        p = subprocess.run([sys.executable, "-c", code, str(blob)], capture_output=True, text=True, check=True, env=env)
        return p.stdout.strip()

    keys = {key_there(seed, pre) for seed in ("1", "2") for pre in ("import matplotlib; ", "")}
    assert keys == {FigureCache("x").key("friction", res, ctx.design, {}, False)}
    changed = key_there("1", "import matplotlib; matplotlib.rcParams['lines.markeredgewidth'] = 3.0; ")
    assert changed not in keys  # an rcParam changed in the drawing process: another key


def test_failures_foreign_files_and_copied_files_are_not_stored(friction, tmp_path):
    from validation.execution.figure_cache import FigureCache

    ctx, res = friction
    figdir = tmp_path / "figs"
    figdir.mkdir()
    (figdir / "a.png").write_bytes(b"png")
    (tmp_path / "elsewhere.png").write_bytes(b"png")
    c = FigureCache(tmp_path / "cache")
    k = c.key("friction", res, ctx.design, {}, False)
    assert not c.store(k, figdir, [str(figdir / "a.png")], ["renders failed: RuntimeError: no GL"])
    assert not c.store(k, figdir, [str(tmp_path / "elsewhere.png")], [])
    assert not c.store(None, figdir, [str(figdir / "a.png")], [])
    assert c.load(k, tmp_path) is None
    assert c.store(k, figdir, [str(figdir / "a.png")], ["a note"])
    assert not c.store(k, figdir, [str(figdir / "a.png")], ["a note"])  # an entry is never overwritten
    out = tmp_path / "out"
    out.mkdir()
    files, notes, _ = c.load(k, out)
    assert files == [str(out / "a.png")] and (out / "a.png").read_bytes() == b"png" and notes[0] == "a note"
    with_vtu = copy.deepcopy(res)
    with_vtu.data = type("D", (), {"solid_vtu": "/some/mesh.vtu"})()
    assert c.key("reproduction", with_vtu, ctx.design, {}, False) is None


def test_figure_cache_switch(monkeypatch):
    from validation.execution.figure_cache import figure_cache_default

    monkeypatch.delenv("VPFEA_FIGURE_CACHE", raising=False)
    assert figure_cache_default()
    monkeypatch.setenv("VPFEA_FIGURE_CACHE", "0")
    assert not figure_cache_default()


def test_model_availability_is_the_registry_availability_of_the_named_models():
    from validation.registry import MODELS, availability
    from validation.studies import model_availability

    names = list(MODELS)
    assert model_availability(*names) == availability()
    assert model_availability("rods", "vp") == {k: availability()[k] for k in ("rods", "vp")}
    assert model_availability("no-such-model")["no-such-model"].startswith("not registered")


def test_report_reuses_its_figures_and_says_so(tmp_path):
    """A second friction-only report over the same cache: the same figure files, byte for byte,
    the same tables, and a figure note saying where they came from; figure_cache=False draws."""
    from validation.execution.figure_cache import REUSED_NOTE
    from validation.report import build_report

    kw = dict(quick=True, only=["friction"], cache_dir=tmp_path / "cache", render=False)
    first = build_report(tmp_path / "a", **kw)
    again = build_report(tmp_path / "b", **kw)
    redrawn = build_report(tmp_path / "c", figure_cache=False, **kw)
    names = [Path(f).name for f in first["figures"]]
    assert names == [Path(f).name for f in again["figures"]] == [Path(f).name for f in redrawn["figures"]]
    for n in names:
        drawn = (tmp_path / "a" / "figures" / n).read_bytes()
        assert drawn == (tmp_path / "b" / "figures" / n).read_bytes() == (tmp_path / "c" / "figures" / n).read_bytes()
    for t in first["tables"]:
        assert Path(t).read_bytes() == (tmp_path / "b" / Path(t).relative_to(tmp_path / "a")).read_bytes()
    assert REUSED_NOTE not in (tmp_path / "a" / "report.md").read_text()
    assert REUSED_NOTE in (tmp_path / "b" / "report.md").read_text()
    assert REUSED_NOTE not in (tmp_path / "c" / "report.md").read_text()


def test_prune_removes_the_oldest_entries_beyond_the_limit_but_not_this_runs(tmp_path):
    import os

    from validation.execution.figure_cache import FigureCache

    figdir = tmp_path / "figs"
    figdir.mkdir()
    png = figdir / "a.png"
    png.write_bytes(b"\x89PNG fake")
    old = FigureCache(tmp_path / "cache")
    for i, key in enumerate(["k0", "k1", "k2"]):
        assert old.store(key, figdir, [str(png)], [])
        os.utime(tmp_path / "cache" / key / "manifest.json", (1000.0 + i, 1000.0 + i))
    run = FigureCache(tmp_path / "cache")
    assert run.load("k0", figdir) is not None  # read by this run: kept although the oldest
    assert run.prune(max_entries=1) == ["k1"]  # k2 is newer and the limit leaves k0 in use
    assert sorted(p.name for p in (tmp_path / "cache").iterdir()) == ["k0", "k2"]
