"""The chart of the cost-against-size study (:mod:`validation.studies.scaling`): drawing only.

:func:`scaling_chart` draws, per size axis measured at two sizes or more (disks per segment,
segments, VP subsegments), the warm median static solve time against the model's own number of unknowns n
on log-log axes, one line per model with its fitted slope p (t = C n^p) in the legend;
non-converged solves are marked with :func:`validation.figstyle.failed` on top of their time.
"""

from __future__ import annotations

import numpy as np

from . import figstyle

__all__ = ["scaling_chart", "AXIS_TITLES"]

#: panel titles of the size axes ({lo}, {hi}: the range measured)
AXIS_TITLES = {
    "disks": "2 segments, {lo} to {hi} disks per segment",
    "segments": "4 disks per segment, {lo} to {hi} segments",
    "subsegments": "prototype (2 x 4 disks), VP {lo} to {hi} subsegments per spacing",
}
#: the size varied along each axis (a ScalingRow field)
_VARIED = {"disks": "disks_per_segment", "segments": "segments", "subsegments": "subsegments"}
#: slopes drawn as faint guides
GUIDE_SLOPES = (1.0, 3.0)


def scaling_chart(data):
    """The figure of :class:`~validation.studies.scaling.ScalingData` ``data`` (rows and fits)."""
    from validation.studies.scaling import AXES
    from validation.studies.scaling_points import MODEL_LABELS, MODELS

    fits = {(f.model, f.axis): f for f in data.fits}
    axes_used = [a for a in AXES if len({getattr(r, _VARIED[a]) for r in data.rows if a in r.axes}) >= 2]
    if not axes_used:
        raise ValueError("scaling_chart: no size axis with two sizes or more to draw")
    fig, axs = figstyle.figure(1, len(axes_used), width_in=4.6 * len(axes_used) + 0.6, height_in=5.6, squeeze=False)
    axs = axs[0]
    failed_drawn = False
    for ax, axis in zip(axs, axes_used):
        for i, m in enumerate(MODELS):
            rs = sorted((r for r in data.rows if r.model == m and axis in r.axes), key=lambda r: r.n)
            if not rs:
                continue
            n = np.array([r.n for r in rs], dtype=float)
            t = figstyle.positive([r.median_s * 1e3 for r in rs])
            f = fits.get((m, axis))
            slope = f"p = {f.p:.2f}" if f is not None else "one size"
            ax.plot(n, t, label=f"{MODEL_LABELS[m]} ({slope})", **figstyle.series(i))
            bad = [k for k, r in enumerate(rs) if not r.converged]
            if bad:
                figstyle.failed(ax, n[bad], t[bad], label=None if failed_drawn else "not converged")
                failed_drawn = True
        on_axis = [r for r in data.rows if axis in r.axes]
        _guides(ax, on_axis)
        ax.set_ylim(*figstyle.log_limits([r.median_s * 1e3 for r in on_axis], pad=2.0))
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(figstyle.label("unknowns n of the model", "-"))
        ax.set_ylabel(figstyle.label("warm static solve time", "ms"))
        sizes = sorted({getattr(r, _VARIED[axis]) for r in data.rows if axis in r.axes})
        ax.set_title(AXIS_TITLES[axis].format(lo=sizes[0], hi=sizes[-1]))
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2, frameon=False)
    fig.suptitle("Cost against robot size: static solve of the scaled prototype (rod 1-1 10 N + gravity)")
    fig.supxlabel(
        "Median of warm solves after one warm-up call; legend p: least-squares slope of log t on log n per panel. "
        f"Beam and solid: gravity only. Machine: {data.machine}",
        fontsize=figstyle.MIN_FONT_PT,
        wrap=True,
    )
    return fig


def _guides(ax, rows) -> None:
    """Faint lines of slope :data:`GUIDE_SLOPES` through the geometric middle of the panel's data."""
    if not rows:
        return
    n = np.array([r.n for r in rows], dtype=float)
    t = np.array([r.median_s * 1e3 for r in rows], dtype=float)
    ok = (n > 0) & (t > 0)
    if not ok.any():
        return
    lo, hi = float(n[ok].min()), float(n[ok].max())
    mid_n, mid_t = np.sqrt(lo * hi), float(np.exp(np.mean(np.log(t[ok]))))
    x = np.array([lo, hi])
    for k, p in enumerate(GUIDE_SLOPES):
        ax.plot(
            x,
            mid_t * (x / mid_n) ** p,
            color=figstyle.GREY,
            lw=0.8,
            ls=(":", "--")[k % 2],
            alpha=0.7,
            label=f"slope {p:g} (guide)",
        )
