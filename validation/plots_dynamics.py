"""Charts of the actuated dynamics study (:mod:`validation.studies.actuated_dynamics`), drawn
from its tables: frequencies against tension, their errors against the rods reference, the step
responses' disk-8 trajectories and the dynamic Pareto chart.  Drawing only; the style is
:mod:`validation.figstyle`.  Every function returns ``(fig, axes)``; :func:`study_figures` saves
the study's figures into a directory (what the report calls).
"""

from __future__ import annotations

import functools
import math
import re
from pathlib import Path

import numpy as np

from . import figstyle

__all__ = [
    "dynamics_frequencies",
    "dynamics_frequency_errors",
    "dynamics_steps",
    "dynamics_pareto",
    "study_figures",
]

REFERENCE = "rods, free holes (reference)"
_FREQ = re.compile(r"f(\d+)_hz")
UNSTABLE = "unstable linearisation (real parts shown)"


def _vp_variants(rows) -> list[str]:
    return list(dict.fromkeys(r["model"] for r in rows if r["model"].startswith("VP")))


def _models(rows) -> list[str]:
    """Every model of the rows in one order (reference, tied holes, VP paper, VP coupled, the rest)."""
    names = list(dict.fromkeys(r["model"] for r in rows))
    head = [m for m in (REFERENCE, "rods, tied holes") if m in names]
    vps = [m for c in ("paper", "coupled") for m in names if m.startswith(f"VP {c}")]
    return head + vps + [m for m in names if m not in head and m not in vps]


#: colour per family: the contact model by colour, its subsegments by line style and marker
_FAMILY_COLOR = {"paper": figstyle.PALETTE[3], "coupled": figstyle.PALETTE[0]}
_N_STYLE = (("-", "o"), ("--", "s"), (":", "^"), ("-.", "D"))


def _styles(rows) -> dict:
    """model -> line style, the same in every chart of the study: the reference black, the tied
    holes orange, the VP's paper contact vermillion and its coupled contact blue (one subsegment
    solid, more dashed, dotted, ...), anything else from the remaining colours."""
    out, k = {}, 0
    rest = [c for c in figstyle.PALETTE[:-1] if c not in (*_FAMILY_COLOR.values(), figstyle.PALETTE[1])]
    for m in _models(rows):
        if m == REFERENCE:
            out[m] = {"color": figstyle.REFERENCE_COLOR, "marker": "o", "linestyle": "-"}
        elif m == "rods, tied holes":
            out[m] = {"color": figstyle.PALETTE[1], "marker": "s", "linestyle": "-"}
        elif m.startswith("VP ") and m.split()[1] in _FAMILY_COLOR:
            fam = m.split()[1]
            i = sum(1 for o in out if o.startswith(f"VP {fam}"))
            ls, mk = _N_STYLE[i % len(_N_STYLE)]
            out[m] = {"color": _FAMILY_COLOR[fam], "marker": mk, "linestyle": ls}
        else:
            out[m] = {
                "color": rest[k % len(rest)],
                "marker": figstyle.MARKERS[(k + 5) % len(figstyle.MARKERS)],
                "linestyle": "-",
            }
            k += 1
    return out


def _finest(variants: list[str], contact: str) -> list[str]:
    """The n = 1 and the finest variant of one contact (the frequency chart keeps to 8 series)."""
    vs = [v for v in variants if v.startswith(f"VP {contact}")]
    return list(dict.fromkeys(vs[:1] + vs[-1:]))


def _panels(rows):
    """(rod, first mode, last mode) per panel: modes 1-2 of every rod, then 3-4 where compared."""
    out = []
    for rod in dict.fromkeys(r["rod"] for r in rows):
        n = max((int(m[1]) for r in rows if r["rod"] == rod for m in map(_FREQ.fullmatch, r) if m), default=2)
        out += [(rod, a, min(a + 1, n)) for a in range(1, n + 1, 2)]
    return out


def _grid(n: int, width_in: float, height_in: float):
    ncols = min(n, 2 if n == 4 else 3)
    nrows = int(math.ceil(n / ncols))
    fig, axs = figstyle.figure(nrows, ncols, width_in=width_in, height_in=height_in * nrows, squeeze=False)
    axs = list(axs.ravel())
    for ax in axs[n:]:
        ax.set_visible(False)
    return fig, axs[:n]


def _title(rod, a, b) -> str:
    return f"rod {rod}, modes {a}-{b}" if b > a else f"rod {rod}, mode {a}"


def _unstable(ax, pts: dict) -> None:
    """Unstable points (model -> [(x, y)]) as failed markers in their model's colour, one legend entry."""
    first = True
    for color, xy in pts.items():
        if xy:
            figstyle.failed(ax, *zip(*xy), color=color, label=UNSTABLE if first else None)
            first = False


def _plain_log(axis, lim: tuple[float, float]) -> None:
    """Plain numbers on a log axis (0.5, 1, 2, 5 rather than 5 x 10^-1); minor ticks labelled
    2 and 5, or every one where the axis spans less than a decade (``lim``: its final limits)."""
    from matplotlib import ticker

    every = lim[1] / lim[0] < 10 if lim[0] > 0 else False
    # module-level functions, not lambdas: the figure pickles (figures are written by a worker process)
    axis.set_major_formatter(ticker.FuncFormatter(_plain))
    axis.set_minor_formatter(ticker.FuncFormatter(functools.partial(_plain_minor, every=every)))


def _plain(v, _pos=None) -> str:
    return f"{v:g}"


def _plain_minor(v, _pos=None, *, every: bool = False) -> str:
    return f"{v:g}" if every or f"{v:.0e}"[0] in "25" else ""


def dynamics_frequencies(rows: list[dict], *, title: str = ""):
    """Natural frequency (Hz) against rod tension (N): a panel per rod and mode pair, a line per
    model (the pair's lower mode filled markers, the upper hollow); unstable linearisations drawn
    as failed markers at their real parts; the beam model at 0 N only.  The VP at n = 1 and its
    finest subsegments only (every variant is in :func:`dynamics_frequency_errors`)."""
    panels = _panels(rows)
    styles = _styles(rows)
    vps = _vp_variants(rows)
    shown = set(_finest(vps, "paper") + _finest(vps, "coupled"))
    models = [m for m in styles if not m.startswith("VP") or m in shown]
    fig, axs = _grid(len(panels), 9.6, 3.4)
    for ax, (rod, a, b) in zip(axs, panels):
        bad = {}
        for model in models:
            rs = sorted((r for r in rows if r["rod"] == rod and r["model"] == model), key=lambda r: r["tension_n"])
            st = styles[model]
            for k in range(a, b + 1):
                pts = [(r["tension_n"], r.get(f"f{k}_hz"), r["stable"] is not False) for r in rs]
                good = [(t, f) for t, f, ok in pts if ok and f is not None]
                bad.setdefault(st["color"], []).extend((t, f) for t, f, ok in pts if not ok and f is not None)
                if good:
                    t, f = zip(*good)
                    ax.plot(t, f, **st, mfc=st["color"] if k == a else "none", label=model if k == a else None)
        _unstable(ax, bad)
        ax.set_title(_title(rod, a, b))
        ax.set_xlabel(figstyle.label("tension", "N"))
        ax.set_ylabel(figstyle.label("natural frequency", "Hz"))
    _legend(fig, axs)
    fig.suptitle(
        title
        or "Natural frequencies against tension (g = 9.81 m/s$^2$): VP against the rods reference\n"
        "filled markers: the lower mode of each pair, hollow: the upper"
    )
    return fig, axs


def _legend(fig, axs):
    """One legend for all panels, below them (entries unique)."""
    h, lab = [], []
    for ax in axs:
        for hi, li in zip(*ax.get_legend_handles_labels()):
            if li not in lab:
                h.append(hi)
                lab.append(li)
    if h:
        fig.legend(h, lab, loc="outside lower center", ncols=min(4, len(h)))


def pair_error(row: dict, a: int, b: int):
    """max |f_k error| (%) over the modes a..b of a row (None if one is missing)."""
    e = [row.get(f"f{k}_error_pct") for k in range(a, b + 1)]
    return None if any(x is None for x in e) else max(abs(x) for x in e)


def dynamics_frequency_errors(rows: list[dict], *, tol_pct: float | None = None, title: str = ""):
    """|frequency error| (%) against the rods reference (free holes, modes matched by shape)
    against tension, the worst mode of each pair: a panel per rod and mode pair, a line per VP
    variant and the tied-hole reference (log axis; errors of exactly 0 left out); unstable
    linearisations as failed markers; ``tol_pct`` the verdict's threshold (first two modes)."""
    panels = _panels(rows)
    styles = _styles(rows)
    models = [m for m in styles if m != REFERENCE and not m.startswith("beam")]
    fig, axs = _grid(len(panels), 9.6, 3.4)
    for ax, (rod, a, b) in zip(axs, panels):
        bad = {}
        for model in models:
            rs = sorted((r for r in rows if r["rod"] == rod and r["model"] == model), key=lambda r: r["tension_n"])
            pts = [(r["tension_n"], pair_error(r, a, b), r["stable"] is not False) for r in rs]
            good = [(t, e) for t, e, ok in pts if ok and e is not None and e > 0]
            bad.setdefault(styles[model]["color"], []).extend((t, e) for t, e, ok in pts if not ok and e)
            if good:
                t, e = zip(*good)
                ax.plot(t, e, **styles[model], label=model)
        _unstable(ax, bad)
        if tol_pct and a == 1:
            ax.axhline(tol_pct, color=figstyle.GREY, lw=0.8, ls="--", label=f"{tol_pct:g} % (verdict threshold)")
        ax.set_yscale("log")
        _plain_log(ax.yaxis, ax.get_ylim())
        ax.set_title(_title(rod, a, b))
        ax.set_xlabel(figstyle.label("tension", "N"))
        ax.set_ylabel(figstyle.label("|frequency error|", "%"))
    _legend(fig, axs)
    fig.suptitle(title or "Frequency error against the rods reference (free holes), worst mode of each pair")
    return fig, axs


def dynamics_steps(rows: list[dict], trajectories: dict, *, window_s: float | None = 0.6, title: str = ""):
    """Disk-8 x (mm) against time (s) of every step run over its first ``window_s`` seconds (None:
    the whole record; 2.56 s hold ~23 periods, unreadable overlaid): a panel per (case, mu), a line
    per model (the reference black); runs that failed are listed in the panel."""
    keys = list(dict.fromkeys((r["case"], r["mu"]) for r in rows))
    styles = _styles(rows)
    fig, axs = _grid(len(keys), 9.6, 3.2)
    for ax, (case, mu) in zip(axs, keys):
        failed = []
        for model, st in styles.items():
            tr = trajectories.get(f"{model}|{case}|{mu}")
            if tr is None:
                if any(r["model"] == model and r["case"] == case and r["mu"] == mu for r in rows):
                    failed.append(model)
                continue
            t, x = np.asarray(tr["t_s"]), np.asarray(tr["tip_m"])[:, 0] * 1e3
            m = t <= (window_s if window_s else math.inf) + 1e-9
            ax.plot(t[m], x[m], color=st["color"], linestyle=st["linestyle"], lw=1.0, label=model)
        if failed:
            ax.text(0.01, 0.02, "failed: " + "; ".join(failed), transform=ax.transAxes, fontsize=8, va="bottom")
        ax.set_title(f"{case}, mu = {mu:g}")
        ax.set_xlabel(figstyle.label("time", "s"))
        ax.set_ylabel(figstyle.label("disk 8 x", "mm"))
    _legend(fig, axs)
    t_end = max((r["t_end_s"] or 0 for r in rows if r.get("t_end_s")), default=0)
    shown = f", the first {window_s:g} s of {t_end:g} s" if window_s and t_end > window_s else ""
    fig.suptitle(title or f"Step responses from the zero-tension equilibrium (Sec. 6.3): disk 8 (tip) x{shown}")
    return fig, axs


def dynamics_pareto(rows: list[dict], *, title: str = ""):
    """Runtime per simulated second (s/s) against the dominant-frequency error (%) and against the
    step-response error (RMS of the disk-8 x difference over the reference's first period, % of the
    step: the rise and first overshoot), every step run that has
    a reference; the reference's own runtime as a vertical line (its error is 0 by definition)."""
    fig, axs = figstyle.figure(1, 2, width_in=9.6, height_in=4.0, squeeze=False)
    axs = list(axs.ravel())
    styles = _styles(rows)
    models = _vp_variants(rows)
    ref = [r["runtime_per_simulated_s"] for r in rows if r["model"] == REFERENCE and r["converged"]]
    several = len({r["case"] for r in rows}) > 1
    for ax, (col, name) in zip(
        axs,
        (("frequency_error_pct", "|dominant frequency error|"), ("step_error_pct", "first-period trajectory error")),
    ):
        lx, ly, lt = [], [], []
        for model in models:
            rs = [r for r in rows if r["model"] == model and r.get(col) is not None and r["converged"]]
            x = figstyle.positive([r["runtime_per_simulated_s"] for r in rs])
            y = figstyle.positive([abs(r[col]) for r in rs])
            m = np.isfinite(x) & np.isfinite(y)
            if m.any():
                st = styles[model]
                ax.plot(x[m], y[m], linestyle="none", marker=st["marker"], color=st["color"], label=model)
                lx += list(x[m])
                ly += list(y[m])
                lt += [r["case"] for r, k in zip(rs, m) if k]
        for j, t in enumerate(ref):
            ax.axvline(
                t, color=figstyle.REFERENCE_COLOR, ls=":", lw=1.0, label=f"{REFERENCE}: error 0" if j == 0 else None
            )
        ax.set_xscale("log")
        ax.set_yscale("log")
        _plain_log(ax.xaxis, ax.get_xlim())
        _plain_log(ax.yaxis, ax.get_ylim())
        ax.set_xlabel(figstyle.label("runtime per simulated second", "s/s"))
        ax.set_ylabel(figstyle.label(name, "%"))
        if several:
            figstyle.place_labels(ax, lx, ly, lt)
    axs[0].set_title("frequency")
    axs[1].set_title("trajectory")
    _legend(fig, axs)
    fig.suptitle(title or "Dynamic Pareto: runtime against error (10 N step runs, frictionless)")
    return fig, axs


def study_figures(res, figdir: Path) -> list[str]:
    """Draw and save the study's figures (PNG) into ``figdir``; returns the paths."""
    from .studies.actuated_dynamics import FREQ_TOL_PCT

    data = res.data
    out = []
    if data is None:
        return out
    freq, steps = data.frequencies, data.steps
    if freq:
        out.append(figstyle.save(dynamics_frequencies(freq)[0], Path(figdir) / "dynamics_frequencies.png"))
    if any(r["max_abs_error_pct"] for r in freq):
        fig, _ = dynamics_frequency_errors(freq, tol_pct=FREQ_TOL_PCT)
        out.append(figstyle.save(fig, Path(figdir) / "dynamics_frequency_errors.png"))
    if data.trajectories:
        fig, _ = dynamics_steps(steps, data.trajectories)
        out.append(figstyle.save(fig, Path(figdir) / "dynamics_steps.png"))
    if any(r.get("frequency_error_pct") is not None for r in steps):
        fig, _ = dynamics_pareto([r for r in steps if r["mu"] == 0])
        out.append(figstyle.save(fig, Path(figdir) / "dynamics_pareto.png"))
    return out
