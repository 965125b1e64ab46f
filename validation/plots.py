"""Charts of the studies (matplotlib, Agg backend; never ``plt.show``).

Every function takes the study's tables (or a :class:`~validation.studies.StudyResult`)
and ``ax=None``; it returns ``(fig, ax)``, creating the figure when ``ax`` is None.
"""

from __future__ import annotations

import math
import re
import textwrap

import numpy as np

from . import figstyle

__all__ = [
    "friction_table2",
    "convergence",
    "pareto",
    "tension_sweep",
    "friction_contraction",
    "regularization",
    "straight_starts",
    "waterfall",
    "static_shapes",
    "curvatures",
    "save",
    "actuated_errors",
    "actuated_shapes",
]

_FAMILY_STYLE = {
    "vp": ("C0", "o"),
    "vp-paper": ("C1", "s"),
    "beam-sliding": ("C2", "^"),
    "beam-smeared": ("C3", "v"),
    "solid": ("C4", "D"),
}


def _axes(ax, figsize=(6.4, 4.2)):
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    if ax is None:
        fig, ax = plt.subplots(figsize=figsize, constrained_layout=True)
        return fig, ax
    return ax.figure, ax


def save(fig, path) -> str:
    """Save at the suite's resolution (:func:`validation.figstyle.save`)."""
    return figstyle.save(fig, path)


def _style_axes(ax, figsize=(6.4, 4.2)):
    """(fig, ax) in the suite's style (:mod:`validation.figstyle`); ``ax`` reused when given."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    if ax is None:
        return figstyle.figure(width_in=figsize[0], height_in=figsize[1])
    figstyle.apply()
    return ax.figure, ax


def _vp_paper_model(mu=None) -> str:
    """The name of the stability study's model: VP static, the paper's contact, the suite's mu."""
    if mu is None:
        from validation.cases import PAPER_MU_ESTIMATE as mu
    return f"VP static (paper contact, mu = {mu:g})"


def _series(i: int) -> dict:
    """:func:`figstyle.series` without the failed marker "X" (kept for failed points)."""
    st = dict(figstyle.series(i))
    if st["marker"] == "X":
        st["marker"] = "p"
    return st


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


_QUANTITY_NAMES = {
    "f1_hz": ("first bending frequency f1", "Hz"),
    "f2_hz": ("second bending frequency f2", "Hz"),
    "f3_hz": ("third bending frequency f3", "Hz"),
    "tip_sag_mm": ("tip sag", "mm"),
}


def _quantity(quantity: str) -> tuple[str, str, str]:
    """(long name, unit, symbol) of a table column such as ``f1_hz``."""
    name, unit = _QUANTITY_NAMES.get(quantity, (quantity.replace("_", " "), "-"))
    symbol = quantity.split("_")[0] if quantity in _QUANTITY_NAMES and quantity.startswith("f") else name
    return name, unit, symbol


def _family_order(fams) -> list:
    return sorted(set(fams), key=lambda f: (list(_FAMILY_STYLE).index(f) if f in _FAMILY_STYLE else 99, f))


def _level_text(fam: str, level) -> str:
    """A refinement level as a point label: subsegments / elements per spacing, or the solid's h."""
    if fam == "solid" and isinstance(level, float):
        return f"h={level * 1e3:g} mm"
    return str(level)


def shared_reference(res, quantity: str) -> tuple[str, float]:
    """(name, value) of the reference every model is measured against in :func:`convergence`: the
    speed study's (the solid's converged answer when its refinement is trusted, else the FE beam's
    with sliding rods, the VP's rod assumption); NaN if the tables hold neither."""
    from validation.studies.convergence import trusted
    from validation.studies.speed import reference

    try:
        name, values = reference(res)
    except (KeyError, TypeError):
        name, values = "", {}
    if quantity in values and np.isfinite(values[quantity]):
        return name, float(values[quantity])
    if any(f["family"] == "beam-sliding" for f in res.tables.get("fits", [])):
        v, lab = trusted(res, "beam-sliding", quantity)
        return lab, float(v)
    return "", math.nan


def convergence(res, quantity: str = "f1_hz", ax=None):
    """Two panels against degrees of freedom (log-log), one series per model: (a) each model's
    error against one shared reference (:func:`shared_reference`: what separates the models, the
    gap between the VP's and the FE answers); (b) its self-convergence, the error against its own
    Richardson limit (how fast it converges, to whatever it converges to).  Errors exactly 0 are
    named in a note, not drawn.  ``ax``: two axes to draw into (else a new figure)."""
    from . import figstyle

    name, unit, sym = _quantity(quantity)
    if ax is None:
        fig, axes = figstyle.figure(1, 2, width_in=9.0, height_in=4.6)
    else:
        axes = list(ax)
        fig = axes[0].figure
    lim = res.data.limits
    fits = {(f["family"], f["quantity"]): f for f in res.tables["fits"]}
    ref_name, ref = shared_reference(res, quantity)
    fams = _family_order(p["family"] for p in res.tables["points"])
    zeros: tuple[list, list] = ([], [])
    handles = []
    for i, fam in enumerate(fams):
        pts = sorted([p for p in res.tables["points"] if p["family"] == fam], key=lambda p: p["dofs"])
        dofs = np.asarray([p["dofs"] for p in pts], dtype=float)
        vals = np.asarray([p[quantity] for p in pts], dtype=float)
        own = lim.get(fam, {}).get(quantity, math.nan)
        fit = fits.get((fam, quantity), {})
        order = fit.get("order", math.nan)
        conv = f"order {order:.2f}" if order == order else str(fit.get("status", "no fit"))
        lab = f"{fam}: own limit {own:.6g} {unit}, {conv}"
        if fam == ref_name.split(" ")[0]:
            lab += " (the reference)"
        sty = figstyle.series(i)
        for k, (axk, target) in enumerate(((axes[0], ref), (axes[1], own))):
            with np.errstate(invalid="ignore", divide="ignore"):
                err = np.abs(vals - target) / abs(target) * 100.0
            e = figstyle.positive(err)
            for p, ek in zip(pts, err):
                if ek == 0.0:
                    zeros[k].append(f"{fam} {_level_text(fam, p['level'])}")
            ok = np.isfinite(e)
            if ok.any():
                (h,) = axk.loglog(dofs[ok], e[ok], label=lab, **sty)
                if k == 0:
                    handles.append(h)
    ref_txt = f"{ref_name}: {sym} = {ref:.6g} {unit}" if np.isfinite(ref) else "no shared reference in the tables"
    titles = (
        f"(a) against one shared reference, {ref_txt}",
        "(b) self-convergence: against each model's own Richardson limit",
    )
    for k, axk in enumerate(axes):
        axk.set_xlabel(figstyle.label("degrees of freedom", "-"))
        # the zero-error note goes under the panel's title, never over the data (the full run's
        # solid ladder fills the top right corner where a note in the axes sat)
        zero = "error exactly 0, not drawn: " + ", ".join(zeros[k])
        note = "\n" + textwrap.fill(zero, 50, break_on_hyphens=False) if zeros[k] else ""
        axk.set_title(textwrap.fill(titles[k], 50, break_on_hyphens=False) + note, loc="left")
        from matplotlib.ticker import NullFormatter

        axk.xaxis.set_minor_formatter(NullFormatter())
    axes[0].set_ylabel(figstyle.label(f"|{sym} - reference| / reference", "%"))
    axes[1].set_ylabel(figstyle.label(f"|{sym} - own limit| / own limit", "%"))
    fig.suptitle(f"Convergence of the {name}, VP and FE models, zero-actuation case (gravity only)")
    if handles:
        fig.legend(handles=handles, loc="outside lower center", ncols=2, title="model (point = refinement level)")
    return fig, axes


def _timing_note(rows) -> str:
    """How the rows' times were taken, for the Pareto chart's caption."""
    told = sorted({r["timing"] for r in rows if r.get("timing")})
    machines = sorted({r["machine"] for r in rows if r.get("machine")})
    reps = sorted({int(r["repeats"]) for r in rows if r.get("repeats")})
    if told:
        how = "; ".join(told)
    elif reps:
        n = str(reps[0]) if len(reps) == 1 else f"{reps[0]}-{reps[-1]}"
        how = (
            f"warm median of up to {n} solves per point, run serially, after one warm-up call "
            "(the first call, compilation / cache loading, is the table's first_call_s, not drawn)"
        )
    else:
        how = "how the times were taken is not recorded"
    where = "; ".join(machines) if machines else "machine not recorded"
    return f"Times: {how}. Machine: {where}."


def pareto(rows, quantity: str, reference: str = "", ax=None, case: str | None = None):
    """Wall time of one solve against error (log-log), one series per model, each model's
    refinement levels joined in order and labelled (without overlaps; long labels as a numbered
    key, not joined), the Pareto front in black.  Points of zero error (the reference itself) sit
    on the bottom axis with their own marker; the caption says how the times were taken.  ``case``
    names the load case in the title (default: the zero-actuation case for the convergence
    quantities, the actuated scenes otherwise)."""
    from . import figstyle

    name, unit, sym = _quantity(quantity)
    if ax is None:
        fig, ax = figstyle.figure(width_in=7.4, height_in=5.2)
    else:
        fig = ax.figure
    fams = _family_order(r["model"] for r in rows)
    texts = [_level_text(r["model"], r["level"]) for r in rows]
    numbered = any(len(t) > 8 for t in texts)
    labels_x, labels_y, labels_t, key = [], [], [], []
    zero_t = []
    ringed = False
    for i, fam in enumerate(fams):
        rs = [(j, r) for j, r in enumerate(rows) if r["model"] == fam]
        sty = figstyle.series(i)
        t = np.asarray([r["wall_time_s"] for _, r in rs], dtype=float)
        e = figstyle.positive([r["error_pct"] for _, r in rs])
        ok = np.isfinite(e) & np.isfinite(t) & (t > 0)
        ls = "none" if numbered else sty["linestyle"]  # refinement levels joined in order, variants not
        ax.loglog(t[ok], e[ok], color=sty["color"], marker=sty["marker"], linestyle=ls, lw=0.8, label=fam)
        bad = [r for _, r in rs if r.get("failures")]
        if bad:
            ax.plot(
                [r["wall_time_s"] for r in bad],
                [r["error_pct"] for r in bad],
                "o",
                ms=11,
                mfc="none",
                color=figstyle.GREY,
                label=None if ringed else "some scenes failed\n(worst solved error)",
            )
            ringed = True
        for (j, r), okj, tj, ej in zip(rs, ok, t, e):
            tag = str(len(key) + 1) if numbered else texts[j]
            if numbered:
                key.append(f"{tag}: {fam}, {texts[j]}")
            if okj:
                labels_x.append(tj)
                labels_y.append(ej)
                labels_t.append(tag)
            elif np.isfinite(tj) and tj > 0 and r["error_pct"] == 0:
                zero_t.append((tj, sty["color"], f"{fam} {tag}"))
    front = sorted(
        [r for r in rows if r.get("pareto") and r["error_pct"] > 0 and r["wall_time_s"] > 0],
        key=lambda r: r["wall_time_s"],
    )
    if front:  # a front of one point is a black diamond around it (a one-point line would not show)
        one = len(front) == 1
        ax.loglog(
            [r["wall_time_s"] for r in front],
            [r["error_pct"] for r in front],
            linestyle="none" if one else "-",
            marker="D" if one else None,
            ms=13,
            mfc="none",
            mew=1.6,
            color=figstyle.REFERENCE_COLOR,
            lw=1.6,
            alpha=1.0 if one else 0.6,
            label="Pareto front (one point)" if one else "Pareto front",
            zorder=0,
        )
    if zero_t:
        ax.plot(
            [z[0] for z in zero_t],
            [0.0] * len(zero_t),
            linestyle="none",
            marker="v",
            ms=8,
            color=figstyle.GREY,
            clip_on=False,
            transform=ax.get_xaxis_transform(),
            label="error 0 (the reference itself), on the axis",
        )
    # warm: rows without a timing field (the convergence points, warm by construction) or told "warm..."
    warm = all(str(r.get("timing") or "warm").startswith("warm") for r in rows)
    ax.set_xlabel(
        figstyle.label("median wall time of one warm solve" if warm else "median wall time of one solve", "s")
    )
    ax.set_ylabel(figstyle.label(f"{sym} error against the reference", "%"))
    ref = f"reference: {reference}" if reference else "reference not named"
    if case is None:
        case = "zero-actuation case" if quantity in _QUANTITY_NAMES else "actuated scenes"
    ax.set_title(
        textwrap.fill(f"Speed vs accuracy of the {name}, {case}: all models ({ref})", 54, break_on_hyphens=False)
    )
    fig.legend(
        loc="outside right upper",
        title="model" if numbered else "model\n(label: subsegments or\nelements per spacing)",
    )
    figstyle.place_labels(ax, labels_x, labels_y, labels_t)
    caption = _timing_note(rows)
    if numbered:
        caption = "; ".join(key) + ".\n" + caption
    fig.supxlabel(textwrap.fill(caption, 110), fontsize=8, ha="center")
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


def waterfall(rows, ax=None):
    """The discrepancy budget of f1 as a horizontal waterfall: the published VP answer (an absolute
    bar from 0 Hz), one bar per assumption changed (to scale, green up, vermillion down), the
    unexplained remainder to the published FEA answer (grey, hatched).  The frequency axis is cut
    below the published VP answer, and says so (break marks on the axis and a note)."""
    from . import figstyle

    n = len(rows)
    if ax is None:
        fig, ax = figstyle.figure(width_in=8.0, height_in=1.4 + 0.42 * n)
    else:
        fig = ax.figure
    vals = [r["f1_hz"] for r in rows if r["f1_hz"] == r["f1_hz"]]
    start, end = rows[0]["f1_hz"], rows[-1]["f1_hz"]
    cut = math.floor((min(vals) - 0.25) * 2.0) / 2.0
    up, down, rest = figstyle.PALETTE[2], figstyle.PALETTE[3], figstyle.GREY
    ax.barh(0, start, left=0.0, color=figstyle.PALETTE[0], height=0.6)
    ax.text(start + 0.03, 0, f"{start:.2f} Hz", va="center", fontsize=8)
    labels = [textwrap.fill(rows[0]["assumption"], 42)]
    prev = start
    for i, r in enumerate(rows[1:], start=1):
        d = r["change_hz"]
        if not (d == d):
            labels.append(textwrap.fill(r["assumption"] + " (n/a)", 42))
            ax.text(prev + 0.03, i, "not computed", va="center", fontsize=8, style="italic")
            continue
        last = i == n - 1
        color = rest if last else (up if d >= 0 else down)
        ax.barh(
            i, d, left=prev, color=color, height=0.6, hatch="//" if last else None, edgecolor="white" if last else None
        )
        txt = f"{d:+.2f} Hz" if abs(d) >= 0.005 else f"{d:+.1e} Hz"
        ax.text(max(prev, prev + d) + 0.03, i, txt, va="center", fontsize=8)
        prev = prev + d
        labels.append(textwrap.fill(r["assumption"], 42))
    ax.set_yticks(range(n), labels)
    ax.invert_yaxis()
    ax.set_xlim(cut, max(vals) + 0.45)
    ax.axvline(start, color=figstyle.PALETTE[0], ls=":", lw=0.9)
    end_line = ax.axvline(
        end, color=figstyle.REFERENCE_COLOR, ls="--", lw=0.9, label=f"published FEA (COMSOL) answer, {end:.2f} Hz"
    )
    # break marks on the cut frequency axis (at its left end, bottom and top)
    for yb in (0.0, 1.0):
        ax.plot([-0.012, 0.012], [yb - 0.018, yb + 0.018], color="k", lw=1.0, transform=ax.transAxes, clip_on=False)
        ax.plot([0.0, 0.024], [yb - 0.018, yb + 0.018], color="k", lw=1.0, transform=ax.transAxes, clip_on=False)
    ax.set_xlabel(figstyle.label("first bending frequency f1", "Hz"))
    ax.grid(axis="y", visible=False)
    from matplotlib.patches import Patch

    handles = [
        Patch(color=figstyle.PALETTE[0], label=f"published VP answer, {start:.2f} Hz (bar from 0 Hz)"),
        Patch(color=up, label="assumption raises f1"),
        Patch(color=down, label="assumption lowers f1"),
        Patch(facecolor=rest, hatch="//", edgecolor="white", label="unexplained remainder"),
        end_line,
    ]
    ax.legend(handles=handles, loc="lower left")
    fig.suptitle(
        textwrap.fill(
            f"Discrepancy budget of f1, zero-actuation case: published VP {start:.2f} Hz -> published FEA (COMSOL) "
            f"{end:.2f} Hz, one assumption changed at a time",
            80,
        )
    )
    fig.supxlabel(
        textwrap.fill(
            f"Frequency axis cut at {cut:.1f} Hz (break marks): only the published-VP bar is absolute (from 0 Hz); "
            f"every other bar is a change, to scale. The whole gap, {end - start:.2f} Hz, is "
            f"{(end - start) / start * 100:.0f} % of {start:.2f} Hz.",
            110,
        ),
        fontsize=8,
    )
    return fig, ax


def static_shapes(shapes: dict, ax=None, title: str = "Static shapes (x-z plane)", aspect: str = "auto"):
    """Disk centres x against z for several labelled solutions (mm); base at the origin.

    ``aspect`` "equal" draws x and z to the same scale; "stretch" gives x its own scale (a
    small sag stays visible) and states the resulting magnification of x on the axes; "auto"
    stretches when the largest |x| is below 10 % of the length."""
    fig, ax = _style_axes(ax)
    ps = {lab: np.vstack([[0, 0, 0], np.asarray(pos)]) * 1e3 for lab, pos in shapes.items() if pos is not None}
    xs = np.concatenate([p[:, 0] for p in ps.values()]) if ps else np.zeros(1)
    zs = np.concatenate([p[:, 2] for p in ps.values()]) if ps else np.ones(1)
    stretch = aspect == "stretch" or (aspect == "auto" and np.max(np.abs(xs)) < 0.1 * max(np.ptp(zs), 1e-9))
    for i, (lab, p) in enumerate(ps.items()):
        st = _series(i)
        if stretch:
            lab = f"{lab} (tip x = {p[-1, 0]:.2f} mm)"
        ax.plot(
            p[:, 2],
            p[:, 0],
            label=lab,
            color=st["color"],
            marker=st["marker"],
            linestyle=st["linestyle"],
            mfc="none",
            ms=5,
        )
    ax.set_xlabel(figstyle.label("axial position z", "mm"))
    ax.set_ylabel(figstyle.label("deflection x", "mm"))
    ax.set_title(title)
    if stretch:
        span = max(np.ptp(xs), 1e-6)
        ax.set_ylim(xs.min() - 0.35 * span, xs.max() + 0.15 * span)
        fig.canvas.draw()
        bb = ax.get_window_extent()
        (z0, z1), (x0, x1) = ax.get_xlim(), ax.get_ylim()
        mag = ((z1 - z0) / bb.width) / ((x1 - x0) / bb.height)
        ax.text(
            0.01,
            0.02,
            f"x magnified about {mag:.0f}x relative to z (axes not to the same scale)",
            transform=ax.transAxes,
            fontsize=8,
        )
    else:
        ax.set_aspect("equal", adjustable="datalim")
    ax.legend(loc="best")
    return fig, ax


def curvatures(t, beta, ax=None, title: str = "beta curvatures"):
    """beta_i(t) of each subsegment (Figs. 8-10 style); ``beta`` (n_t, S) in 1/m.  Up to
    :data:`~validation.figstyle.MAX_SERIES_PER_AXES` / 2 subsegments a panel (small multiples,
    base half above the tip half, a legend per panel); ``ax`` is ignored."""
    beta = np.asarray(beta, dtype=float)
    S = beta.shape[1] if beta.ndim == 2 else 0
    per = max(1, figstyle.MAX_SERIES_PER_AXES // 2)
    n = max(1, int(math.ceil(S / per)))
    import matplotlib

    matplotlib.use("Agg", force=False)
    fig, axs = figstyle.figure(n, 1, width_in=6.8, height_in=1.2 + 2.5 * n, squeeze=False)
    axs = list(axs[:, 0])
    for k, axk in enumerate(axs):
        idx = list(range(k * per, min(S, (k + 1) * per)))
        for j, i in enumerate(idx):
            st = _series(j)
            axk.plot(t, beta[:, i], lw=0.9, color=st["color"], linestyle=st["linestyle"], label=f"beta_{i + 1}")
        axk.set_ylabel(figstyle.label("curvature beta", "1/m"))
        axk.set_xlabel(figstyle.label("time t", "s"))
        if idx:
            axk.set_title(f"subsegments {idx[0] + 1}-{idx[-1] + 1} (1 at the base)", loc="left")
            axk.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.suptitle(title)
    return fig, axs


def _tension_of(case: str) -> float:
    """Total rod tension (N) of a named case (for the x axis of the actuated charts)."""
    from validation.cases import STATIC_CASES

    return float(sum(STATIC_CASES[case].load.tensions_n.values()))


def _actuated_group(model: str) -> str:
    """The panel of a VP variant label (``variant_label``): paper contact at one subsegment,
    the paper contact's refinement at one regularization, or the coupled contact."""
    if model.startswith("VP coupled"):
        return "coupled contact"
    m = re.match(r"VP reg ([^,]+), n=(\d+)", model)
    if m and int(m.group(2)) > 1:
        return f"paper contact, reg {m.group(1)}: subsegments"
    return "paper contact, n = 1: regularization and solve"


def _actuated_panels(models: list[str]) -> dict[str, list[str]]:
    """Panel name -> VP models (each panel at most MAX_SERIES_PER_AXES - 1 with the tied rods);
    a refinement panel starts with its n = 1 model."""
    panels: dict[str, list[str]] = {}
    for m in models:
        panels.setdefault(_actuated_group(m), []).append(m)
    for name, ms in panels.items():
        r = re.match(r"paper contact, reg (\S+): subsegments", name)
        base = f"VP reg {r.group(1)}, n=1" if r else None
        if base in models and base not in ms:
            ms.insert(0, base)
    cap = figstyle.MAX_SERIES_PER_AXES - 1
    out = {}
    for name, ms in panels.items():
        chunks = [ms[i : i + cap] for i in range(0, len(ms), cap)] or [[]]
        for k, c in enumerate(chunks):
            out[name if len(chunks) == 1 else f"{name} ({k + 1}/{len(chunks)})"] = c
    return out


def _panel_styles(panels: dict[str, list[str]]) -> dict[str, dict]:
    """A style per model, the same in every panel it appears in, and within one panel no colour
    twice (at most len(PALETTE) - 1 models a panel); dashed: the iterative solve, tied holes."""
    markers = ("o", "s", "^", "D", "v", "P", "*")
    style: dict[str, dict] = {}
    for ms in panels.values():
        used = {style[m]["color"] for m in ms if m in style}
        free = [i for i in range(len(figstyle.PALETTE) - 1) if figstyle.PALETTE[i] not in used]
        for m in ms:
            if m in style:
                continue
            i = free.pop(0) if free else len(style) % (len(figstyle.PALETTE) - 1)
            dashed = "iterative" in m or "tied" in m
            style[m] = {"color": figstyle.PALETTE[i], "marker": markers[i], "linestyle": "--" if dashed else "-"}
    return style


def actuated_errors(rows, gravity: float = 9.81, mu: float = 0.0, ax=None, family: str = "rod11"):
    """VP tip error (% of the reference tip deflection, log scale) for the single-rod cases of
    ``family`` ("rod11" or "rod22"), one panel per VP family (paper contact at one subsegment,
    the paper contact's refinement, the coupled contact), the tied-hole rods in every panel.
    Several tensions: error against tension; a single tension: a dot plot, one row per model.
    Non-converged points are the failed marker on the axes edge; ``ax`` is ignored (panels)."""
    sel = [
        r
        for r in rows
        if r["gravity_m_s2"] == gravity
        and r["mu"] == mu
        and r["case"].startswith(family)
        and "-rod" not in r["case"][5:]
        and r["model"].startswith(("VP", "rods tied"))
    ]
    models = list(dict.fromkeys(r["model"] for r in sel))
    vp = [m for m in models if m.startswith("VP")]
    refs = [m for m in models if not m.startswith("VP")]
    panels = _actuated_panels(vp) if vp else {"": []}
    style = _panel_styles(panels)
    for m in refs:
        style[m] = {"color": figstyle.REFERENCE_COLOR, "marker": "o", "linestyle": "--"}
    tensions = sorted({_tension_of(r["case"]) for r in sel})
    vals = [r["tip_error_pct"] for r in sel]
    lo, hi = figstyle.log_limits([v for v in vals if v is not None] + [1.0], pad=2.5)
    rod = {"rod11": "rod 1-1", "rod22": "rod 2-2"}.get(family, family)
    cond = f"g = {gravity:g} m/s$^2$, mu = {mu:g}"
    n = len(panels)
    if len(tensions) <= 1:
        heights = [len(ms) + len(refs) + 0.8 for ms in panels.values()]
        fig, axs = figstyle.figure(
            n,
            1,
            width_in=6.4,
            height_in=0.9 + 0.28 * sum(heights),
            sharex=True,
            gridspec_kw={"height_ratios": heights},
            squeeze=False,
        )
        axs = axs[:, 0]
        t = f", T = {tensions[0]:g} N" if tensions else ""
        fig.suptitle(f"{rod} alone{t}: VP tip error against the free-hole rods reference\n({cond}; dotted line: 1 %)")
        n_failed = 0
        for ax, (name, ms) in zip(axs, panels.items()):
            names = refs + ms
            for k, m in enumerate(names):
                r = next(r for r in sel if r["model"] == m)
                st = style[m]
                e = r["tip_error_pct"]
                if e is not None and e > 0:
                    ax.plot([e], [k], linestyle="none", marker=st["marker"], color=st["color"], ms=6)
                    ax.hlines(k, lo, e, color=st["color"], lw=0.8, alpha=0.5)
                elif e is not None:
                    ax.text(lo, k, " 0 (exact)", va="center", fontsize=8)
                else:
                    h = figstyle.failed(
                        ax, [hi], [k], label="not converged (on the right edge)" if not n_failed else None
                    )
                    h.set_clip_on(False)
                    n_failed += 1
            ax.set_yticks(range(len(names)), names)
            ax.set_ylim(len(names) - 0.5, -0.5)
            ax.set_xscale("log")
            ax.set_xlim(lo, hi)
            ax.axvline(1.0, color=figstyle.GREY, lw=0.8, ls=":")
            ax.set_title(name)
            ax.grid(True, axis="x", which="both", alpha=0.3)
            if any(line.get_label() and not line.get_label().startswith("_") for line in ax.lines):
                ax.legend(loc="lower right")
        for ax in axs:
            ax.set_xlabel(figstyle.label("tip error", "% of the reference tip deflection"))
            ax.tick_params(axis="x", which="both", labelbottom=True)  # sharex hides all but the bottom row's
        return fig, axs
    cols = min(n, 2)
    nrows = int(math.ceil(n / cols))
    fig, axs = figstyle.figure(
        nrows, cols, width_in=4.6 * cols, height_in=1.0 + 3.6 * nrows, sharey=True, squeeze=False
    )
    any_failed = any(r["tip_error_pct"] is None for r in sel)
    fig.suptitle(
        f"{rod} alone: VP tip error against the free-hole rods reference ({cond}; dotted line: 1 %)"
        + ("\nX on the top edge: not converged (no value)" if any_failed else "")
    )
    flat = list(axs.ravel())
    for ax, (name, ms) in zip(flat, panels.items()):
        for m in ms + refs:
            st = style[m]
            pts = sorted((_tension_of(r["case"]), r["tip_error_pct"]) for r in sel if r["model"] == m)
            t_ok = [t for t, e in pts if e is not None]
            e_ok = figstyle.positive([e for t, e in pts if e is not None])
            bad = [t for t, e in pts if e is None]
            lab = m + (f" (not converged at {', '.join(f'{t:g}' for t in bad)} N)" if bad else "")
            if np.isfinite(e_ok).any():
                ax.plot(t_ok, e_ok, color=st["color"], marker=st["marker"], linestyle=st["linestyle"], label=lab)
                lab = None
            if bad:
                h = figstyle.failed(ax, bad, [hi] * len(bad), color=st["color"], label=lab)
                h.set_clip_on(False)
        ax.set_yscale("log")
        ax.set_ylim(lo, hi)
        ax.axhline(1.0, color=figstyle.GREY, lw=0.8, ls=":")
        ax.set_xticks(tensions, [f"{t:g}" for t in tensions])
        pad = 0.06 * (tensions[-1] - tensions[0])
        ax.set_xlim(tensions[0] - pad, tensions[-1] + pad)
        ax.set_title(name)
        ax.set_xlabel(figstyle.label("rod tension", "N"))
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=1)
    for ax in flat[:n]:
        ax.set_ylabel(figstyle.label("tip error", "% of the reference tip deflection"))
        ax.tick_params(axis="y", which="both", labelleft=True)  # sharey hides all but the left column's
    for ax in flat[n:]:
        fig.delaxes(ax)
    return fig, axs


def _shape_style(label: str, k: int) -> dict:
    """Line keywords of a shape: the rods reference black (free holes solid, tied dashed), the VP
    variants in the palette, free holes solid with filled markers, tied holes dashed and hollow."""
    if label.startswith("rods"):
        tied = "tied" in label
        return {
            "color": figstyle.GREY if tied else figstyle.REFERENCE_COLOR,
            "linestyle": "--" if tied else "-",
            "lw": 1.4 if tied else 2.2,
            "marker": None,
        }
    st = _series(k)
    tied, free = "tied" in label, "free" in label
    return {
        "color": st["color"],
        "marker": st["marker"],
        "linestyle": "--" if tied else ("-" if free else ":"),
        "mfc": "none" if tied else st["color"],
        "ms": 4,
        "lw": 1.2,
    }


def actuated_shapes(shapes: dict, cases: list, axes=None, title: str = "", reference: str = "rods, free holes"):
    """Per case (a column): disk centres x against z (mm, equal axes: no magnification) of several
    labelled solutions, and below it each solution's disk-centre distance from ``reference``
    (mm), which shows what the overlapping shapes hide.  ``shapes`` maps case -> {label: disk
    positions (n, 3) m}; one legend for the figure; ``axes`` is ignored."""
    cases = [c for c in cases if any(v is not None for v in shapes.get(c, {}).values())]
    n = max(len(cases), 1)
    bands = int(math.ceil(n / 5))
    cols = int(math.ceil(n / bands))
    fig, axs = figstyle.figure(
        2 * bands,
        cols,
        width_in=max(3.0 * cols, 6.4),
        height_in=5.4 * bands + 0.6,
        squeeze=False,
        gridspec_kw={"height_ratios": [2.2, 1.0] * bands},
    )
    labels = list(dict.fromkeys(lab for c in cases for lab, p in shapes.get(c, {}).items() if p is not None))
    vp_labels = [lab for lab in labels if not lab.startswith("rods")]
    styles = {lab: _shape_style(lab, vp_labels.index(lab) if lab in vp_labels else 0) for lab in labels}
    handles = {}
    for k, case in enumerate(cases):
        b, c = divmod(k, cols)
        ax, axd = axs[2 * b][c], axs[2 * b + 1][c]
        sh = {lab: np.asarray(p) * 1e3 for lab, p in shapes.get(case, {}).items() if p is not None}
        ref = sh.get(reference)
        for lab, p in sh.items():
            p = np.vstack([[0.0, 0.0, 0.0], p])
            (h,) = ax.plot(p[:, 2], p[:, 0], label=lab, **styles[lab])
            handles.setdefault(lab, h)
            if ref is not None and lab != reference and len(p) == len(ref) + 1:
                d = np.linalg.norm(p[1:] - ref, axis=1)
                axd.plot(ref[:, 2], d, **styles[lab])
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(case)
        ax.set_xlabel(figstyle.label("z", "mm"))
        ax.set_ylabel(figstyle.label("x", "mm"))
        axd.set_xlabel(figstyle.label("reference disk z", "mm"))
        axd.set_ylabel(figstyle.label("distance from ref.", "mm"))
        if ref is None:
            axd.text(0.5, 0.5, f"no {reference}", transform=axd.transAxes, ha="center", fontsize=8)
        axd.set_ylim(bottom=0)
    for k in range(len(cases), bands * cols):
        b, c = divmod(k, cols)
        fig.delaxes(axs[2 * b][c])
        fig.delaxes(axs[2 * b + 1][c])
    if handles:
        fig.legend(list(handles.values()), list(handles), loc="outside lower center", ncol=min(3, len(handles)))
    fig.suptitle(
        (title + "\n" if title else "")
        + f"top: shapes, x and z to the same scale; bottom: distance of each disk centre from the {reference}"
    )
    return fig, axs
