"""Charts of the design sweep's trust map (matplotlib, Agg; never ``plt.show``).

Each function takes the sweep's design rows (:func:`validation.sweep.tables.design_row`)
and returns a figure in the suite's style (:mod:`validation.figstyle`); :func:`write_all`
saves them.  Computation stays in the studies.

Honest content: log axes carry only positive values (a zero error is counted in a note on the
panel, never drawn at an arbitrary floor), failed solves are drawn with
:func:`validation.figstyle.failed` at the top of the axis, and a figure that cannot be drawn is
skipped and reported by :func:`write_all`, never a failed sweep.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from validation import figstyle as fs

__all__ = ["trust_map", "error_scatter", "gravity_errors", "speed_ratios", "write_all", "FIGURES", "NothingToDraw"]

#: category of a design for the actuated tip (coupled contact): colour, marker, label
_CATS = [
    ("n=1", fs.PALETTE[2], "o", "1 % at n = 1"),
    ("n=2", fs.PALETTE[0], "D", "needs n = 2"),
    ("n=4", fs.PALETTE[1], "v", "needs n = 4"),
    ("none", fs.PALETTE[3], "s", "misses 1 % at every n tried"),
    ("failed", fs.PALETTE[3], "X", "VP did not converge"),
    ("noref", fs.GREY, "^", "no converged reference"),
]


class NothingToDraw(ValueError):
    """A figure with no data to show: :func:`write_all` skips it with this reason (no warning)."""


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


def _note(ax, lines: list[str]) -> None:
    """What a panel does not draw (zero values on a log axis, missing references), in the panel."""
    lines = [s for s in lines if s]
    if lines:
        ax.text(
            0.98,
            0.02,
            "\n".join(lines),
            transform=ax.transAxes,
            ha="right",
            va="bottom",
            fontsize=8,
            bbox={"boxstyle": "round,pad=0.3", "fc": "white", "ec": fs.GREY, "alpha": 0.9},
        )


def _log_or_linear(ax, axis: str, values) -> bool:
    """Log scale on ``axis`` when ``values`` hold a positive finite number, else linear (True if log)."""
    v = fs.positive(values)
    if np.isfinite(v).any():
        (ax.set_xscale if axis == "x" else ax.set_yscale)("log")
        return True
    return False


def _zero_note(values, what: str) -> str:
    v = np.asarray(values, float)
    k = int(np.sum(np.isfinite(v) & (v <= 0)))
    return f"{k} {what} exactly 0: not on the log axis" if k else ""


def trust_map(rows: list[dict], tol: float = 1.0, tributary: bool = False):
    """Where the coupled VP holds ``tol`` at n = 1, where it needs refinement, where it fails:
    over (L0/r_h, bending per spacing) and (gravity sag estimate, bending of segment 1).
    ``tributary``: the VP with tributary wire lumping instead of the paper's."""
    fig, axes = fs.figure(1, 2, width_in=11.0, height_in=4.8)
    if tributary:
        rows = [r for r in rows if "act_trib_coupled_n1_pct" in r]
        cats = [category(r, "min_n_trib", "trib_coupled_failed") for r in rows]
        if not rows:
            raise NothingToDraw("no design has tributary-lumping errors (the quick sweep does not run that grid)")
    else:
        cats = [category(r) for r in rows]
    panels = (
        (
            "L0/r_h",
            "theta_sp",
            False,
            "disk spacing / hole radius  L$_0$/r$_h$ (-)",
            "bending per spacing  T r$_h$ L$_0$ / EJ$_{sum}$ (rad)",
        ),
        (
            "sag/L",
            "theta",
            True,
            "gravity: linear sag estimate / length  q L$^3$ / 8 EJ L (-)",
            "actuation: bending of segment 1, rod 1-1 estimate (rad)",
        ),
    )
    for ax, (xk, yk, xlog, xl, yl) in zip(axes, panels):
        x, y = _v(rows, xk), _v(rows, yk)
        ylog = _log_or_linear(ax, "y", y)
        xlog = xlog and _log_or_linear(ax, "x", x)
        xs = fs.positive(x) if xlog else np.where(np.isfinite(x), x, np.nan)
        ys = fs.positive(y) if ylog else np.where(np.isfinite(y), y, np.nan)
        ok = np.isfinite(xs) & np.isfinite(ys)
        for key, col, mk, lab in _CATS:
            m = np.array([c == key for c in cats], bool) & ok
            if not m.any():
                continue
            if key == "failed":
                fs.failed(ax, xs[m], ys[m], label=f"{lab} ({int(m.sum())})")
            else:
                ax.scatter(
                    xs[m],
                    ys[m],
                    c=col,
                    marker=mk,
                    s=38,
                    edgecolors="k",
                    linewidths=0.4,
                    label=f"{lab} ({int(m.sum())})",
                    zorder=3,
                )
        hidden = int((~ok).sum())
        _note(ax, [f"{hidden} design(s) without a positive {xk} or {yk}: not drawn" if hidden else ""])
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.grid(True, which="major", alpha=0.3)
        if ax.collections or ax.lines:
            ax.legend(loc="best", framealpha=0.9)
    which = (
        "VP coupled contact, tributary wire lumping"
        if tributary
        else "VP coupled contact (free holes), the paper's lumping"
    )
    fig.suptitle(
        f"Design sweep, actuated tip: {which} against the rods reference\nworst of three cases, {tol:g} % of the "
        f"tip deflection ({len(rows)} designs; n = 1, 2, 4 subsegments climbed while the error falls)"
    )
    return fig


def error_scatter(rows: list[dict], tol: float = 1.0):
    """VP actuated tip errors (%) against gravity / actuation (sag/theta): coupled n = 1, paper
    n = 1 and coupled n = 1 with tributary wire lumping.  Zero errors are counted in a note
    (not drawn on the log axis), failed solves drawn as failed markers at the top."""
    fig, axes = fs.figure(1, 3, width_in=13.0, height_in=4.6)
    x = _v(rows, "sag/theta")
    xs = fs.positive(x)
    N = np.array([r.get("N") for r in rows], dtype=object)
    ref = np.array([bool(r.get("rods_converged")) for r in rows], bool)
    for ax, key, fail, title in (
        (axes[0], "act_coupled_n1_pct", "coupled_failed", "VP coupled contact, paper lumping, n = 1"),
        (axes[1], "act_paper_n1_pct", "paper_failed", "VP paper contact (reg 1e-3), n = 1"),
        (axes[2], "act_trib_coupled_n1_pct", "trib_coupled_failed", "VP coupled, tributary lumping, n = 1"),
    ):
        e = _v(rows, key)
        ep = fs.positive(e)
        failed = np.array([bool(r.get(fail)) for r in rows], bool) & ref & ~np.isfinite(e)
        pos = np.isfinite(ep) & np.isfinite(xs) & ref
        ylog = bool(pos.any())
        if ylog:
            ax.set_yscale("log")
            lo, hi = fs.log_limits(np.r_[ep[pos], tol], pad=2.0)
        else:  # nothing positive to put on a log axis (every error 0, or none computed)
            lo, hi = 0.0, 10 * tol
        if ylog or failed.any():
            ax.set_xscale("log")
        for i, n in enumerate((1, 2, 3)):
            m = pos & (N == n)
            if m.any():
                st = fs.series(i)
                ax.scatter(
                    xs[m],
                    ep[m],
                    s=24,
                    c=st["color"],
                    marker=st["marker"],
                    alpha=0.85,
                    edgecolors="none",
                    label=f"{n} segment{'s' if n > 1 else ''}",
                )
        mf = failed & np.isfinite(xs)
        if mf.any():
            fs.failed(ax, xs[mf], np.full(int(mf.sum()), hi), label=f"did not converge ({int(mf.sum())}), at the top")
        ax.axhline(tol, color=fs.REFERENCE_COLOR, lw=0.8, ls="--", label=f"tolerance {tol:g} %")
        ax.set_ylim(lo, hi * (1.3 if ylog else 1.05))
        zero = np.isfinite(e) & (e <= 0) & ref
        notes = [
            f"{int(zero.sum())} design(s) with error 0 %: not on the log axis" if ylog and zero.any() else "",
            f"{int(zero.sum())} design(s) with error 0 %" if not ylog and zero.any() else "",
            f"{int((~ref).sum())} design(s) without a converged rods reference: not drawn" if (~ref).any() else "",
            "no errors: not computed in this sweep" if not (pos.any() or zero.any() or mf.any()) else "",
        ]
        if not ylog and zero.any() and np.isfinite(xs).any():  # linear axis: a true zero is data
            mz = zero & np.isfinite(xs)
            ax.scatter(xs[mz], e[mz], s=24, c=fs.PALETTE[2], marker="o", label="error 0 %")
        _note(ax, notes)
        ax.set_xlabel(fs.label("gravity / actuation  (sag/L) / $\\theta_1$", "1/rad"))
        ax.set_title(title)
        ax.set_ylabel(
            fs.label("worst tip error of three cases", "% of the reference tip deflection")
            if ax is axes[0]
            else fs.label("worst tip error", "%")
        )
        ax.legend(loc="upper left")
    fig.suptitle(
        f"Design sweep, actuated tip ({len(rows)} designs): VP at one subsegment against the rods reference\n"
        "x: linear gravity-sag estimate / length over the bending of segment 1 ($\\theta_1$, rod 1-1 estimate)"
    )
    return fig


def gravity_errors(rows: list[dict], tol: float = 1.0):
    """Gravity-only outputs: VP tip sag (n = 1, 2, 4) against the exact rods model under gravity
    (the beam FE where the rods did not converge) and f1 (n = 1) against the beam FE."""
    fig, axes = fs.figure(1, 2, width_in=11.0, height_in=4.6)
    x = _v(rows, "L0/r_h")
    zeros = []
    sags = []
    for i, (key, lab) in enumerate(
        (
            ("sag_n1_pct", "n = 1"),
            ("sag_n2_pct", "n = 2"),
            ("sag_n4_pct", "n = 4"),
            ("trib_sag_n1_pct", "n = 1, tributary wire lumping"),
            ("trib_sag_n4_pct", "n = 4, tributary wire lumping"),
        )
    ):
        e = _v(rows, key)
        sags.append(e)
        ep = fs.positive(e)
        m = np.isfinite(ep) & np.isfinite(x)
        if m.any():
            st = fs.series(i)
            axes[0].scatter(
                x[m], ep[m], s=18, c=st["color"], marker=st["marker"], alpha=0.8, label=lab, edgecolors="none"
            )
        z = _zero_note(e, f"errors ({lab})")
        zeros.append(z)
    _log_or_linear(axes[0], "y", np.concatenate(sags) if sags else [])
    _note(axes[0], zeros)
    e = _v(rows, "f1_n1_pct")
    ep = fs.positive(e)
    N = np.array([r.get("N") for r in rows], dtype=object)
    nd = _v(rows, "n_d")
    for i, n in enumerate((1, 2, 3)):
        m = np.isfinite(ep) & (N == n) & np.isfinite(nd)
        if m.any():
            st = fs.series(i)
            axes[1].scatter(
                nd[m] + (n - 2) * 0.18,
                ep[m],
                s=18,
                c=st["color"],
                marker=st["marker"],
                alpha=0.85,
                label=f"{n} segment{'s' if n > 1 else ''}",
                edgecolors="none",
            )
    _log_or_linear(axes[1], "y", e)
    _note(axes[1], [_zero_note(e, "f1 errors")])
    for ax in axes:
        ax.axhline(tol, color=fs.REFERENCE_COLOR, lw=0.8, ls="--", label=f"tolerance {tol:g} %")
        ax.grid(True, which="major", alpha=0.3)
        ax.legend(loc="upper left")
    axes[0].set_xlabel(fs.label("disk spacing / hole radius  L$_0$/r$_h$", "-"))
    axes[0].set_ylabel(fs.label("tip sag error vs the rods model under gravity", "% of the sag"))
    axes[0].set_title("Gravity tip sag: VP at n subsegments (paper lumping; tributary)")
    axes[1].set_xlabel(fs.label("disks per segment", "-"))
    axes[1].set_ylabel(fs.label("|f1 - f1 beam| / f1 beam", "%"))
    axes[1].set_title("First natural frequency: VP (paper lumping) at n = 1 against the beam FE")
    fig.suptitle(f"Design sweep, gravity only ({len(rows)} designs)")
    return fig


def speed_ratios(rows: list[dict]):
    """Reference time / VP time per design, against the number of disks."""
    fig, ax = fs.figure(width_in=7.5, height_in=5.4)
    nd = np.array([(r.get("N") or 0) * (r.get("n_d") or 0) for r in rows], float)
    jit = np.random.default_rng(1).uniform(-0.25, 0.25, nd.size)
    drew = []
    for i, (key, lab) in enumerate(
        (
            ("speed_ratio_actuated", "rods / VP coupled n=1 (actuated, 3 cases)"),
            ("speed_ratio_paper", "rods / VP paper n=1 (actuated)"),
            ("speed_ratio_sag", "beam FE static / VP static n=1 (gravity)"),
            ("speed_ratio_f1", "beam FE modes / VP modes n=1"),
            ("speed_ratio_trib", "rods / VP coupled n=1, tributary lumping"),
        )
    ):
        s = fs.positive(_v(rows, key))
        m = np.isfinite(s)
        if m.any():
            st = fs.series(i)
            ax.scatter(
                nd[m] + jit[m],
                s[m],
                s=16,
                c=st["color"],
                marker=st["marker"],
                alpha=0.75,
                label=f"{lab}, median {np.median(s[m]):.3g}",
                edgecolors="none",
            )
            drew.append(s[m])
    ax.axhline(1.0, color=fs.REFERENCE_COLOR, lw=0.8, label="equal time")
    if drew:
        ax.set_yscale("log")
    ax.set_xlabel(fs.label("disks (segments x disks per segment)", "-"))
    ax.set_ylabel(fs.label("speed ratio: reference wall time / VP wall time", "-"))
    ax.set_title(
        f"Design sweep ({len(rows)} designs): how much faster the VP is than the reference\n"
        "(wall times of one solve each, this machine)"
    )
    ax.grid(True, which="major", alpha=0.3)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2, frameon=False)
    return fig


#: (file name, figure function(rows, tol)) in the order :func:`write_all` draws them
FIGURES = (
    ("sweep_trust_map.png", lambda rows, tol: trust_map(rows, tol)),
    ("sweep_trust_map_tributary.png", lambda rows, tol: trust_map(rows, tol, tributary=True)),
    ("sweep_actuated_errors.png", lambda rows, tol: error_scatter(rows, tol)),
    ("sweep_gravity_errors.png", lambda rows, tol: gravity_errors(rows, tol)),
    ("sweep_speed.png", lambda rows, tol: speed_ratios(rows)),
)


def write_all(rows: list[dict], figdir: str | Path, tol: float = 1.0, skipped: list | None = None) -> list[str]:
    """Save every chart as PNG in ``figdir`` (atomically: a temporary name, then rename).

    A figure that cannot be drawn is skipped, never a failed sweep: its name and the reason go
    to ``skipped`` (a list the caller reports; "NAME: ErrorType: message", with a
    :class:`RuntimeWarning`; "NAME: not drawn: why" for a figure with no data, without one).
    Returns the paths written."""
    import os
    import warnings

    plt = _plt()
    figdir = Path(figdir)
    figdir.mkdir(parents=True, exist_ok=True)
    out = []
    for name, fn in FIGURES:
        path = figdir / name
        tmp = figdir / f".tmp-{name}"
        fig = None
        try:
            fig = fn(rows, tol)
            fig.savefig(tmp, dpi=fs.DPI, format="png")
            os.replace(tmp, path)
            out.append(str(path))
        except NothingToDraw as exc:
            if skipped is not None:
                skipped.append(f"{name}: not drawn: {exc}")
        except Exception as exc:  # a figure is never worth a failed sweep: report and skip it
            why = f"{name}: {type(exc).__name__}: {exc}"
            if skipped is not None:
                skipped.append(why)
            warnings.warn(f"sweep figure not drawn: {why}", RuntimeWarning, stacklevel=2)
            tmp.unlink(missing_ok=True)
        finally:
            if fig is not None:
                plt.close(fig)
    return out
