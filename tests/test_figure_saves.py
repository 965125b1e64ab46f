"""PNGs written by the figure worker process (validation.execution.figure_saves) are the PNGs a
direct save writes; what cannot go to the worker is written here; a failed write raises as a
direct one does; the grid runner's close hooks run before its executor shuts down."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("matplotlib")


def _figure(formatter=None):
    from validation import figstyle

    fig, ax = figstyle.figure(width_in=3.0, height_in=2.2)
    x = np.linspace(0.01, 1.0, 50)
    ax.loglog(x, x**2, label="x^2 (-)")
    ax.set_xlabel(figstyle.label("h", "mm"))
    ax.set_ylabel(figstyle.label("error", "%"))
    ax.set_title("$f_1$ convergence")
    ax.legend()
    if formatter is not None:
        ax.xaxis.set_major_formatter(formatter)
    return fig


def _pixels(path):
    from PIL import Image

    return np.asarray(Image.open(path))


def test_worker_png_equals_direct_png(tmp_path):
    from validation import figstyle
    from validation.execution.figure_saves import active_saver, figure_saves

    direct = figstyle.save(_figure(), tmp_path / "direct.png")
    with figure_saves() as saver:
        assert active_saver() is saver
        queued = figstyle.save(_figure(), tmp_path / "worker.png")
        saver.flush()
        assert saver.written_in_worker == 1 and saver.written_here == 0
    assert active_saver() is None
    a, b = _pixels(direct), _pixels(queued)
    assert a.shape == b.shape and np.array_equal(a, b)


def test_unpicklable_figure_is_written_here(tmp_path):
    from matplotlib.ticker import FuncFormatter

    from validation import figstyle
    from validation.execution.figure_saves import figure_saves

    local = {"n": 0}

    def fmt(x, pos):  # a closure: does not pickle
        local["n"] += 1
        return f"{x:g}"

    with figure_saves() as saver:
        path = figstyle.save(_figure(FuncFormatter(fmt)), tmp_path / "here.png")
        assert not saver._pending  # written at once, in this process
    assert local["n"] > 0 and _pixels(path).ndim == 3


def test_failed_write_raises_at_flush(tmp_path):
    from validation import figstyle
    from validation.execution.figure_saves import figure_saves

    with pytest.raises(FileNotFoundError):
        with figure_saves():
            figstyle.save(_figure(), tmp_path / "no such dir" / "f.png")


def test_runner_close_hooks_run_before_the_executor_closes(tmp_path):
    from validation.execution.runner import GridRunner

    order = []
    r = GridRunner(tmp_path)
    close = r.executor.close
    r.executor.close = lambda: (order.append("executor"), close())
    r.on_close(lambda: order.append("hook"))
    r.close()
    assert order == ["hook", "executor"]
