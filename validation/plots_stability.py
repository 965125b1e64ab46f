"""Charts of the friction and stability studies: Table 2 cross-predictions, the friction
contraction, the tension sweep, the contact regularization and the straight starts."""

from __future__ import annotations

import math

import numpy as np

from . import figstyle
from .plot_helpers import _FAMILY_STYLE, _QUANTITY_NAMES, _axes, _series, _style_axes, _vp_paper_model, save  # noqa: F401


def friction_table2(res, ax=None):
    """Table 2: error per iteration, paper vs ours (fitted and predicted), log scale."""
    fig, ax = _style_axes(ax, figsize=(6.8, 4.4))
    rows = res.tables["table2"]
    it = [r["iteration"] for r in rows]
    mu = res.data.mu
    for col, c in (("T11", figstyle.PALETTE[0]), ("T22", figstyle.PALETTE[3])):
        rod = "1-1" if col == "T11" else "2-2"
        other = "T22" if col == "T11" else "T11"
        ax.semilogy(
            it,
            figstyle.positive([r[f"paper_{col}_pct"] for r in rows]),
            "o" if col == "T11" else "s",
            color=c,
            ms=7,
            mfc="none",
            label=f"paper, T$_{{{rod}}}$ = 30 N",
        )
        ax.semilogy(
            it,
            figstyle.positive([r[f"fitted_{col}_pct"] for r in rows]),
            "-",
            color=c,
            label=f"ours, mu = {mu[col]:.3g} (fitted to this column)",
        )
        ax.semilogy(
            it,
            figstyle.positive([r[f"predicted_{col}_pct"] for r in rows]),
            "--",
            color=c,
            alpha=0.8,
            label=f"ours, mu = {mu[other]:.3g} (fitted to the other: prediction)",
        )
    ax.axhline(1.0, color=figstyle.REFERENCE_COLOR, lw=0.6, ls=":")
    ax.set_xlabel(figstyle.label("contact/friction iteration", "-"))
    ax.set_ylabel(figstyle.label("max contact-force error vs iteration 10", "%"))
    ax.set_title("VP contact/friction iteration, one rod at 30 N (Table 2): paper vs ours")
    ax.legend()
    return fig, ax


def tension_sweep(rows, ax=None, model: str | None = None):
    """Tip x against tension per rod (log tension axis).  Converged points are joined only
    within one regime (below or above the core span's Euler load, never across it); failed
    solves are the failed marker on the top edge of the axes, never a tip value."""
    fig, ax = _style_axes(ax)
    euler = rows[0]["span_euler_load_n"] if rows else math.nan
    ok_all = [r["tip_x_mm"] for r in rows if r["converged"] and r["tip_x_mm"] is not None]
    lo, hi = (min(ok_all), max(ok_all)) if ok_all else (-1.0, 1.0)
    pad = 0.12 * max(hi - lo, 1.0)
    top = hi + 2 * pad
    ax.set_ylim(lo - pad, top)
    failed_rods = []
    for k, rod in enumerate(sorted({r["rod"] for r in rows})):
        st = figstyle.series(0 if k == 0 else 3)
        rs = sorted([r for r in rows if r["rod"] == rod], key=lambda r: r["tension_n"])
        ok = [r for r in rs if r["converged"]]
        x, y, prev = [], [], None
        for r in ok:
            side = r["tension_n"] > euler
            if prev is not None and side != prev:
                x.append(math.nan)
                y.append(math.nan)
            x.append(r["tension_n"])
            y.append(r["tip_x_mm"])
            prev = side
        if ok:
            ax.plot(x, y, color=st["color"], marker=st["marker"], linestyle="-", label=f"rod {rod} alone, converged")
        bad = [r["tension_n"] for r in rs if not r["converged"]]
        if bad:
            h = figstyle.failed(ax, bad, [top] * len(bad), color=st["color"], label=f"rod {rod}: static solve failed")
            h.set_clip_on(False)
            failed_rods.append(rod)
    if euler == euler:
        ax.axvline(euler, color=figstyle.REFERENCE_COLOR, ls=":", lw=0.9, label=f"core span Euler load ({euler:.0f} N)")
    ax.set_xscale("log")
    ts = sorted({r["tension_n"] for r in rows})
    if ts:
        ax.set_xticks(ts, [f"{t:g}" for t in ts])
        ax.minorticks_off()
    ax.set_xlabel(figstyle.label("rod tension", "N"))
    ax.set_ylabel(figstyle.label("tip x", "mm"))
    ax.set_title(
        f"{model or _vp_paper_model()}: tension sweep to failure, one rod at a time"
        + ("\nfailed solves: X on the top edge (no tip value)" if failed_rods else "")
    )
    ax.legend(loc="lower left")
    return fig, ax


def friction_contraction(rows, ax=None, model: str | None = None):
    """Median error ratio per friction iteration against mu, one line per loaded rod; points
    whose iteration does not contract are the failed marker at their ratio."""
    fig, ax = _style_axes(ax)
    for col, c in (("T11", figstyle.PALETTE[0]), ("T22", figstyle.PALETTE[3])):
        rs = [r for r in rows if r["column"] == col and r["mu"] > 0]
        ax.semilogy(
            [r["mu"] for r in rs],
            figstyle.positive([r["contraction_ratio"] or np.nan for r in rs]),
            "-",
            marker="o" if col == "T11" else "s",
            color=c,
            label=f"{col} = 30 N",
        )
        bad = [r for r in rs if not r["verdict"].startswith("contracting") and r["contraction_ratio"]]
        if bad:
            figstyle.failed(
                ax,
                [r["mu"] for r in bad],
                [r["contraction_ratio"] for r in bad],
                color=c,
                label=f"{col}: not contracting",
            )
    ax.axhline(1.0, color=figstyle.REFERENCE_COLOR, ls=":", lw=0.8, label="ratio 1: no contraction")
    ax.set_xlabel(figstyle.label("friction coefficient mu", "-"))
    ax.set_ylabel(figstyle.label("median error ratio per iteration", "-"))
    ax.set_title(f"{model or 'VP static (paper contact)'}: friction fixed-point contraction, one rod at 30 N")
    ax.legend()
    return fig, ax


def regularization(rows, ax=None, model: str | None = None):
    """Tip change against the contact regularization weight, one line per (tension, gravity).

    The weights are an ordinal axis (0 is one of them, so no log axis); the change is on a log
    axis with positive values only: the reference weight (change 0 by definition) is a vertical
    line, failed solves the failed marker on the bottom edge of the axes."""
    fig, ax = _style_axes(ax, figsize=(8.0, 4.4))
    weights = sorted({r["regularization"] for r in rows})
    pos = {w: i for i, w in enumerate(weights)}
    keys = sorted({(r["tension_n"], r["gravity_m_s2"]) for r in rows})
    vals = [
        r["tip_change_mm_vs_smallest_converged"]
        for r in rows
        if r["converged"] and r["tip_change_mm_vs_smallest_converged"] is not None
    ]
    lo, hi = figstyle.log_limits(vals, pad=3.0)
    if hi / lo < 100:  # at least two decades, so that the log ticks read
        mid = math.sqrt(lo * hi)
        lo, hi = mid / 10, mid * 10
    ax.set_yscale("log")
    ax.set_ylim(lo, hi)
    n_failed = 0
    for i, (t, g) in enumerate(keys):
        st = _series(i)
        rs = sorted(
            [r for r in rows if (r["tension_n"], r["gravity_m_s2"]) == (t, g)], key=lambda r: r["regularization"]
        )
        x = [pos[r["regularization"]] for r in rs]
        y = figstyle.positive(
            [
                r["tip_change_mm_vs_smallest_converged"]
                if r["converged"] and r["tip_change_mm_vs_smallest_converged"] is not None
                else math.nan
                for r in rs
            ]
        )
        lab = f"T = {t:g} N, g = {g:g} m/s$^2$"
        if np.isfinite(y).any():
            ax.plot(x, y, color=st["color"], marker=st["marker"], linestyle=st["linestyle"], label=lab)
        off = 0.06 * (i - (len(keys) - 1) / 2)  # side by side where several fail at one weight
        bad = [pos[r["regularization"]] + off for r in rs if not r["converged"]]
        if bad:
            h = figstyle.failed(
                ax,
                bad,
                [lo] * len(bad),
                color=st["color"],
                label=None if n_failed else "solve failed (X on the bottom edge, colour of its line)",
            )
            h.set_clip_on(False)
            n_failed += len(bad)
    refs = sorted({r.get("reference_regularization") for r in rows if r.get("reference_regularization") in pos})
    for k, w in enumerate(refs):  # one legend entry for every line's own reference weight
        many = len(refs) > 1
        ax.axvline(
            pos[w],
            color=figstyle.GREY,
            ls=":",
            lw=1.0,
            label=None
            if k
            else (
                "reference weight of each line: its smallest\nconverged weight ("
                + ", ".join(f"{v:g}" for v in refs)
                + "; change 0 by definition)"
                if many
                else f"reference weight {w:g} (change 0 by definition)"
            ),
        )
    ax.set_xticks(range(len(weights)), [f"{w:g}" for w in weights])
    ax.set_xlim(-0.4, len(weights) - 0.6)
    ax.set_xlabel(figstyle.label("contact regularization weight (ordinal axis)", "-"))
    ax.set_ylabel(figstyle.label("tip change vs the reference weight", "mm"))
    ax.set_title(f"{model or _vp_paper_model()}:\ncontact least-squares regularization, rod 1-1 alone")
    hs, ls = ax.get_legend_handles_labels()  # the lines first, then the failed marker and the guides
    order = sorted(range(len(ls)), key=lambda j: (ls[j].startswith(("solve failed", "reference weight")), j))
    ax.legend([hs[j] for j in order], [ls[j] for j in order], loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return fig, ax


def straight_starts(rows, ax=None, model: str | None = None):
    """Newton iterations per (case, initial curvature, solve); failed starts hatched grey,
    the text colour of each cell chosen for contrast with its colour."""
    import matplotlib as mpl

    fig, ax = _style_axes(ax, figsize=(7.2, 3.8))
    cases = sorted({r["case"] for r in rows})
    starts = sorted({(r["beta0_per_m"], r["solve"]) for r in rows})
    M = np.full((len(cases), len(starts)), np.nan)
    fail = np.zeros_like(M, dtype=bool)
    for r in rows:
        i, j = cases.index(r["case"]), starts.index((r["beta0_per_m"], r["solve"]))
        if r["converged"]:
            M[i, j] = r["newton_iterations"]
        else:
            fail[i, j] = True
    finite = M[np.isfinite(M)]
    vmin, vmax = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    if vmax <= vmin:
        vmin, vmax = vmin - 1, vmax + 1
    cmap = mpl.colormaps["viridis"].with_extremes(bad="#D9D9D9")
    norm = mpl.colors.Normalize(vmin, vmax)
    im = ax.imshow(np.ma.masked_invalid(M), cmap=cmap, norm=norm, aspect="auto")
    for i in range(M.shape[0]):
        for j in range(M.shape[1]):
            if fail[i, j]:
                ax.text(j, i, "FAIL", ha="center", va="center", color="k", fontsize=8, fontweight="bold")
            elif M[i, j] == M[i, j]:
                r_, g_, b_, _ = cmap(norm(M[i, j]))
                lum = 0.2126 * r_ + 0.7152 * g_ + 0.0722 * b_
                ax.text(j, i, f"{M[i, j]:.0f}", ha="center", va="center", color="k" if lum > 0.45 else "w", fontsize=8)
    ax.set_xticks(range(len(starts)), [f"{b:g}\n{s}" for b, s in starts])
    ax.set_yticks(range(len(cases)), cases)
    ax.grid(False)
    ax.set_xlabel("initial curvature beta0 (1/m) and solve path")
    ax.set_ylabel("case")
    ax.set_title(f"{model or _vp_paper_model()}: near-straight starts (k -> 0), Newton iterations")
    cb = fig.colorbar(im, ax=ax)
    cb.set_label(figstyle.label("Newton iterations to converge", "-"))
    if fail.any():
        ax.text(1.0, -0.3, "grey FAIL: not converged", transform=ax.transAxes, ha="right", fontsize=8)
    return fig, ax
