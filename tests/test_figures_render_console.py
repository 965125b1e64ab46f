"""Issue 26, renders / console / sweep figures: the sweep's charts from hand-built rows (zero
errors, no data, failed solves), a figure that raises is skipped and reported, the render
helpers (magnification, scale bar lengths, the off-screen backend), the renders themselves where
pyvista can render, one progress bar per study (GridRunner and the real ``vpfea validate``)."""

from __future__ import annotations

import os
import re
import subprocess
import sys

import numpy as np
import pytest

from validation import figstyle as fs


def _row(i: int, err: float, n_seg: int = 1, **kw) -> dict:
    """A design row with the keys :func:`validation.sweep.tables.design_row` gives the charts."""
    r = {
        "id": f"d{i:04d}",
        "N": n_seg,
        "n_d": 3 + i,
        "L0/r_h": 1.5 + i,
        "theta_sp": 0.01 * (i + 1),
        "theta": 0.05 * (i + 1),
        "sag/L": 0.002 * (i + 1),
        "sag/theta": 0.04 * (i + 1),
        "rods_converged": True,
        "min_n_coupled": 1 if err is not None and err <= 1 else None,
        "coupled_failed": False,
        "paper_failed": False,
        "act_coupled_n1_pct": err,
        "act_paper_n1_pct": err,
        "sag_n1_pct": err,
        "sag_n2_pct": err,
        "f1_n1_pct": err,
        "speed_ratio_actuated": 10.0 + i,
        "speed_ratio_sag": 5.0 + i,
    }
    r.update(kw)
    return r


def _log_axes_positive(fig) -> None:
    for ax in fig.axes:
        for getter, scale in ((lambda c: c[:, 1], ax.get_yscale()), (lambda c: c[:, 0], ax.get_xscale())):
            if scale != "log":
                continue
            for c in ax.collections:
                off = np.asarray(c.get_offsets(), float)
                if off.size:
                    v = getter(off)
                    assert np.all(v[np.isfinite(v)] > 0), f"non-positive data on a log axis in {ax.get_title()!r}"


def test_error_scatter_draws_with_all_zero_errors():
    """The quick sweep's crash: every error 0 (and the tributary panel empty) draws, no floor points."""
    pytest.importorskip("matplotlib")
    from validation.sweep.sweep_plots import error_scatter

    rows = [_row(i, 0.0, n_seg=1 + i % 3) for i in range(6)]
    fig = error_scatter(rows)
    fs.check_figure(fig)
    _log_axes_positive(fig)
    texts = " ".join(t.get_text() for ax in fig.axes for t in ax.texts)
    assert "6 design(s) with error 0 %" in texts
    assert "not computed in this sweep" in texts  # the tributary panel: nothing computed
    for ax in fig.axes:  # no placeholder floor (the old 1e-4)
        for c in ax.collections:
            off = np.asarray(c.get_offsets(), float)
            assert not np.any(np.isclose(off[:, 1], 1e-4)) if off.size else True
    fig.clf()


def test_error_scatter_mixed_zero_positive_failed():
    pytest.importorskip("matplotlib")
    from validation.sweep.sweep_plots import error_scatter

    rows = [_row(0, 0.0), _row(1, 2.5, 2), _row(2, 0.3, 3), _row(3, None, coupled_failed=True, paper_failed=True)]
    rows[3]["act_coupled_n1_pct"] = rows[3]["act_paper_n1_pct"] = None
    fig = error_scatter(rows)
    fs.check_figure(fig)
    _log_axes_positive(fig)
    ax = fig.axes[0]
    assert ax.get_yscale() == "log"
    failed = [ln for ln in ax.lines if ln.get_marker() == "X"]
    assert failed and np.all(np.asarray(failed[0].get_ydata()) >= ax.get_ylim()[0])
    assert np.all(np.asarray(failed[0].get_ydata()) > 2.5)  # drawn at the top, not at zero
    assert "1 design(s) with error 0 %: not on the log axis" in " ".join(t.get_text() for t in ax.texts)
    fig.clf()


@pytest.mark.parametrize("name", ["trust_map", "gravity_errors", "speed_ratios"])
def test_other_sweep_figures_pass_the_style_checks(name):
    pytest.importorskip("matplotlib")
    from validation.sweep import sweep_plots

    rows = [_row(i, [0.0, 0.5, 3.0, 12.0][i % 4], n_seg=1 + i % 3) for i in range(8)]
    fig = getattr(sweep_plots, name)(rows)
    fs.check_figure(fig)
    _log_axes_positive(fig)
    assert fig.get_suptitle() or any("Design sweep" in ax.get_title() for ax in fig.axes)
    fig.clf()


def test_write_all_skips_and_reports_a_figure_that_cannot_be_drawn(tmp_path, monkeypatch):
    pytest.importorskip("matplotlib")
    from validation.sweep import sweep_plots

    def broken(rows, tol):
        raise ValueError("Data cannot be log-scaled because all values are <= 0")

    figs = list(sweep_plots.FIGURES)
    figs[2] = (figs[2][0], broken)
    monkeypatch.setattr(sweep_plots, "FIGURES", tuple(figs))
    skipped: list[str] = []
    with pytest.warns(RuntimeWarning, match="not drawn"):
        out = sweep_plots.write_all([_row(i, 0.0) for i in range(3)], tmp_path, skipped=skipped)
    names = {os.path.basename(p) for p in out}
    assert "sweep_actuated_errors.png" not in names and "sweep_trust_map.png" in names
    assert any(s.startswith("sweep_actuated_errors.png: ValueError") for s in skipped)
    # the quick sweep has no tributary rows: that map is "not drawn", with its reason
    assert any(s.startswith("sweep_trust_map_tributary.png: not drawn") for s in skipped)
    assert not list(tmp_path.glob(".tmp-*"))


def test_magnification_makes_a_small_sag_visible():
    from validation.render import magnification_for, nice_length

    assert magnification_for(4.7e-3, 0.24) == 10.0  # 47 mm drawn on a 240 mm robot
    assert magnification_for(30e-3, 0.24) == 1.0  # visible as it is: true scale
    assert magnification_for(1e-3, 0.24) * 1e-3 >= 0.15 * 0.24
    assert nice_length(0.06) == 0.05 and nice_length(0.024) == 0.02 and nice_length(0.01) == 0.01


def test_offscreen_backend_asks_for_egl_without_a_display(monkeypatch):
    from validation.render import offscreen_backend

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.delenv("VTK_DEFAULT_OPENGL_WINDOW", raising=False)
    if sys.platform.startswith("linux"):
        assert offscreen_backend() == "vtkEGLRenderWindow"
    monkeypatch.setenv("VTK_DEFAULT_OPENGL_WINDOW", "vtkOSOpenGLRenderWindow")  # the user's choice wins
    assert offscreen_backend() == "vtkOSOpenGLRenderWindow"


_RENDER = r"""
import numpy as np, sys
from vp_model.design import prototype
from validation import render as rnd
d = prototype()
S = len(d.disk_spacings_m)
shape = np.zeros((8, 3)); shape[:, 0] = np.linspace(0.1, 1.0, 8) ** 2
rnd.render_modes(d, {"VP (1 subsegment per spacing)": (8.8, shape, "1st bending, gravity plane x-z"),
                     "beam (4 elements per spacing)": (9.2, shape, "1st bending, gravity plane x-z")},
                 sys.argv[1] + "/modes.png")
b = np.full(S, -0.16)  # about a 4.7 mm sag
rnd.render_robot(d, b, np.zeros(S), sys.argv[1] + "/robot.png", "VP static, test")
rnd.render_cases(d, {"a": (b, np.zeros(S)), "b": (b * 20, np.zeros(S))}, sys.argv[1] + "/cases.png")
"""


def test_renders_draw_without_an_x_server_warning(tmp_path):
    """Mode, robot and case renders: files written, no 'bad X server' line (run in a child so the
    backend choice starts clean)."""
    pytest.importorskip("pyvista")
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "VTK_DEFAULT_OPENGL_WINDOW")}
    p = subprocess.run(
        [sys.executable, "-c", _RENDER, str(tmp_path)], capture_output=True, text=True, env=env, timeout=300
    )
    if p.returncode != 0 and ("OpenGL" in p.stderr or "EGL" in p.stderr or p.returncode < 0):
        pytest.skip(f"pyvista cannot render here: {p.stderr[-300:]}")
    assert p.returncode == 0, p.stderr[-2000:]
    assert "X server" not in p.stderr and "WARN" not in p.stderr, p.stderr[-2000:]
    from PIL import Image

    im = np.asarray(Image.open(tmp_path / "modes.png").convert("L"))
    assert im.shape == (2 * 330, 1500)
    # no empty band: every quarter of the height holds drawing (not only white)
    for q in np.array_split(im, 4, axis=0):
        assert (q < 200).mean() > 1e-3
    for f in ("robot.png", "cases.png"):
        assert (tmp_path / f).stat().st_size > 10_000
    # the case panels are filled: 2 shapes + the key in a 1 x 3 grid, each third holds drawing
    # across most of its width (the robot spans the panel, it is not a thumbnail in the middle)
    cases = np.asarray(Image.open(tmp_path / "cases.png").convert("L"))
    assert cases.shape == (320, 1500)
    for panel in np.array_split(cases, 3, axis=1)[:2]:
        cols = np.flatnonzero((panel < 200).any(axis=0))
        assert cols.size and (cols[-1] - cols[0]) > 0.6 * panel.shape[1]


def test_runner_counts_every_grid_of_a_study_in_one_bar(tmp_path):
    from validation.execution.runner import GridRunner

    bars = []

    class Bar:
        def __init__(self, it=None, total=None, desc=None, leave=True):
            self.total, self.desc, self.n, self.closed = total, desc, 0, False
            bars.append(self)

        def update(self, n=1):
            self.n += n

        def set_postfix_str(self, s, refresh=True):
            self.postfix = s

        def refresh(self):
            pass

        def close(self):
            self.closed = True

    r = GridRunner(tmp_path, "fp", progress=Bar)
    with r.study_progress("demo"):
        r.run("demo", [], lambda p: {})  # an empty grid: no bar
        assert not bars
        r.run("demo", [{"x": 1}], lambda p: {"y": 1}, desc="one")
        r.run("demo", [{"x": 2}, {"x": 3}], lambda p: {"y": 1}, desc="two")
        with r.study_progress("nested"):  # a study run inside another counts into the outer bar
            r.run("other", [{"x": 4}], lambda p: {"y": 1}, desc="three")
    assert len(bars) == 1 and bars[0].desc == "demo"
    assert bars[0].total == 4 and bars[0].n == 4 and bars[0].closed
    r.run("solo", [{"x": 5}], lambda p: {"y": 1})  # outside a study: a bar per grid, as before
    assert len(bars) == 2 and bars[1].closed


_BAR = re.compile(r"^\s*([^:\r\n]+?):\s+\d+%\|")


def test_quick_validate_prints_one_bar_per_study_and_no_vtk_warning(tmp_path):
    """The real ``vpfea validate --quick --only friction --no-render``: one bar (friction), no
    nested empty bars, no X-server line; ``--json`` keeps stdout to the JSON alone."""
    env = dict(os.environ, MPLBACKEND="Agg")
    cmd = [sys.executable, "-m", "validation.cli", "validate", "--quick", "--only", "friction", "--no-render"]
    cache = str(tmp_path / "cache")
    p = subprocess.run(
        [*cmd, "--out", str(tmp_path / "r"), "--cache", cache], capture_output=True, text=True, env=env, timeout=600
    )
    assert p.returncode == 0, p.stderr[-2000:]
    lines = [ln for ln in re.split(r"[\r\n]", p.stderr) if ln.strip()]
    descs = {m.group(1).strip() for ln in lines if (m := _BAR.match(ln))}
    assert descs == {"friction"}, descs
    assert not any(re.search(r"\b0/1\b", ln) for ln in lines)
    assert "X server" not in p.stderr
    q = subprocess.run(
        [*cmd, "--out", str(tmp_path / "j"), "--cache", cache, "--json"],
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
    )
    assert q.returncode == 0, q.stderr[-2000:]
    import json

    json.loads(q.stdout)  # stdout is the JSON and nothing else
    assert not _BAR.search(q.stderr) and "X server" not in q.stderr


_SOLID = r"""
import json, sys
import numpy as np
import pyvista as pv
from validation import render as rnd

texts = []
orig_text, orig_mesh = pv.Plotter.add_text, pv.Plotter.add_mesh
pv.Plotter.add_text = lambda self, t, *a, **k: (texts.append(t), orig_text(self, t, *a, **k))[1]
def add_mesh(self, mesh, *a, **k):
    if k.get("scalar_bar_args"):
        texts.append(k["scalar_bar_args"].get("title", ""))
    return orig_mesh(self, mesh, *a, **k)
pv.Plotter.add_mesh = add_mesh
m = pv.Box(bounds=(-0.004, 0.004, -0.004, 0.004, 0.0, 0.24), level=4).cast_to_unstructured_grid()
z = np.asarray(m.points)[:, 2]
m["displacement_m"] = np.column_stack([-(z / 0.24) ** 2 * 4.4e-3, 0 * z, 0 * z])
m.save(sys.argv[1] + "/solid.vtu")
rnd.render_solid(sys.argv[1] + "/solid.vtu", sys.argv[1] + "/solid.png", scale=10.0)
print(json.dumps(texts))
"""


def test_render_solid_labels_in_words_with_magnification(tmp_path):
    """The full run's solid render: the colourbar and the note say "displacement magnitude (mm)"
    (VTK drew "|u|" as a bare "u"), the magnification and the drawn size are stated."""
    pytest.importorskip("pyvista")
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "VTK_DEFAULT_OPENGL_WINDOW")}
    p = subprocess.run(
        [sys.executable, "-c", _SOLID, str(tmp_path)], capture_output=True, text=True, env=env, timeout=300
    )
    if p.returncode != 0 and ("OpenGL" in p.stderr or "EGL" in p.stderr or p.returncode < 0):
        pytest.skip(f"pyvista cannot render here: {p.stderr[-300:]}")
    assert p.returncode == 0, p.stderr[-2000:]
    import json

    texts = json.loads(p.stdout.strip().splitlines()[-1])
    assert "displacement magnitude (mm)" in texts
    assert not any("|" in t for t in texts), texts
    note = next(t for t in texts if "magnified" in t)
    assert "x 10" in note and "drawn as 44 mm" in note and "4.40 mm" in note
    assert (tmp_path / "solid.png").stat().st_size > 10_000
    assert "X server" not in p.stderr
