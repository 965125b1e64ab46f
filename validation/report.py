"""Run the studies and write the report: report.md, a self-contained report.html, PNGs, CSV/JSON.

:func:`build_report` runs the requested studies through one
:class:`~validation.studies.Context` (cached, resumable), makes the charts
(:mod:`validation.plots`) and renders (:mod:`validation.render`), writes every table as
CSV and JSON under ``out/tables``, every figure under ``out/figures``, and the two
reports.  The HTML embeds the PNGs as base64 (one file to mail around).
"""

from __future__ import annotations

import base64
import csv
import datetime
import html
import json
import math
import os
import platform
import subprocess
import time
from pathlib import Path

import numpy as np

from vp_model.results import to_jsonable, to_strict_json

from .execution.cache import default_cache_dir
from .studies import STUDIES, Context, StudyResult, run_study

__all__ = ["build_report", "environment", "write_table"]

#: rows shown per table in the report (all rows are in the CSV/JSON)
MAX_ROWS = 80
#: long columns left out of the report tables (kept in CSV/JSON)
_HIDE = {"traceback", "error_pct_plotted"}


def environment() -> dict:
    """Versions, machine and code revision."""
    import importlib

    vers = {}
    for mod in ("numpy", "scipy", "skfem", "matplotlib", "pyvista", "meshio", "gmsh", "tqdm"):
        try:
            m = importlib.import_module(mod)
            vers[mod] = getattr(m, "__version__", "?")
        except Exception as exc:  # an optional package missing is a fact to report
            vers[mod] = f"not importable ({type(exc).__name__})"
    try:
        rev = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            cwd=Path(__file__).resolve().parents[1],
            timeout=10,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            cwd=Path(__file__).resolve().parents[1],
            timeout=10,
        ).stdout.strip()
    except Exception:
        rev, dirty = "unknown", ""
    return {
        "python": platform.python_version(),
        "packages": vers,
        "platform": platform.platform(),
        "machine": platform.machine(),
        "processor": platform.processor() or "unknown",
        "cpu_count": os.cpu_count(),
        "git_revision": rev + (" (working tree modified)" if dirty else ""),
        "date": datetime.datetime.now().isoformat(timespec="seconds"),
    }


def _fmt(v) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        if not math.isfinite(v):
            return str(v)
        if v == 0:
            return "0"
        a = abs(v)
        return f"{v:.4g}" if 1e-3 <= a < 1e5 else f"{v:.3e}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_fmt(x) for x in v[:4]) + (", ..." if len(v) > 4 else "") + "]"
    return str(v).replace("|", "/").replace("\n", " ")


def _columns(rows: list[dict]) -> list[str]:
    cols: list[str] = []
    for r in rows:
        for k in r:
            if k not in cols and k not in _HIDE:
                cols.append(k)
    return cols


def write_table(rows: list[dict], base: Path) -> list[str]:
    """``base``.csv and ``base``.json; returns the paths."""
    base.parent.mkdir(parents=True, exist_ok=True)
    cols = _columns(rows)
    with open(f"{base}.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for r in rows:
            w.writerow(
                [json.dumps(to_jsonable(r.get(c))) if isinstance(r.get(c), (list, dict)) else r.get(c) for c in cols]
            )
    with open(f"{base}.json", "w") as fh:  # standard JSON: non-finite numbers are null
        json.dump(to_strict_json(rows), fh, indent=1, allow_nan=False)
    return [f"{base}.csv", f"{base}.json"]


def _md_table(rows: list[dict]) -> str:
    if not rows:
        return "_(empty)_\n"
    cols = _columns(rows)
    out = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in rows[:MAX_ROWS]:
        out.append("| " + " | ".join(_fmt(r.get(c)) for c in cols) + " |")
    if len(rows) > MAX_ROWS:
        out.append(f"\n_{len(rows) - MAX_ROWS} more rows in the CSV._")
    return "\n".join(out) + "\n"


def _html_table(rows: list[dict]) -> str:
    if not rows:
        return "<p><em>(empty)</em></p>"
    cols = _columns(rows)
    h = ["<table><thead><tr>" + "".join(f"<th>{html.escape(c)}</th>" for c in cols) + "</tr></thead><tbody>"]
    for r in rows[:MAX_ROWS]:
        cls = ""
        v = str(r.get("verdict", "")) + str(r.get("converged", ""))
        if "differs" in v or "False" in v:
            cls = ' class="bad"'
        h.append(f"<tr{cls}>" + "".join(f"<td>{html.escape(_fmt(r.get(c)))}</td>" for c in cols) + "</tr>")
    h.append("</tbody></table>")
    if len(rows) > MAX_ROWS:
        h.append(f"<p><em>{len(rows) - MAX_ROWS} more rows in the CSV.</em></p>")
    return "\n".join(h)


# --- figures -------------------------------------------------------------------------------------


def _figures_for(name: str, res: StudyResult, ctx: Context, figdir: Path, render: bool, notes: list[str]) -> list[str]:
    from . import plots

    out: list[str] = []

    def save(fig_ax, fname):
        out.append(plots.save(fig_ax[0], figdir / fname))

    if name == "friction":
        save(plots.friction_table2(res), "friction_table2.png")
    elif name == "convergence":
        save(plots.convergence(res, "f1_hz"), "convergence_f1.png")
        save(plots.convergence(res, "tip_sag_mm"), "convergence_tip_sag.png")
    elif name == "speed":
        for q in ("f1_hz", "tip_sag_mm"):
            save(plots.pareto(res.tables[f"pareto_{q}"], q, res.data.reference), f"pareto_{q}.png")
        if "pareto_actuated_tip" in res.tables:
            save(
                plots.pareto(res.tables["pareto_actuated_tip"], "actuated tip, worst case", "rods, free holes"),
                "pareto_actuated_tip.png",
            )
    elif name == "actuated":
        out.extend(_actuated_figures(res, ctx, figdir, render, notes))
    elif name == "stability":
        save(plots.straight_starts(res.tables["straight_starts"]), "stability_straight_starts.png")
        save(plots.tension_sweep(res.tables["tension_sweep"]), "stability_tension.png")
        save(plots.friction_contraction(res.tables["friction_contraction"]), "stability_friction_mu.png")
        save(plots.regularization(res.tables["contact_regularization"]), "stability_regularization.png")
    elif name == "discrepancy":
        save(plots.waterfall(res.tables["waterfall"]), "discrepancy_waterfall.png")
    elif name == "reproduction":
        out.extend(_shape_figures(res, ctx, figdir, render, notes))
    return out


def _actuated_figures(res: StudyResult, ctx: Context, figdir: Path, render: bool, notes: list[str]) -> list[str]:
    """Tip error against tension per VP variant, shapes of VP and reference overlaid, a render
    of the reference with its contact forces (drawing only: the solves are the study's points)."""
    from . import plots
    from .studies.actuated import COUPLED, VP_DEFAULT, variant_label

    data = res.data
    if not data.scenes:
        return []
    out = []
    rows = res.tables["tip_errors"]
    for g in sorted({s["gravity"] for s in data.scenes}, reverse=True):
        for fam in ("rod11", "rod22"):
            if any(r["case"].startswith(fam) and r["gravity_m_s2"] == g for r in rows):
                fig, _ = plots.actuated_errors(rows, gravity=g, mu=0.0, family=fam)
                out.append(plots.save(fig, figdir / f"actuated_errors_{fam}_g{g:g}.png"))
    cases = list(dict.fromkeys(s["case"] for s in data.scenes if s["gravity"] == 9.81 and s["mu"] == 0.0))
    shown = [(variant_label(VP_DEFAULT), "VP, paper contact (reg 1e-3)")]
    shown += [
        (variant_label(v), f"VP coupled, {v['holes']} holes")
        for v in COUPLED
        if v["subsegments"] == 1 and variant_label(v) in {variant_label(w) for w in data.variants}
    ]
    shapes = {}
    for c in cases:
        key = f"{c}|9.81|0.0"
        sh = {}
        for holes in ("free", "tied"):
            r = data.reference.get(f"{key}|{holes}") or {}
            if r.get("converged"):
                sh[f"rods, {holes} holes"] = r["disk_positions_m"]
        for lab, name in shown:
            r = data.vp.get(f"{key}|{lab}") or {}
            if r.get("converged"):
                sh[name] = r["disk_positions_m"]
        shapes[c] = sh
    fig, _ = plots.actuated_shapes(
        shapes, cases, title="Actuated shapes (disk centres, g = 9.81, mu = 0): VP against the exact rods reference"
    )
    out.append(plots.save(fig, figdir / "actuated_shapes.png"))
    if render:
        try:
            from . import render as rnd

            for c in ("rod11-30N", "rod22-30N"):
                r = data.reference.get(f"{c}|9.81|0.0|free") or {}
                if r.get("converged") and r.get("backbones_m"):
                    out.append(
                        rnd.render_reference(
                            ctx.design,
                            r["disk_positions_m"],
                            r["disk_rotations"],
                            r["backbones_m"],
                            r["contact_forces_n"],
                            figdir / f"render_rods_{c}.png",
                            f"rods reference, free holes, {c}, g = 9.81",
                        )
                    )
        except Exception as exc:  # a render failure is reported, the report still gets written
            notes.append(f"rods render failed: {type(exc).__name__}: {exc}")
    return out


def _shape_figures(res: StudyResult, ctx: Context, figdir: Path, render: bool, notes: list[str]) -> list[str]:
    """Shapes, curvature histories and renders of the reproduction study (drawing only: every
    solve is a cached grid point of the studies)."""
    from . import plots

    out = []
    d = ctx.design
    data = res.data
    st = data.statics
    conv = ctx.need("convergence")
    fe = sorted([r for r in conv.data.raw if r.get("family") == "beam-sliding"], key=lambda r: r["h_m"])
    shapes = {"VP static (as built), zero actuation": st.get("zero-actuation")}
    if fe:
        shapes["beam FE, rods sliding"] = fe[0]["disk_positions_m"]
    solid = sorted([r for r in conv.data.raw if r.get("family") == "solid"], key=lambda r: r["h_m"])
    if solid:
        shapes["solid FE (finest)"] = solid[0]["disk_positions_m"]
    dyn = data.dynamics
    if "zero-actuation" in dyn and "steady_m" in dyn["zero-actuation"]:
        shapes["VP dynamic, steady state"] = dyn["zero-actuation"]["steady_m"]
    fig, ax = plots.static_shapes(
        {k: v for k, v in shapes.items() if v is not None},
        title="Zero actuation: VP vs FE (Fig. 13 style; x exaggerated by equal axes)",
    )
    out.append(plots.save(fig, figdir / "shapes_zero_actuation.png"))
    # Figs. 11-12, 16-19 style: the VP static shapes of the tension cases
    sols = data.shapes
    mu = next(iter(sols.values())).mu if sols else float("nan")
    fig, ax = plots.static_shapes(
        {c: np.asarray(r.disk_positions_m) for c, r in sols.items()},
        title=f"VP static shapes of the paper's cases (mu = {mu:.3g}; Figs. 11-12, 16-19)",
    )
    out.append(plots.save(fig, figdir / "shapes_cases.png"))
    for c in ("rod11-10N", "rod22-10N"):
        if c in dyn and "steady_m" in dyn[c] and c in st:
            fig, ax = plots.static_shapes(
                {"VP static": st[c], "VP dynamic steady state": dyn[c]["steady_m"]},
                title=f"{c}: static vs dynamic steady state (Figs. 11-12)",
            )
            out.append(plots.save(fig, figdir / f"shapes_static_vs_dynamic_{c}.png"))
    for c, r in dyn.items():
        if "history_beta" in r:
            fig, ax = plots.curvatures(r["history_t_s"], r["history_beta"], title=f"{c}: beta curvatures (Figs. 8-10)")
            out.append(plots.save(fig, figdir / f"curvatures_{c}.png"))
    if not any("history_beta" in r for r in dyn.values()):
        notes.append(
            "beta/gamma curvature histories (Figs. 8-10): "
            + (data.dynamics_reason or "no history recorded")
            + "; the static curvature profiles are in reproduction_statics.csv."
        )
    if render:
        try:
            from . import render as rnd

            def bg(rec):
                q = np.asarray(rec.curvatures_per_m)
                return q[:, 0], q[:, 1]

            sh = {"zero actuation": bg(data.zero_shape)} if data.zero_shape is not None else {}
            sh.update({c: bg(r) for c, r in sols.items()})
            out.append(rnd.render_cases(d, sh, figdir / "render_static_cases.png"))
            if "rod11-30N" in sols:
                out.append(
                    rnd.render_robot(
                        d, *bg(sols["rod11-30N"]), figdir / "render_rod11-30N.png", "VP static, rod 1-1 at 30 N"
                    )
                )
            modes = {}
            for fam, lab in (
                ("vp-paper", "VP, paper lumping"),
                ("vp", "VP, tributary wire"),
                ("beam-sliding", "beam, sliding"),
                ("solid", "solid"),
            ):
                rs = sorted([r for r in conv.data.raw if r.get("family") == fam], key=lambda r: -r["h_m"])
                if not rs:
                    continue
                r = rs[0] if fam.startswith("vp") else rs[-1]
                labels = r["mode_labels"][:2]
                k = labels.index("bending-x") if "bending-x" in labels else 0
                f1 = r["frequencies_hz"][k]
                modes[f"{lab} ({r['level']})"] = (f1, np.asarray(r["mode_shapes"][k]))
            out.append(rnd.render_modes(d, modes, figdir / "render_first_modes.png"))
            if data.solid_vtu:
                import shutil

                vtu = figdir.parent / "tables" / "solid_gravity.vtu"
                shutil.copyfile(data.solid_vtu, vtu)
                out.append(rnd.render_solid(vtu, figdir / "render_solid_deformed.png", scale=10.0))
            else:
                notes.append(data.solid_note)
        except Exception as exc:  # a render failure is reported, the report still gets written
            notes.append(f"renders failed: {type(exc).__name__}: {exc}")
    return out


# --- the report ------------------------------------------------------------------------------------


def build_report(
    out: str | Path,
    *,
    quick: bool = False,
    only: list[str] | None = None,
    cache_dir=None,
    progress=None,
    render: bool = True,
    design=None,
    workers: int = 1,
    runner=None,
) -> dict:
    """Run the studies, write the report; returns {"report", "report_html", "figures", "tables", ...}.

    ``runner`` (a :class:`~validation.execution.runner.GridRunner`, e.g. from
    :func:`validation.cli.execution.make_runner`) replaces the one made from ``cache_dir`` and
    ``workers``; its cache fingerprint must include the design's."""
    t_all = time.perf_counter()
    out = Path(out)
    figdir, tabdir = out / "figures", out / "tables"
    figdir.mkdir(parents=True, exist_ok=True)
    tabdir.mkdir(parents=True, exist_ok=True)
    names = list(STUDIES) if not only else [n for n in STUDIES if n in only]
    unknown = [n for n in (only or []) if n not in STUDIES]
    if unknown:
        raise ValueError(f"--only: unknown study {', '.join(unknown)}; choose from {', '.join(STUDIES)}")
    ctx = Context(
        quick=quick,
        cache_dir=cache_dir if cache_dir is not None else default_cache_dir(),
        progress=progress,
        design=design,
        workers=workers,
    )
    if runner is not None:
        ctx._runner = runner
    results: list[StudyResult] = []
    figures: dict[str, list[str]] = {}
    tables: list[str] = []
    fig_notes: dict[str, list[str]] = {}
    it = names
    if progress is not None:
        it = progress(names, desc="studies", total=len(names))
    try:
        for n in it:
            res = ctx.results.get(n) or run_study(n, ctx)
            t0 = time.perf_counter()
            fig_notes[n] = []
            figures[n] = _figures_for(n, res, ctx, figdir, render, fig_notes[n])
            res.figure_time_s = time.perf_counter() - t0
            for tname, rows in res.tables.items():
                tables.extend(write_table(rows, tabdir / f"{n}_{tname}"))
            results.append(res)
    finally:
        ctx.close()
    if ctx.runner.parallel:
        serial = ctx.runner.serial_grids
        for res in results:
            mine = [f"{d} ({why.split(':')[0]})" for s_, d, why in serial if s_ == res.name]
            res.notes.append(
                f"grid points computed {ctx.runner.describe()}"
                + (f"; run serially in the parent: {', '.join(mine)}" if mine else "")
                + ". Timed points (the convergence study's medians) always run serially, alone."
            )
    env = environment()
    from .registry import availability

    avail = availability()
    wall = time.perf_counter() - t_all
    md = _markdown(results, figures, fig_notes, env, avail, quick, wall, out)
    (out / "report.md").write_text(md)
    (out / "report.html").write_text(_html(results, figures, fig_notes, env, avail, quick, wall))
    summary = {
        "report": str(out / "report.md"),
        "report_html": str(out / "report.html"),
        "figures": [f for n in names for f in figures[n]],
        "tables": tables,
        "studies": {
            r.name: {
                "wall_time_s": r.wall_time_s,
                "points_computed": r.points_computed,
                "points_cached": r.points_cached,
                "skipped": r.skipped,
            }
            for r in results
        },
        "wall_time_s": wall,
        "quick": quick,
        "availability": avail,
    }
    with open(out / "summary.json", "w") as fh:
        json.dump(to_strict_json(summary), fh, indent=1, allow_nan=False)
    return summary


def _header(env, avail, quick, wall) -> list[tuple[str, str]]:
    return [
        ("mode", "quick (reduced grids)" if quick else "full"),
        ("total wall time", f"{wall:.1f} s"),
        ("git revision", env["git_revision"]),
        ("date", env["date"]),
        ("machine", f"{env['platform']}, {env['machine']}, {env['cpu_count']} cores"),
        ("python", env["python"]),
        ("packages", ", ".join(f"{k} {v}" for k, v in env["packages"].items())),
    ] + [(f"model: {k}", v) for k, v in avail.items()]


def _markdown(results, figures, fig_notes, env, avail, quick, wall, out: Path) -> str:
    lines = ["# Validation report: VP model vs FE reference vs the paper", ""]
    lines += [f"- **{k}**: {v}" for k, v in _header(env, avail, quick, wall)]
    lines += ["", "| study | wall time (s) | points computed | points from cache |", "|---|---|---|---|"]
    lines += [
        f"| {r.name} | {r.wall_time_s:.2f} (+{r.figure_time_s:.1f} figures) | {r.points_computed} | {r.points_cached} |"
        for r in results
    ]
    for r in results:
        lines += [
            "",
            f"## {r.title}",
            "",
            f"_study `{r.name}`: {r.wall_time_s:.2f} s, {r.points_computed} points computed, "
            f"{r.points_cached} from cache_",
            "",
        ]
        lines += [f"- {n}" for n in r.notes + fig_notes.get(r.name, [])]
        lines += [f"- **not computed**: {s}" for s in r.skipped]
        for f in figures.get(r.name, []):
            lines += ["", f"![{Path(f).stem}]({os.path.relpath(f, out)})"]
        for t, rows in r.tables.items():
            lines += ["", f"### {t}", "", f"CSV: `tables/{r.name}_{t}.csv`", "", _md_table(rows)]
    return "\n".join(lines) + "\n"


def _html(results, figures, fig_notes, env, avail, quick, wall) -> str:
    css = (
        "body{font-family:sans-serif;max-width:1200px;margin:auto;padding:1em;font-size:14px}"
        "table{border-collapse:collapse;font-size:11px;margin:0.5em 0}td,th{border:1px solid #bbb;padding:2px 5px}"
        "th{background:#eee}tr.bad td{background:#fde}img{max-width:100%;border:1px solid #ddd;margin:4px 0}"
        "h2{border-bottom:2px solid #446;margin-top:2em}"
    )
    h = [
        f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>Validation report</title><style>{css}</style>"
        "</head><body><h1>Validation report: VP model vs FE reference vs the paper</h1><ul>"
    ]
    h += [f"<li><b>{html.escape(k)}</b>: {html.escape(v)}</li>" for k, v in _header(env, avail, quick, wall)]
    h.append("</ul>")
    h.append(
        _html_table(
            [
                {
                    "study": r.name,
                    "wall_time_s": r.wall_time_s,
                    "points_computed": r.points_computed,
                    "points_cached": r.points_cached,
                }
                for r in results
            ]
        )
    )
    for r in results:
        h.append(f"<h2>{html.escape(r.title)}</h2><ul>")
        h += [f"<li>{html.escape(n)}</li>" for n in r.notes + fig_notes.get(r.name, [])]
        h += [f"<li><b>not computed</b>: {html.escape(s)}</li>" for s in r.skipped]
        h.append("</ul>")
        for f in figures.get(r.name, []):
            b64 = base64.b64encode(Path(f).read_bytes()).decode()
            h.append(f"<img alt='{html.escape(Path(f).stem)}' src='data:image/png;base64,{b64}'/>")
        for t, rows in r.tables.items():
            h.append(f"<h3>{html.escape(t)}</h3>")
            h.append(_html_table(rows))
    h.append("</body></html>")
    return "\n".join(h)
