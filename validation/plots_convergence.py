"""Charts of the convergence, speed and discrepancy studies: convergence against a shared
reference and against each model's own limit, speed against accuracy (warm solve times), and the
7.81 vs 9.76 Hz waterfall."""

from __future__ import annotations

import math
import textwrap

import numpy as np

from . import figstyle
from .plot_helpers import _FAMILY_STYLE, _QUANTITY_NAMES, _axes, _series, _style_axes, _vp_paper_model, save  # noqa: F401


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
    elif reps == [1]:  # the quick run: one warm solve per point, no median
        how = (
            "one warm solve per point (quick run: no median of repeats), run serially, after one warm-up "
            "call (the first call, compilation / cache loading, is the table's first_call_s, not drawn)"
        )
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
    # log-axis minor tick labels (2x10^-3, 3x10^-3, ...) run into each other over short decades
    from matplotlib.ticker import NullFormatter

    ax.xaxis.set_minor_formatter(NullFormatter())
    return fig, ax


def waterfall(rows, ax=None):
    """The discrepancy budget of f1 as a horizontal waterfall: the published VP answer (an absolute
    bar from 0 Hz), one bar per assumption changed (to scale, green up, vermillion down), the
    unexplained remainder to the published FEA answer (grey, hatched).  The frequency axis is cut
    below the published VP answer, and says so (break marks on the axis and a note)."""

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
