"""Charts of the studies (matplotlib, Agg backend; never ``plt.show``).

Every function takes the study's tables (or a :class:`~validation.studies.StudyResult`)
and ``ax=None``; it returns ``(fig, ax)``, creating the figure when ``ax`` is None.
"""

from __future__ import annotations

import math
import textwrap

import numpy as np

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
    import matplotlib.pyplot as plt

    fig.savefig(path, dpi=110)
    plt.close(fig)
    return str(path)


def friction_table2(res, ax=None):
    """Table 2: error per iteration, paper vs ours (fitted and predicted), log scale."""
    fig, ax = _axes(ax)
    rows = res.tables["table2"]
    it = [r["iteration"] for r in rows]
    mu = res.data.mu
    for col, c in (("T11", "C0"), ("T22", "C3")):
        rod = "1-1" if col == "T11" else "2-2"
        other = "T22" if col == "T11" else "T11"
        ax.semilogy(
            it,
            [r[f"paper_{col}_pct"] for r in rows],
            "o",
            color=c,
            ms=7,
            mfc="none",
            label=f"paper, T$_{{{rod}}}$ = 30 N",
        )
        ax.semilogy(
            it,
            [max(r[f"fitted_{col}_pct"], 1e-14) for r in rows],
            "-",
            color=c,
            label=f"ours, mu = {mu[col]:.3g} (fitted to this column)",
        )
        ax.semilogy(
            it,
            [max(r[f"predicted_{col}_pct"], 1e-14) for r in rows],
            "--",
            color=c,
            alpha=0.7,
            label=f"ours, mu = {mu[other]:.3g} (fitted to the other: prediction)",
        )
    ax.axhline(1.0, color="k", lw=0.6, ls=":")
    ax.set_xlabel("contact/friction iteration")
    ax.set_ylabel("max contact-force error vs iteration 10 (%)")
    ax.set_title("Friction iteration (Table 2)")
    ax.legend(fontsize=7)
    return fig, ax


def convergence(res, quantity: str = "f1_hz", ax=None):
    """|value - own limit| / |limit| against DOFs, one line per family (log-log)."""
    fig, ax = _axes(ax)
    lim = res.data.limits
    fits = {(f["family"], f["quantity"]): f for f in res.tables["fits"]}
    fams = sorted({p["family"] for p in res.tables["points"]}, key=list(_FAMILY_STYLE).index)
    plotted = False
    for fam in fams:
        pts = sorted([p for p in res.tables["points"] if p["family"] == fam], key=lambda p: p["dofs"])
        L = lim.get(fam, {}).get(quantity, math.nan)
        e = [abs(p[quantity] - L) / abs(L) * 100 for p in pts]
        dofs = [p["dofs"] for p in pts]
        e = [max(v, 1e-12) for v in e]
        c, m = _FAMILY_STYLE.get(fam, ("k", "x"))
        fit = fits.get((fam, quantity), {})
        order = fit.get("order", math.nan)
        lab = f"{fam} (order {order:.2f})" if order == order else f"{fam} ({fit.get('status', '')})"
        ax.loglog(dofs, e, "-" + m, color=c, label=lab)
        plotted = True
    ax.set_xlabel("degrees of freedom")
    ax.set_ylabel(f"|{quantity} - limit| / limit (%)")
    ax.set_title(f"Convergence of {quantity} (each family against its own limit)")
    if plotted:
        ax.legend(fontsize=7)
    return fig, ax


def pareto(rows, quantity: str, reference: str = "", ax=None):
    """Wall time against error, log-log, with the Pareto front joined."""
    fig, ax = _axes(ax)
    fams = sorted({r["model"] for r in rows}, key=lambda f: list(_FAMILY_STYLE).index(f) if f in _FAMILY_STYLE else 99)
    for fam in fams:
        rs = [r for r in rows if r["model"] == fam]
        c, m = _FAMILY_STYLE.get(fam, ("k", "x"))
        ax.loglog([r["wall_time_s"] for r in rs], [r["error_pct_plotted"] for r in rs], m, color=c, label=fam, ms=6)
        for r in rs:
            ax.annotate(
                str(r["level"]),
                (r["wall_time_s"], r["error_pct_plotted"]),
                fontsize=6,
                xytext=(3, 3),
                textcoords="offset points",
            )
    front = sorted([r for r in rows if r["pareto"]], key=lambda r: r["wall_time_s"])
    ax.loglog(
        [r["wall_time_s"] for r in front],
        [r["error_pct_plotted"] for r in front],
        "k-",
        lw=1.2,
        label="Pareto front",
        zorder=0,
    )
    ax.set_xlabel("median wall time of one solve (s)")
    ax.set_ylabel(f"{quantity} error (%)")
    ax.set_title(f"Speed vs accuracy: {quantity} (reference: {reference})", fontsize=9)
    ax.legend(fontsize=7)
    return fig, ax


def tension_sweep(rows, ax=None):
    """Tip x against tension; failures marked with crosses."""
    fig, ax = _axes(ax)
    for rod, c in (("1-1", "C0"), ("2-2", "C3")):
        rs = [r for r in rows if r["rod"] == rod]
        ok = [r for r in rs if r["converged"]]
        bad = [r for r in rs if not r["converged"]]
        ax.plot([r["tension_n"] for r in ok], [r["tip_x_mm"] for r in ok], "o-", color=c, label=f"rod {rod} converged")
        if bad:
            ax.plot(
                [r["tension_n"] for r in bad],
                [0.0 * r["tension_n"] for r in bad],
                "x",
                color=c,
                ms=10,
                mew=2,
                label=f"rod {rod} static solve FAILED",
            )
    if rows:
        ax.axvline(rows[0]["span_euler_load_n"], color="k", ls=":", lw=0.8, label="core span Euler load")
    ax.set_xscale("log")
    ax.set_xlabel("rod tension (N)")
    ax.set_ylabel("tip x (mm)")
    ax.set_title("Tension sweep to failure")
    ax.legend(fontsize=7)
    return fig, ax


def friction_contraction(rows, ax=None):
    fig, ax = _axes(ax)
    for col, c in (("T11", "C0"), ("T22", "C3")):
        rs = [r for r in rows if r["column"] == col and r["mu"] > 0]
        ax.semilogy(
            [r["mu"] for r in rs], [r["contraction_ratio"] or np.nan for r in rs], "o-", color=c, label=f"{col} = 30 N"
        )
        bad = [r for r in rs if not r["verdict"].startswith("contracting")]
        if bad:
            ax.semilogy(
                [r["mu"] for r in bad], [r["contraction_ratio"] or 1.0 for r in bad], "x", color=c, ms=10, mew=2
            )
    ax.axhline(1.0, color="k", ls=":", lw=0.8, label="ratio 1: no contraction")
    ax.set_xlabel("friction coefficient mu")
    ax.set_ylabel("median error ratio per iteration")
    ax.set_title("Friction fixed-point contraction")
    ax.legend(fontsize=7)
    return fig, ax


def regularization(rows, ax=None):
    fig, ax = _axes(ax)
    keys = sorted({(r["tension_n"], r["gravity_m_s2"]) for r in rows})
    for i, (t, g) in enumerate(keys):
        rs = sorted(
            [r for r in rows if r["tension_n"] == t and r["gravity_m_s2"] == g], key=lambda r: r["regularization"]
        )
        x = [max(r["regularization"], 1e-12) for r in rs]
        y = [r["tip_change_mm_vs_smallest_converged"] if r["converged"] else np.nan for r in rs]
        y = [max(v, 1e-12) if v == v else np.nan for v in y]
        ls = "-" if g > 0 else "--"
        ax.loglog(x, y, "o" + ls, color=f"C{i % 10}", label=f"T = {t:g} N, g = {g:g}")
        bad = [xx for xx, r in zip(x, rs) if not r["converged"]]
        if bad:
            ax.loglog(bad, [1e-12] * len(bad), "x", color=f"C{i % 10}", ms=10, mew=2)
    ax.set_xlabel("contact regularization weight (0 plotted at 1e-12)")
    ax.set_ylabel("tip change vs smallest converged weight (mm)")
    ax.set_title("Contact least squares: regularization effect (x = solve failed)", fontsize=9)
    ax.legend(fontsize=6)
    return fig, ax


def straight_starts(rows, ax=None):
    fig, ax = _axes(ax)
    cases = sorted({r["case"] for r in rows})
    starts = sorted({(r["beta0_per_m"], r["solve"]) for r in rows})
    M = np.full((len(cases), len(starts)), np.nan)
    for r in rows:
        i, j = cases.index(r["case"]), starts.index((r["beta0_per_m"], r["solve"]))
        M[i, j] = r["newton_iterations"] if r["converged"] else -1
    im = ax.imshow(M, cmap="viridis", aspect="auto")
    for i in range(M.shape[0]):
        for j in range(M.shape[1]):
            ax.text(j, i, "FAIL" if M[i, j] < 0 else f"{M[i, j]:.0f}", ha="center", va="center", color="w", fontsize=7)
    ax.set_xticks(range(len(starts)), [f"{b:g}\n{s}" for b, s in starts], fontsize=6)
    ax.set_yticks(range(len(cases)), cases, fontsize=7)
    ax.set_xlabel("initial beta (1/m) and solve")
    ax.set_title("k -> 0 starts: Newton iterations")
    fig.colorbar(im, ax=ax)
    return fig, ax


def waterfall(rows, ax=None):
    """The discrepancy budget as a waterfall from 7.81 Hz to 9.76 Hz."""
    fig, ax = _axes(ax, figsize=(max(13.0, 1.45 * len(rows)), 5.6))
    prev = rows[0]["f1_hz"]
    ax.bar(0, prev, color="C7", width=0.6)
    labels = ["published VP"]
    for i, r in enumerate(rows[1:], start=1):
        d = r["change_hz"]
        if not (d == d):
            labels.append(textwrap.fill(r["assumption"] + " (n/a)", 19))
            continue
        last = i == len(rows) - 1
        color = "C7" if last else ("C2" if d >= 0 else "C3")
        ax.bar(i, d, bottom=prev, color=color, width=0.6)
        ax.text(i, prev + d + (0.03 if d >= 0 else -0.08), f"{d:+.2f}", ha="center", fontsize=7)
        prev = prev + d
        labels.append(textwrap.fill(r["assumption"], 19))
    ax.set_xticks(range(len(labels)), labels, rotation=0, fontsize=6)
    ax.set_ylim(
        min(r["f1_hz"] for r in rows if r["f1_hz"] == r["f1_hz"]) - 0.5,
        max(r["f1_hz"] for r in rows if r["f1_hz"] == r["f1_hz"]) + 0.3,
    )
    ax.axhline(rows[0]["f1_hz"], color="C0", ls=":", lw=0.8)
    ax.axhline(rows[-1]["f1_hz"], color="C3", ls=":", lw=0.8)
    ax.set_ylabel("first bending frequency f1 (Hz)")
    ax.set_title("Discrepancy budget: 7.81 Hz (VP) -> 9.76 Hz (COMSOL), one assumption at a time")
    return fig, ax


def static_shapes(shapes: dict, ax=None, title: str = "Static shapes (x-z plane)"):
    """Disk centres x against z for several labelled solutions (mm); base at the origin."""
    fig, ax = _axes(ax)
    for i, (lab, pos) in enumerate(shapes.items()):
        p = np.vstack([[0, 0, 0], np.asarray(pos)]) * 1e3
        ax.plot(p[:, 2], p[:, 0], "o-" if i % 2 == 0 else "s--", ms=4, label=lab, color=f"C{i % 10}", mfc="none")
    ax.set_xlabel("z (mm)")
    ax.set_ylabel("x (mm)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=6)
    return fig, ax


def curvatures(t, beta, ax=None, title: str = "beta curvatures"):
    """beta_i(t) of each subsegment (Figs. 8-10 style); ``beta`` (n_t, S) in 1/m."""
    fig, ax = _axes(ax)
    beta = np.asarray(beta)
    for i in range(beta.shape[1]):
        ax.plot(t, beta[:, i], lw=0.9, label=f"beta_{i + 1}")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("beta (1/m)")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=6, ncol=2)
    return fig, ax


def _tension_of(case: str) -> float:
    """Total rod tension (N) of a named case (for the x axis of the actuated charts)."""
    from validation.cases import STATIC_CASES

    return float(sum(STATIC_CASES[case].load.tensions_n.values()))


def actuated_errors(rows, gravity: float = 9.81, mu: float = 0.0, ax=None, family: str = "rod11"):
    """VP tip error (% of the reference tip deflection, log scale) against tension, one line per
    VP variant, for the single-rod cases of ``family`` ("rod11" or "rod22"); failures are x at the top."""
    fig, ax = _axes(ax, figsize=(7.2, 4.6))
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
    top = max([r["tip_error_pct"] for r in sel if r["tip_error_pct"] is not None] + [1.0]) * 2
    for i, m in enumerate(models):
        pts = sorted((_tension_of(r["case"]), r) for r in sel if r["model"] == m)
        ok = [(t, r["tip_error_pct"]) for t, r in pts if r["tip_error_pct"] is not None]
        bad = [t for t, r in pts if r["tip_error_pct"] is None]
        style = "--" if m.startswith("rods") else "-"
        color = "k" if m.startswith("rods") else f"C{i % 10}"
        if ok:
            ax.plot(*zip(*[(t, max(e, 1e-4)) for t, e in ok]), style, marker="o", ms=3, color=color, label=m, lw=1)
        if bad:
            ax.plot(bad, [top] * len(bad), "x", color=color, ms=7, label=None if ok else f"{m} (failed)")
    ax.set_yscale("log")
    ax.axhline(1.0, color="C7", lw=0.7, ls=":")
    ax.set_xlabel("rod tension (N)")
    ax.set_ylabel("tip error (% of the reference tip deflection)")
    ax.set_title(
        f"{family}: VP variants against the free-hole rods reference (g = {gravity:g}, mu = {mu:g}; x = not converged)",
        fontsize=8,
    )
    ax.legend(fontsize=5.5, ncol=2)
    return fig, ax


def actuated_shapes(shapes: dict, cases: list, axes=None, title: str = ""):
    """Per case, disk centres x against z (mm) of several labelled solutions; ``shapes`` maps
    case -> {label: disk positions (n, 3) m or a backbone polyline}."""
    import matplotlib.pyplot as plt

    n = len(cases)
    cols = min(3, n)
    rows_ = int(math.ceil(n / cols))
    fig, axs = plt.subplots(rows_, cols, figsize=(4.0 * cols, 3.6 * rows_), constrained_layout=True, squeeze=False)
    for k, case in enumerate(cases):
        ax = axs[k // cols][k % cols]
        for i, (lab, pos) in enumerate(shapes.get(case, {}).items()):
            if pos is None:
                continue
            p = np.vstack([[0, 0, 0], np.asarray(pos)]) * 1e3
            ax.plot(
                p[:, 2],
                p[:, 0],
                ["-", "--", ":", "-."][i % 4],
                marker="o" if len(p) < 40 else None,
                ms=3,
                label=lab,
                color=f"C{i % 10}",
                mfc="none",
                lw=1,
            )
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(case, fontsize=8)
        ax.set_xlabel("z (mm)", fontsize=7)
        ax.set_ylabel("x (mm)", fontsize=7)
        ax.tick_params(labelsize=6)
        ax.legend(fontsize=5)
    for k in range(n, rows_ * cols):
        axs[k // cols][k % cols].set_visible(False)
    if title:
        fig.suptitle(title, fontsize=9)
    return fig, axs
