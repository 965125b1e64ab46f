"""The suite's figure style: one place for sizes, fonts, colours, markers and the checks.

Every figure of the report goes through this module (:func:`figure`, :func:`series`,
:func:`save`), so that a reader meets the same conventions everywhere:

* **sizes and fonts**: figures are saved at :data:`DPI` with fonts of at least
  :data:`MIN_FONT_PT` points at the saved size (base 9 pt, legends and ticks 8 pt);
* **colours**: the Okabe-Ito palette (distinguishable with the common colour-vision
  deficiencies), combined with markers and line styles so that up to
  ``len(PALETTE) * len(LINESTYLES)`` series stay distinct; where a figure would carry more than
  :data:`MAX_SERIES_PER_AXES` series it is split into panels (small multiples) by its caller;
* **honest content**: failed or non-converged points are drawn with :func:`failed` (a distinct
  hollow marker with its own legend entry), never as data at zero; log axes only for positive
  data (:func:`positive`);
* **words**: axis labels name the quantity and its unit (:func:`label`: ``"tip error (mm)"``),
  titles name the model and the case.

:func:`check_figure` is what the figure tests assert: every text at least
:data:`MIN_FONT_PT`, every axis with data labelled with a unit, legend entries unique, no NaN
or inf in plotted data.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable

import numpy as np

__all__ = [
    "PALETTE",
    "MARKERS",
    "LINESTYLES",
    "DPI",
    "MIN_FONT_PT",
    "MAX_SERIES_PER_AXES",
    "apply",
    "figure",
    "series",
    "failed",
    "label",
    "positive",
    "save",
    "check_figure",
    "FigureCheckError",
    "place_labels",
    "overlapping_texts",
]

#: Okabe & Ito (2008) colour-blind-safe palette (black last: references).
PALETTE = ("#0072B2", "#E69F00", "#009E73", "#D55E00", "#CC79A7", "#56B4E9", "#F0E442", "#000000")
#: Marker cycle (filled, then hollow shapes stay distinct in greyscale too).
MARKERS = ("o", "s", "^", "D", "v", "P", "h", "*")  # "X" is kept for failed points
#: Line-style cycle, combined with the palette for more series than colours.
LINESTYLES = ("-", "--", ":", "-.")
#: Saved resolution (dots per inch).
DPI = 150
#: Smallest font at the saved size (pt).
MIN_FONT_PT = 8.0
#: Above this many series one axes gets crowded: callers split into panels.
MAX_SERIES_PER_AXES = 8
#: Colour of reference lines (the exact reference, published values).
REFERENCE_COLOR = "#000000"
#: Neutral grey (remainders, unexplained parts, guides).
GREY = "#7F7F7F"

_RC = {
    "font.size": 9.0,
    "axes.titlesize": 9.5,
    "axes.labelsize": 9.0,
    "xtick.labelsize": 8.0,
    "ytick.labelsize": 8.0,
    "legend.fontsize": 8.0,
    "legend.title_fontsize": 8.0,
    "figure.titlesize": 10.0,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "grid.linewidth": 0.5,
    "lines.linewidth": 1.3,
    "lines.markersize": 5.0,
    "savefig.dpi": DPI,
    "figure.dpi": 100,
    "axes.prop_cycle": None,  # set in apply()
}


def apply() -> None:
    """Set matplotlib's rcParams to the suite's style (idempotent)."""
    import matplotlib as mpl
    from cycler import cycler

    rc = dict(_RC)
    rc["axes.prop_cycle"] = cycler(color=list(PALETTE))
    mpl.rcParams.update(rc)


def figure(nrows: int = 1, ncols: int = 1, *, width_in: float = 6.4, height_in: float = 4.2, **kw):
    """(fig, axes) in the suite's style, constrained layout; ``axes`` is an array when there are panels."""
    import matplotlib.pyplot as plt

    apply()
    fig, axes = plt.subplots(nrows, ncols, figsize=(width_in, height_in), constrained_layout=True, **kw)
    return fig, axes


def series(i: int) -> dict:
    """Line/marker keywords of the ``i``-th series: colour, marker and line style all cycle, so
    that no two of the first ``len(PALETTE) * len(LINESTYLES)`` series look alike."""
    n = len(PALETTE) - 1  # black is kept for references
    return {
        "color": PALETTE[i % n],
        "marker": MARKERS[(i + 3 * (i // n)) % len(MARKERS)],
        "linestyle": LINESTYLES[(i // n) % len(LINESTYLES)],
    }


def failed(ax, x, y, *, color=None, label: str | None = "failed (not converged)"):
    """Draw failed / non-converged points: hollow red-bordered crosses, their own legend entry.

    ``y`` is where they sit on the axes (for example the top of the axis, never zero)."""
    x = np.atleast_1d(np.asarray(x, dtype=float))
    y = np.atleast_1d(np.asarray(y, dtype=float))
    if not x.size:
        return None
    return ax.plot(
        x, y, linestyle="none", marker="X", ms=8, mfc="none", mew=1.5, color=color or PALETTE[3], label=label
    )[0]


def label(quantity: str, unit: str) -> str:
    """An axis label: ``quantity (unit)``; ``unit`` "-" for a dimensionless quantity."""
    return f"{quantity} ({unit})"


def positive(values) -> np.ndarray:
    """``values`` as floats with every value <= 0 or non-finite replaced by NaN (for log axes:
    a zero error is drawn as a note, not as a point at an arbitrary floor)."""
    v = np.asarray(values, dtype=float)
    return np.where(np.isfinite(v) & (v > 0), v, np.nan)


def save(fig, path) -> str:
    """Save ``fig`` at :data:`DPI` (PNG), close it, return the path.  Inside
    :func:`validation.execution.figure_saves.figure_saves` the PNG is written by a worker process
    (the same figure, pickled): the file exists once that block flushes."""
    import matplotlib.pyplot as plt

    from .execution.figure_saves import active_saver

    saver = active_saver()
    if saver is None or not saver.submit(fig, path, DPI):
        fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return str(path)


class FigureCheckError(AssertionError):
    """A figure breaks the suite's figure rules (the message lists every breach)."""


_UNIT = re.compile(r"\(([^()]+)\)\s*$|\[[^\]]+\]\s*$")


def _texts(fig) -> Iterable:
    for t in fig.findobj(lambda a: hasattr(a, "get_fontsize") and hasattr(a, "get_text")):
        if t.get_visible() and str(t.get_text()).strip():
            yield t


def check_figure(fig, *, min_font_pt: float = MIN_FONT_PT, units: bool = True) -> list[str]:
    """The rules a figure of the report must meet; raises :class:`FigureCheckError` listing breaches.

    * every visible text at least ``min_font_pt`` points;
    * every axes that carries data has x and y labels, and (``units``) each ends in a unit in
      parentheses or brackets (``"(mm)"``, ``"(-)"``) unless its ticks are category names;
    * legend entries unique within an axes;
    * no NaN or inf in the plotted line data (NaN gaps are allowed only as deliberate
      separators: a line whose every value is NaN is an error).
    Returns the list of axis labels checked (for the tests' own assertions).
    """
    problems, labels = [], []
    for t in _texts(fig):
        if t.get_fontsize() < min_font_pt - 1e-9:
            problems.append(f"text {t.get_text()[:30]!r} at {t.get_fontsize():.1f} pt < {min_font_pt} pt")
    for ax in fig.axes:
        if ax.get_label() == "<colorbar>":
            continue
        has_data = bool(ax.lines or ax.collections or ax.patches or ax.images)
        if not has_data:
            continue
        for axis_name, text, ticks in (
            ("x", ax.get_xlabel(), ax.get_xticklabels()),
            ("y", ax.get_ylabel(), ax.get_yticklabels()),
        ):
            categorical = any(
                tl.get_text() and not re.fullmatch(r"[\s\d.,eE+\-−×^{}$\\mathrtx10]*", tl.get_text()) for tl in ticks
            )
            if not text and not categorical:
                problems.append(f"axes {ax.get_title()[:30]!r}: no {axis_name} label")
            elif text and units and not categorical and not _UNIT.search(text):
                problems.append(f"axes {ax.get_title()[:30]!r}: {axis_name} label {text!r} has no unit")
            if text:
                labels.append(text)
        leg = ax.get_legend()
        if leg is not None:
            names = [t.get_text() for t in leg.get_texts()]
            dup = sorted({n for n in names if names.count(n) > 1})
            if dup:
                problems.append(f"axes {ax.get_title()[:30]!r}: legend entries repeated: {dup}")
        for line in ax.lines:
            y = np.asarray(line.get_ydata(), dtype=float)
            x = np.asarray(line.get_xdata(), dtype=float)
            if y.size and (np.all(np.isnan(y)) or np.all(np.isnan(x))):
                problems.append(f"axes {ax.get_title()[:30]!r}: line {line.get_label()!r} is all NaN")
            if np.any(np.isinf(y)) or np.any(np.isinf(x)):
                problems.append(f"axes {ax.get_title()[:30]!r}: line {line.get_label()!r} has inf values")
    if problems:
        raise FigureCheckError("; ".join(problems))
    return labels


def log_limits(values, pad: float = 1.5) -> tuple[float, float]:
    """(low, high) for a log axis around the positive finite ``values`` (padded by ``pad``)."""
    v = positive(values)
    v = v[np.isfinite(v)]
    if not v.size:
        return 1e-3, 1.0
    lo, hi = float(v.min()) / pad, float(v.max()) * pad
    if math.isclose(lo, hi):
        lo, hi = lo / 10, hi * 10
    return lo, hi


#: candidate label offsets (points) around a marker, with the alignment that keeps the text
#: on that side: tried in this order, then at twice the distance
_LABEL_OFFSETS = (
    (5, 4, "left", "bottom"),
    (5, -4, "left", "top"),
    (-5, 4, "right", "bottom"),
    (-5, -4, "right", "top"),
    (0, 7, "center", "bottom"),
    (0, -7, "center", "top"),
    (8, 0, "left", "center"),
    (-8, 0, "right", "center"),
)


def place_labels(ax, x, y, texts, *, fontsize: float = MIN_FONT_PT, color=None) -> list:
    """Annotate the points (x, y) of ``ax`` with ``texts`` without overlaps: each label takes the
    first of a ring of offsets (then a ring twice as far) where it neither overlaps a label already
    placed nor a marker of ``ax`` and stays inside the axes; where none is free, the least
    overlapping one.  Call it once the axes' limits are final (it draws the figure to measure).
    The labels are left out of the layout (``in_layout=False``).  Returns the annotations."""
    fig = ax.figure
    fig.draw_without_rendering()  # the layout and the text sizes, without rasterising the figure
    renderer = fig.canvas.get_renderer()
    scale = fig.dpi / 72.0
    obstacles = []
    for line in ax.lines:
        if line.get_marker() in (None, "", " ", "None", "none"):
            continue
        xy = np.asarray(line.get_xydata(), dtype=float)
        if not xy.size:
            continue
        disp = line.get_transform().transform(xy)
        r = 0.5 * line.get_markersize() * scale
        for px, py in disp[np.all(np.isfinite(disp), axis=1)]:
            obstacles.append((px - r, py - r, px + r, py + r))
    axbox = ax.get_window_extent(renderer)
    placed, out = [], []

    def overlap(b, o):
        w = min(b[2], o[2]) - max(b[0], o[0])
        h = min(b[3], o[3]) - max(b[1], o[1])
        return w * h if w > 0 and h > 0 else 0.0

    for xi, yi, text in zip(x, y, texts):
        if not (np.isfinite(xi) and np.isfinite(yi)):
            continue
        ann = ax.annotate(
            str(text), (xi, yi), xytext=(0, 0), textcoords="offset points", fontsize=fontsize, color=color
        )
        ann.set_in_layout(False)
        best = None
        for k in (1.0, 2.0):
            for dx, dy, ha, va in _LABEL_OFFSETS:
                ann.xyann = (dx * k, dy * k)
                ann.set_ha(ha)
                ann.set_va(va)
                bb = ann.get_window_extent(renderer)
                b = (bb.x0, bb.y0, bb.x1, bb.y1)
                # a gap of ~2 pt to labels already placed: "4" and "8" side by side read as "48"
                g = 2.0 * scale
                bg = (b[0] - g, b[1] - g, b[2] + g, b[3] + g)
                cost = sum(overlap(bg, o) for o in placed) + sum(overlap(b, o) for o in obstacles)
                outside = (b[2] - b[0]) * (b[3] - b[1]) - overlap(b, (axbox.x0, axbox.y0, axbox.x1, axbox.y1))
                cost += 10.0 * max(outside, 0.0)
                if best is None or cost < best[0] - 1e-9:
                    best = (cost, dx * k, dy * k, ha, va, b)
                if cost == 0.0:
                    break
            if best[0] == 0.0:
                break
        _, dx, dy, ha, va, b = best
        ann.xyann = (dx, dy)
        ann.set_ha(ha)
        ann.set_va(va)
        placed.append(b)
        out.append(ann)
    return out


def overlapping_texts(texts, renderer=None) -> list[tuple[str, str]]:
    """Pairs of the given text artists whose drawn boxes overlap (for the figure tests)."""
    texts = [t for t in texts if t.get_visible() and str(t.get_text()).strip()]
    if not texts:
        return []
    fig = texts[0].figure
    if renderer is None:
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
    boxes = [t.get_window_extent(renderer) for t in texts]
    pairs = []
    for i in range(len(texts)):
        for j in range(i + 1, len(texts)):
            if boxes[i].overlaps(boxes[j]):
                pairs.append((texts[i].get_text(), texts[j].get_text()))
    return pairs
