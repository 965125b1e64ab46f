"""Run the studies and write the report: report.md, a self-contained report.html, PNGs, CSV/JSON.

:func:`build_report` runs the requested studies through one
:class:`~validation.studies.Context` (cached, resumable), makes the charts
(:mod:`validation.plots`) and renders (:mod:`validation.render`), writes every table as
CSV and JSON under ``out/tables``, every figure under ``out/figures``, and the two
reports.  The HTML embeds the PNGs as base64 (one file to mail around).

Each study's figures are drawn by :mod:`validation.report_figures`, its tables written and
formatted by :mod:`validation.report_tables` (:func:`write_table` is importable from here too).
Inside ``vpfea validate`` the figures of a finished study are drawn by the figure worker process
while the next study runs (:mod:`validation.report_drawing`); called directly, here.
"""

from __future__ import annotations

import base64
import datetime
import html
import json
import os
import platform
import subprocess
import time
from pathlib import Path

from vp_model.results import to_strict_json

from .execution.cache import default_cache_dir
from .report_captions import anchor, figure_info
from .report_drawing import FigureDrawer
from .report_figures import study_figures
from .report_tables import html_table, md_table, write_table
from .studies import STUDIES, Context, StudyResult, run_study

__all__ = ["build_report", "environment", "write_table"]


def _blas_threads() -> str:
    """The bundled OpenBLAS thread counts (``vpfea`` sets one: :mod:`vp_model.blas_threads`)."""
    from vp_model.blas_threads import threads

    counts = sorted(set(threads().values()))
    return ", ".join(map(str, counts)) or "no bundled OpenBLAS found"


#: (module, distribution) of the packages whose versions the report states
_PACKAGES = (
    ("numpy", "numpy"),
    ("scipy", "scipy"),
    ("skfem", "scikit-fem"),
    ("matplotlib", "matplotlib"),
    ("pyvista", "pyvista"),
    ("meshio", "meshio"),
    ("gmsh", "gmsh"),
    ("tqdm", "tqdm"),
)


def environment() -> dict:
    """Versions, machine and code revision.  The versions are the installed distributions'
    (:mod:`importlib.metadata`: importing pyvista, gmsh and scikit-fem only to read their
    ``__version__`` cost 2-4 s of every report; whether a model imports is
    :func:`validation.registry.availability`'s to say)."""
    from importlib import metadata

    vers = {}
    for mod, dist in _PACKAGES:
        try:
            vers[mod] = metadata.version(dist)
        except metadata.PackageNotFoundError:  # an optional package missing is a fact to report
            vers[mod] = "not installed"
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
        "blas_threads": _blas_threads(),
        "git_revision": rev + (" (working tree modified)" if dirty else ""),
        "date": datetime.datetime.now().isoformat(timespec="seconds"),
    }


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
    prefetch: bool = False,
    figure_cache: bool | None = None,
) -> dict:
    """Run the studies, write the report; returns {"report", "report_html", "figures", "tables", ...}.

    ``runner`` (a :class:`~validation.execution.runner.GridRunner`, e.g. from
    :func:`validation.cli.execution.make_runner`) replaces the one made from ``cache_dir`` and
    ``workers``; its cache fingerprint must include the design's.  ``prefetch``: the leaf studies of
    :data:`~validation.execution.study_prefetch.PREFETCH` computed by a second process meanwhile
    (for a serial runner: ``vpfea validate --quick``).  ``figure_cache`` (default
    :func:`~validation.execution.figure_cache.figure_cache_default`): a study whose figures were drawn
    before from the same inputs gets those PNGs back (:mod:`validation.execution.figure_cache`,
    under the grid cache); False draws every figure (the previous path)."""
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
    # progress: one bar per study (run_study's), no bar over the studies around them
    from .execution.figure_cache import FigureCache, figure_cache_default
    from .execution.figure_saves import active_saver

    # inside vpfea validate the figures are drawn by the figure worker while the next study runs;
    # a study drawn before from the same inputs gets those PNGs (the figure cache, under the grid cache)
    if figure_cache is None:
        figure_cache = figure_cache_default()
    root = getattr(ctx.runner, "cache_dir", None)  # (None: no grid cache, no figure cache)
    fcache = FigureCache(Path(root) / "_figures") if figure_cache and root else None
    drawer = FigureDrawer(ctx, figdir, render, active_saver(), draw=study_figures, figure_cache=fcache)
    pre = None
    if prefetch and not ctx.runner.parallel:
        from .execution.study_prefetch import StudyPrefetch

        pre = ctx.prefetch = StudyPrefetch(names, quick, ctx.runner.cache_dir, ctx.runner.fingerprint, ctx.design)
    try:
        done: dict[str, StudyResult] = {}
        pending = list(names)
        while pending:  # report order, but a prefetched study still running waits for the others
            n = next((m for m in pending if pre is None or not pre.has(m) or pre.ready(m)), pending[0])
            pending.remove(n)
            res = ctx.results.get(n) or (pre.take(n) if pre is not None else None) or run_study(n, ctx)
            ctx.results[n] = done[n] = res
            drawer.submit(n, res)
        results = [done[n] for n in names]
        for n, res in zip(names, results):
            for tname, rows in res.tables.items():
                tables.extend(write_table(rows, tabdir / f"{n}_{tname}"))
        # the environment and the models' imports (availability) while the figure worker draws
        env = environment()
        from .registry import availability

        avail = availability()
        drawn = drawer.collect()
        for n, res in zip(names, results):
            figures[n], fig_notes[n], res.figure_time_s = drawn[n]
    except BaseException:
        if pre is not None:
            pre.close(wait=False)
            pre = None
        raise
    finally:
        if pre is not None:
            pre.close()
        ctx.close()
    prefetched = list(pre.taken) if pre is not None else []
    if ctx.runner.parallel:
        serial = ctx.runner.serial_grids
        for res in results:
            mine = [f"{d} ({why.split(':')[0]})" for s_, d, why in serial if s_ == res.name]
            res.notes.append(
                f"grid points computed {ctx.runner.describe()}"
                + (f"; run serially in the parent: {', '.join(mine)}" if mine else "")
                + ". Timed points (the convergence study's medians) always run serially, alone."
            )
    wall = time.perf_counter() - t_all
    md = _markdown(results, figures, fig_notes, env, avail, quick, wall, out)
    (out / "report.md").write_text(md)
    (out / "report.html").write_text(_html(results, figures, fig_notes, env, avail, quick, wall))
    summary = {
        "report": str(out / "report.md"),
        "report_html": str(out / "report.html"),
        "figures": [f for n in names for f in figures[n]],
        # title, caption and HTML id of every figure, in report order (the gallery's source)
        "figure_info": [dict(figure_info(f), study=n) for n in names for f in figures[n]],
        "tables": tables,
        "studies": {
            r.name: {
                "title": r.title,
                "wall_time_s": r.wall_time_s,
                "points_computed": r.points_computed,
                "points_cached": r.points_cached,
                "skipped": r.skipped,
            }
            for r in results
        },
        "wall_time_s": wall,
        "prefetched_studies": prefetched,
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
    verdicts = _verdicts(results)
    if verdicts:
        lines += ["", "## Verdicts", ""] + [f"- {v}" for v in verdicts]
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
            fi = figure_info(f)
            lines += ["", f"![{fi['title']}]({os.path.relpath(f, out)})", "", f"_{fi['title']}._ {fi['caption']}"]
        for t, rows in r.tables.items():
            lines += ["", f"### {t}", "", f"CSV: `tables/{r.name}_{t}.csv`", "", md_table(rows)]
    return "\n".join(lines) + "\n"


def _verdicts(results) -> list[str]:
    """The studies' verdicts (their notes that begin "Verdict"), for the report's summary."""
    return [n for r in results for n in r.notes if n.startswith("Verdict")]


def _html(results, figures, fig_notes, env, avail, quick, wall) -> str:
    css = (
        "body{font-family:sans-serif;max-width:1200px;margin:auto;padding:1em;font-size:14px}"
        "table{border-collapse:collapse;font-size:11px;margin:0.5em 0}td,th{border:1px solid #bbb;padding:2px 5px}"
        "th{background:#eee}tr.bad td{background:#fde}img{max-width:100%;border:1px solid #ddd;margin:4px 0}"
        "h2{border-bottom:2px solid #446;margin-top:2em}figure{margin:1em 0}figcaption{font-size:13px;color:#333}"
    )
    h = [
        f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>Validation report</title><style>{css}</style>"
        "</head><body><h1>Validation report: VP model vs FE reference vs the paper</h1><ul>"
    ]
    h += [f"<li><b>{html.escape(k)}</b>: {html.escape(v)}</li>" for k, v in _header(env, avail, quick, wall)]
    h.append("</ul>")
    # contents: every study section, then its figures (internal links, checked by tests/test_report_browser.py)
    h.append("<nav><b>Contents</b><ul>")
    for r in results:
        figs = "".join(
            f"<li><a href='#{fi['id']}'>{html.escape(fi['title'])}</a></li>"
            for fi in map(figure_info, figures.get(r.name, []))
        )
        h.append(
            f"<li><a href='#study-{anchor(r.name)}'>{html.escape(r.title)}</a>" + (f"<ul>{figs}</ul>" if figs else "")
        )
        h.append("</li>")
    h.append("</ul></nav>")
    h.append(
        html_table(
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
    verdicts = _verdicts(results)
    if verdicts:
        h.append("<section id='verdicts'><b>Verdicts</b><ul>" + "".join(f"<li>{html.escape(v)}</li>" for v in verdicts))
        h.append("</ul></section>")
    for r in results:
        h.append(f"<h2 id='study-{anchor(r.name)}' data-study='{html.escape(r.name)}'>{html.escape(r.title)}</h2><ul>")
        h += [f"<li>{html.escape(n)}</li>" for n in r.notes + fig_notes.get(r.name, [])]
        h += [f"<li><b>not computed</b>: {html.escape(s)}</li>" for s in r.skipped]
        h.append("</ul>")
        for f in figures.get(r.name, []):
            fi = figure_info(f)
            b64 = base64.b64encode(Path(f).read_bytes()).decode()
            h.append(
                f"<figure id='{fi['id']}' data-file='{html.escape(fi['name'])}'>"
                f"<img alt='{html.escape(fi['title'])}' src='data:image/png;base64,{b64}'/>"
                f"<figcaption><b>{html.escape(fi['title'])}.</b> {html.escape(fi['caption'])}</figcaption></figure>"
            )
        for t, rows in r.tables.items():
            base = f"tables/{r.name}_{t}"
            h.append(f"<h3 id='table-{anchor(r.name + '_' + t)}'>{html.escape(t)}</h3>")
            h.append(
                f"<p>CSV: <a href='{html.escape(base)}.csv'>{html.escape(base)}.csv</a>, JSON: "
                f"<a href='{html.escape(base)}.json'>{html.escape(base)}.json</a></p>"
            )
            h.append(html_table(rows))
    h.append("</body></html>")
    return "\n".join(h)
