"""Charts of shapes and actuated errors: static shapes, curvature histories, the actuated
cross-validation's tip errors (panels by VP family) and shapes against the rods reference."""

from __future__ import annotations

import math
import re

import numpy as np

from . import figstyle
from .plot_helpers import _FAMILY_STYLE, _QUANTITY_NAMES, _axes, _series, _style_axes, _vp_paper_model, save  # noqa: F401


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
    from validation.studies.actuated import SPATIAL_CASES

    if case in SPATIAL_CASES:
        return float(sum(SPATIAL_CASES[case].values()))
    return float(sum(STATIC_CASES[case].load.tensions_n.values()))


def _actuated_group(model: str) -> str:
    """The panel of a VP variant label (``variant_label``): paper contact at one subsegment,
    the paper contact's refinement at one regularization, or the coupled contact."""
    if model.startswith(("VP coupled", "VP default")):  # "VP default, --tol": the coupled contact refined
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
