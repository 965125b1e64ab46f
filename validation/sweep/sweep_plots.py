"""Charts of the design sweep's trust map (matplotlib, Agg; never ``plt.show``).

Each function takes the sweep's design rows (:func:`validation.sweep.tables.design_row`)
and returns a figure; :func:`write_all` saves them.  Computation stays in the studies.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["trust_map", "error_scatter", "gravity_errors", "speed_ratios", "write_all"]

#: category of a design for the actuated tip (coupled contact): colour, marker, label
_CATS = [
    ("n=1", "#1a9850", "o", "1 % at n = 1"),
    ("n=2", "#fee08b", "o", "needs n = 2"),
    ("n=4", "#fc8d59", "o", "needs n = 4"),
    ("none", "#d73027", "s", "misses 1 % at every n tried"),
    ("failed", "k", "x", "VP did not converge"),
    ("noref", "#999999", "^", "no converged reference"),
]


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def category(r: dict, key: str = "min_n_coupled", failed: str = "coupled_failed") -> str:
    if not r.get("rods_converged"):
        return "noref"
    if r.get(failed) and r.get(key) is None:
        return "failed"
    n = r.get(key)
    return {1: "n=1", 2: "n=2", 4: "n=4"}.get(n, "none")


def _v(rows, key):
    return np.array([np.nan if r.get(key) is None else float(r[key]) for r in rows])


def trust_map(rows: list[dict], tol: float = 1.0, tributary: bool = False):
    """Where the coupled VP holds ``tol`` at n = 1, where it needs refinement, where it fails:
    over (L0/r_h, bending per spacing) and (gravity sag estimate, bending of segment 1).
    ``tributary``: the VP with tributary wire lumping instead of the paper's."""
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(12.5, 5.2), constrained_layout=True)
    if tributary:
        rows = [r for r in rows if "act_trib_coupled_n1_pct" in r]
        cats = [category(r, "min_n_trib", "trib_coupled_failed") for r in rows]
    else:
        cats = [category(r) for r in rows]
    panels = (
        (
            "L0/r_h",
            "theta_sp",
            "disk spacing / hole radius  L$_0$/r$_h$",
            "bending per spacing  T r$_h$ L$_0$ / EJ$_{sum}$ (rad)",
        ),
        (
            "sag/L",
            "theta",
            "gravity: linear sag estimate / length  q L$^3$ / 8 EJ",
            "actuation: bending of segment 1 (rod 1-1 estimate, rad)",
        ),
    )
    for ax, (xk, yk, xl, yl) in zip(axes, panels):
        x = np.array([r["N"] * r["n_d"] for r in rows], float) if xk == "n_disks_total" else _v(rows, xk)
        y = _v(rows, yk)
        if xk == "n_disks_total":  # integer axis: jitter so coincident designs show
            x = x + np.random.default_rng(0).uniform(-0.3, 0.3, x.size)
        for key, col, mk, lab in _CATS:
            m = np.array([c == key for c in cats])
            if m.any():
                ax.scatter(
                    x[m],
                    y[m],
                    c=col,
                    marker=mk,
                    s=38 if mk != "x" else 46,
                    edgecolors="k" if mk != "x" else None,
                    linewidths=0.4,
                    label=f"{lab} ({int(m.sum())})",
                    zorder=3,
                )
        ax.set_yscale("log")
        if xk == "sag/L":
            ax.set_xscale("log")
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.grid(True, which="major", alpha=0.3)
    axes[0].legend(loc="lower right", fontsize=8, framealpha=0.9)
    which = (
        "VP coupled contact, tributary wire lumping"
        if tributary
        else "VP coupled contact (free holes), the paper's lumping"
    )
    fig.suptitle(
        f"Actuated tip: {which}, against the rods reference; worst of three cases, {tol:g} % of the tip "
        f"deflection\n({len(rows)} designs; n = 1, 2, 4 climbed while the error falls)",
        fontsize=10.5,
    )
    return fig


def error_scatter(rows: list[dict], tol: float = 1.0):
    """VP actuated tip errors (%) against gravity / actuation (sag/theta): coupled n = 1, paper
    n = 1 and coupled n = 1 with tributary wire lumping."""
    plt = _plt()
    fig, axes = plt.subplots(1, 3, figsize=(16, 5.0), constrained_layout=True, sharey=True)
    x = _v(rows, "sag/theta")
    N = np.array([r["N"] for r in rows])
    for ax, key, fail, title in (
        (axes[0], "act_coupled_n1_pct", "coupled_failed", "VP coupled contact, n = 1"),
        (axes[1], "act_paper_n1_pct", "paper_failed", "VP paper contact (reg 1e-3), n = 1"),
        (
            axes[2],
            "act_trib_coupled_n1_pct",
            "trib_coupled_failed",
            "VP coupled contact, tributary wire lumping, n = 1",
        ),
    ):
        e = _v(rows, key)
        failed = np.array([bool(r.get(fail)) for r in rows])
        ref = np.array([bool(r.get("rods_converged")) for r in rows])
        top = np.nanmax(np.r_[e[np.isfinite(e)], 10 * tol]) * 3
        for n, col in ((1, "C0"), (2, "C1"), (3, "C2")):
            m = (N == n) & np.isfinite(e) & ref
            ax.scatter(
                x[m],
                np.maximum(e[m], 1e-4),
                s=22,
                c=col,
                label=f"{n} segment{'s' if n > 1 else ''}",
                alpha=0.85,
                edgecolors="none",
            )
        mf = failed & ref & ~np.isfinite(e)
        if mf.any():
            ax.scatter(
                x[mf],
                np.full(mf.sum(), top),
                marker="x",
                c="k",
                s=40,
                label=f"did not converge ({int(mf.sum())}), drawn at the top",
            )
        ax.axhline(tol, color="k", lw=0.8, ls="--")
        ax.text(ax.get_xlim()[0] if False else np.nanmin(x) * 1.05, tol * 1.15, f"{tol:g} %", fontsize=8)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("gravity / actuation:  (sag estimate / L) / (bending of segment 1, rad)")
        ax.set_title(title, fontsize=10.5)
        ax.grid(True, which="major", alpha=0.3)
        ax.legend(fontsize=8, loc="upper left")
    axes[0].set_ylabel("worst tip error of three cases (% of the reference tip deflection)")
    return fig


def gravity_errors(rows: list[dict], tol: float = 1.0):
    """Gravity-only outputs: VP tip sag (n = 1, 2, 4) against the exact rods model under gravity
    (the beam FE where the rods did not converge) and f1 (n = 1) against the beam FE."""
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(12.5, 4.8), constrained_layout=True)
    x = _v(rows, "L0/r_h")
    for key, col, lab in (
        ("sag_n1_pct", "C0", "n = 1"),
        ("sag_n2_pct", "C1", "n = 2"),
        ("sag_n4_pct", "C2", "n = 4"),
        ("trib_sag_n1_pct", "C3", "n = 1, tributary wire lumping"),
        ("trib_sag_n4_pct", "C4", "n = 4, tributary wire lumping"),
    ):
        e = _v(rows, key)
        m = np.isfinite(e)
        if m.any():
            axes[0].scatter(
                x[m],
                np.maximum(e[m], 1e-4),
                s=18,
                c=col,
                alpha=0.8,
                label=lab,
                edgecolors="none",
                marker="o" if "trib" not in key else "^",
            )
    e = _v(rows, "f1_n1_pct")
    N = np.array([r["N"] for r in rows])
    for n, col in ((1, "C0"), (2, "C1"), (3, "C2")):
        m = np.isfinite(e) & (N == n)
        axes[1].scatter(
            _v(rows, "n_d")[m] + (n - 2) * 0.18,
            np.maximum(e[m], 1e-4),
            s=18,
            c=col,
            alpha=0.85,
            label=f"{n} segment{'s' if n > 1 else ''}",
            edgecolors="none",
        )
    for ax in axes:
        ax.axhline(tol, color="k", lw=0.8, ls="--")
        ax.set_yscale("log")
        ax.grid(True, which="major", alpha=0.3)
        ax.legend(fontsize=8)
    axes[0].set_xlabel("disk spacing / hole radius  L$_0$/r$_h$")
    axes[0].set_ylabel("tip sag error vs the rods model under gravity (% of the sag)")
    axes[0].set_title("Gravity tip sag: VP at n subsegments (paper lumping; tributary)")
    axes[1].set_xlabel("disks per segment")
    axes[1].set_ylabel("|f1 - f1 beam| / f1 beam (%)")
    axes[1].set_title("First natural frequency: VP at n = 1")
    return fig


def speed_ratios(rows: list[dict]):
    """Reference time / VP time per design, against the number of disks."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8.0, 5.6), constrained_layout=True)
    nd = np.array([r["N"] * r["n_d"] for r in rows], float)
    jit = np.random.default_rng(1).uniform(-0.25, 0.25, nd.size)
    for key, col, lab in (
        ("speed_ratio_actuated", "C0", "rods / VP coupled n=1 (actuated, 3 cases)"),
        ("speed_ratio_paper", "C1", "rods / VP paper n=1 (actuated)"),
        ("speed_ratio_sag", "C2", "beam FE static / VP static n=1 (gravity)"),
        ("speed_ratio_f1", "C3", "beam FE modes / VP modes n=1"),
        ("speed_ratio_trib", "C4", "rods / VP coupled n=1, tributary lumping"),
    ):
        s = _v(rows, key)
        m = np.isfinite(s) & (s > 0)
        if m.any():
            ax.scatter(
                nd[m] + jit[m],
                s[m],
                s=16,
                c=col,
                alpha=0.75,
                label=f"{lab}, median {np.median(s[m]):.3g}",
                edgecolors="none",
            )
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_yscale("log")
    ax.set_xlabel("disks (segments x disks per segment)")
    ax.set_ylabel("speed ratio (reference wall time / VP wall time)")
    ax.set_title("Speed: how much faster the VP is than the reference")
    ax.grid(True, which="major", alpha=0.3)
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2, frameon=False)
    return fig


def write_all(rows: list[dict], figdir: str | Path, tol: float = 1.0) -> list[str]:
    """Save every chart as PNG in ``figdir`` (atomically: a temporary name, then rename)."""
    import os

    plt = _plt()
    figdir = Path(figdir)
    figdir.mkdir(parents=True, exist_ok=True)
    out = []
    for name, fn in (
        ("sweep_trust_map.png", lambda: trust_map(rows, tol)),
        ("sweep_trust_map_tributary.png", lambda: trust_map(rows, tol, tributary=True)),
        ("sweep_actuated_errors.png", lambda: error_scatter(rows, tol)),
        ("sweep_gravity_errors.png", lambda: gravity_errors(rows, tol)),
        ("sweep_speed.png", lambda: speed_ratios(rows)),
    ):
        fig = fn()
        path = figdir / name
        tmp = figdir / f".tmp-{name}"
        fig.savefig(tmp, dpi=110, format="png")
        plt.close(fig)
        os.replace(tmp, path)
        out.append(str(path))
    return out
