"""A study's figures drawn by the figure worker (validation.report_drawing.FigureDrawer inside
figure_saves) are the figures drawn in this process: same files, same notes, same pixels; a
drawing that fails in the worker is redone here and raises as a direct draw does.  Work stealing:
the studies the worker has not started are drawn here at collect (from the back of the queue),
into the same files, byte for byte, in study order; a stolen drawing that fails raises as a
direct draw does."""

from __future__ import annotations

from concurrent.futures import Future
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("matplotlib")


@pytest.fixture(scope="module")
def friction(tmp_path_factory):
    from validation.studies import Context, run_study

    ctx = Context(quick=True, cache_dir=tmp_path_factory.mktemp("cache"))
    res = run_study("friction", ctx)
    ctx.close()
    return ctx, res


def _pixels(path):
    from PIL import Image

    return np.asarray(Image.open(path))


@pytest.mark.parametrize("steal", [True, False])
def test_worker_figures_equal_direct_figures(friction, tmp_path, steal):
    from validation.execution.figure_saves import figure_saves
    from validation.report_drawing import FigureDrawer

    ctx, res = friction
    here, there = tmp_path / "here", tmp_path / "worker"
    here.mkdir(), there.mkdir()
    d = FigureDrawer(ctx, here, render=False)
    d.submit("friction", res)
    direct = d.collect()["friction"]
    with figure_saves() as saver:
        w = FigureDrawer(ctx, there, render=False, saver=saver, steal=steal)
        w.submit("friction", res)
        assert w._jobs["friction"].fut is not None  # went to the worker
        worker = w.collect()["friction"]
        assert w.stolen == []
    assert [p.split("/")[-1] for p in direct[0]] == [p.split("/")[-1] for p in worker[0]] == ["friction_table2.png"]
    assert direct[1] == worker[1]
    a, b = _pixels(direct[0][0]), _pixels(worker[0][0])
    assert a.shape == b.shape and np.array_equal(a, b)


def test_failed_worker_drawing_raises_as_a_direct_draw(friction, tmp_path):
    from validation.execution.figure_saves import figure_saves
    from validation.report_drawing import FigureDrawer
    from validation.studies import StudyResult

    ctx, _ = friction
    broken = StudyResult("stability", "no tables")  # its figures read tables it does not have
    with pytest.raises(KeyError, match="straight_starts"):
        FigureDrawer(ctx, tmp_path, render=False).submit("stability", broken)
    with pytest.raises(KeyError, match="straight_starts"):
        with figure_saves() as saver:
            w = FigureDrawer(ctx, tmp_path, render=False, saver=saver)
            w.submit("stability", broken)  # queued: fails in the worker
            w.collect()  # redone here


def test_stolen_figures_are_the_worker_figures_byte_for_byte(friction, tmp_path):
    from validation.execution.figure_saves import figure_saves
    from validation.report_drawing import FigureDrawer

    ctx, res = friction
    stolen, there = tmp_path / "stolen", tmp_path / "worker"
    stolen.mkdir(), there.mkdir()
    with figure_saves() as saver:
        w = FigureDrawer(ctx, there, render=False, saver=saver)
        w.submit("friction", res)
        worker = w.collect()["friction"]
        s = FigureDrawer(ctx, stolen, render=False, saver=saver, steal=True)
        s.in_flight = 0  # the worker takes nothing: collect draws the study here
        s.submit("friction", res)
        assert s._jobs["friction"].fut is None
        here = s.collect()["friction"]
        assert s.stolen == ["friction"]
        assert all(Path(p).read_bytes() for p in here[0])  # written here, not queued to the worker
        saver.flush()
        assert saver.written_in_worker == 0 and saver.written_here == 0
    assert [p.split("/")[-1] for p in here[0]] == [p.split("/")[-1] for p in worker[0]] == ["friction_table2.png"]
    assert here[1] == worker[1]
    assert Path(here[0][0]).read_bytes() == Path(worker[0][0]).read_bytes()


def test_failed_stolen_drawing_raises_as_a_direct_draw(friction, tmp_path):
    from validation.execution.figure_saves import figure_saves
    from validation.report_drawing import FigureDrawer
    from validation.studies import StudyResult

    ctx, _ = friction
    with pytest.raises(KeyError, match="straight_starts"):
        with figure_saves() as saver:
            w = FigureDrawer(ctx, tmp_path, render=False, saver=saver, steal=True)
            w.in_flight = 0
            w.submit("stability", StudyResult("stability", "no tables"))
            w.collect()
    assert w.stolen == ["stability"]


class _LazyFuture(Future):
    """A fake worker's future: the work runs only when its result is asked for (a worker that has
    not started anything the drawer keeps queued)."""

    def __init__(self, fn, args):
        super().__init__()
        self.work = (fn, args)

    def result(self, timeout=None):
        if not self.done():
            fn, args = self.work
            self.set_running_or_notify_cancel()
            try:
                self.set_result(fn(*args))
            except Exception as e:  # noqa: BLE001 -- a failing drawing, as the process pool reports it
                self.set_exception(e)
        return super().result(timeout)


class _SlowSaver:
    def __init__(self):
        self.calls = []

    def call(self, fn, *args):
        self.calls.append(fn.__name__)
        return _LazyFuture(fn, args)


def _fake_figures(name, res, ctx, figdir, render, notes):
    """A small figure per study (a drawing failure for a study named "bad")."""
    import matplotlib.pyplot as plt

    from validation import figstyle

    if name == "bad":
        raise ValueError("bad study: no data")
    figstyle.apply()
    fig, ax = plt.subplots(figsize=(1.5, 1.0))
    ax.plot(np.arange(5.0), res["y"], label=name)
    notes.append(f"{name}: 1 figure")
    return [figstyle.save(fig, figdir / f"{name}.png")]


def _draw_all(tmp_path, tag, names, monkeypatch, saver=None, steal=True):
    from validation import report_figures
    from validation.report_drawing import FigureContext, FigureDrawer

    monkeypatch.setattr(report_figures, "study_figures", _fake_figures)
    figdir = tmp_path / tag
    figdir.mkdir()
    ctx = FigureContext(design=None)
    d = FigureDrawer(ctx, figdir, render=False, saver=saver, steal=steal)
    for i, n in enumerate(names):
        ctx.results[n] = res = {"y": np.linspace(0.0, 1.0 + i, 5)}
        d.submit(n, res)
    return d, d.collect()


def test_slow_worker_studies_are_stolen_files_complete_in_order(tmp_path, monkeypatch):
    names = ["s0", "s1", "s2"]
    _, direct = _draw_all(tmp_path, "direct", names, monkeypatch)
    saver = _SlowSaver()
    d, drawn = _draw_all(tmp_path, "stolen", names, monkeypatch, saver)
    assert saver.calls == ["warm_worker", "draw_study"]  # one drawing in the worker's hands
    assert d.stolen == ["s2", "s1"]  # from the back; s0 drawn by the (fake) worker
    assert d._sent == {"s0"}  # the worker holds only what it was sent
    assert list(drawn) == names
    files = sorted(p.name for p in (tmp_path / "stolen").iterdir())
    expected = ["s0.png", "s1.png", "s2.png"]
    assert files == sorted(p.name for p in (tmp_path / "direct").iterdir()) == expected
    for n in names:
        assert [p.rsplit("/", 1)[1] for p in drawn[n][0]] == [p.rsplit("/", 1)[1] for p in direct[n][0]]
        assert drawn[n][1] == direct[n][1] == [f"{n}: 1 figure"]
        for a, b in zip(drawn[n][0], direct[n][0]):
            assert Path(a).read_bytes() == Path(b).read_bytes()


def test_slow_worker_stolen_failure_raises_as_a_direct_draw(tmp_path, monkeypatch):
    with pytest.raises(ValueError, match="bad study"):
        _draw_all(tmp_path, "direct", ["s0", "bad"], monkeypatch)
    with pytest.raises(ValueError, match="bad study"):
        _draw_all(tmp_path, "stolen", ["s0", "s1", "bad"], monkeypatch, _SlowSaver())  # bad is stolen
    d, drawn = _draw_all(tmp_path, "worker", ["s0"], monkeypatch, _SlowSaver())
    assert d.stolen == [] and list(drawn) == ["s0"]


@pytest.mark.parametrize("idle", [True, False])
def test_by_default_it_steals_only_with_a_core_to_spare(tmp_path, monkeypatch, idle):
    from validation import report_drawing

    monkeypatch.setattr(report_drawing, "idle_core", lambda: idle)
    saver = _SlowSaver()
    d, drawn = _draw_all(tmp_path, "auto", ["s0", "s1", "s2"], monkeypatch, saver, steal=None)
    assert d.stolen == (["s2", "s1"] if idle else [])
    assert list(drawn) == ["s0", "s1", "s2"] and all(drawn[n][1] == [f"{n}: 1 figure"] for n in drawn)
    # not idle: every queued study was sent to the worker at collect
    assert saver.calls.count("draw_study") == (1 if idle else 3)


def test_idle_core_reads_the_load_average(monkeypatch):
    from validation import report_drawing

    monkeypatch.setattr(report_drawing.os, "cpu_count", lambda: 2)
    monkeypatch.setattr(report_drawing.os, "getloadavg", lambda: (1.2, 0.0, 0.0))
    assert report_drawing.idle_core() is True
    monkeypatch.setattr(report_drawing.os, "getloadavg", lambda: (3.6, 0.0, 0.0))
    assert report_drawing.idle_core() is False
    monkeypatch.setattr(report_drawing.os, "cpu_count", lambda: 1)
    monkeypatch.setattr(report_drawing.os, "getloadavg", lambda: (0.0, 0.0, 0.0))
    assert report_drawing.idle_core() is False


def test_stealing_switch(monkeypatch):
    from validation.report_drawing import FigureContext, FigureDrawer, steal_default

    monkeypatch.delenv("VPFEA_FIGURE_STEAL", raising=False)
    assert steal_default() is None and FigureDrawer(FigureContext(None), ".", False).steal is None
    monkeypatch.setenv("VPFEA_FIGURE_STEAL", "1")
    assert steal_default() is True and FigureDrawer(FigureContext(None), ".", False, steal=False).steal is False
    monkeypatch.setenv("VPFEA_FIGURE_STEAL", "0")
    assert steal_default() is False


def test_worker_context_needs_what_was_sent():
    from validation.report_drawing import FigureContext

    c = FigureContext(design=None, results={"convergence": 1})
    assert c.need("convergence") == 1
    with pytest.raises(KeyError, match="ladder"):
        c.need("ladder")
