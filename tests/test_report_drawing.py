"""A study's figures drawn by the figure worker (validation.report_drawing.FigureDrawer inside
figure_saves) are the figures drawn in this process: same files, same notes, same pixels; a
drawing that fails in the worker is redone here and raises as a direct draw does."""

from __future__ import annotations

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


def test_worker_figures_equal_direct_figures(friction, tmp_path):
    from validation.execution.figure_saves import figure_saves
    from validation.report_drawing import FigureDrawer

    ctx, res = friction
    here, there = tmp_path / "here", tmp_path / "worker"
    here.mkdir(), there.mkdir()
    d = FigureDrawer(ctx, here, render=False)
    d.submit("friction", res)
    direct = d.collect()["friction"]
    with figure_saves() as saver:
        w = FigureDrawer(ctx, there, render=False, saver=saver)
        w.submit("friction", res)
        assert w._jobs["friction"][0] is not None  # went to the worker
        worker = w.collect()["friction"]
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


def test_worker_context_needs_what_was_sent():
    from validation.report_drawing import FigureContext

    c = FigureContext(design=None, results={"convergence": 1})
    assert c.need("convergence") == 1
    with pytest.raises(KeyError, match="ladder"):
        c.need("ladder")
