"""Checks that were missing (issue 24, "tests that cannot fail"): every figure and every table of
the full quick report is in its HTML report, embedded and shown as written.

The rods reference's out-of-plane convergence order is in test_rods_paths.py
(test_spatial_refinement_order)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

pytest.importorskip("matplotlib")

from test_report_embeds import _check_report  # noqa: E402


def test_every_figure_and_table_of_the_quick_report_is_in_its_html(quick_report):
    """``vpfea validate --quick`` (every study): each PNG of figures/ is embedded byte for byte in
    report.html with its title and caption, each table of tables/ is linked and shown with its
    columns and rows; the report's own lists (summary: figures, figure_info, tables) name exactly
    those files, and the run's printed summary agrees with summary.json."""
    out, printed = quick_report
    page = _check_report(out)
    summary = json.loads((out / "summary.json").read_text())
    assert [Path(f).name for f in printed["figures"]] == [Path(f).name for f in summary["figures"]]
    assert len(page.figures) == len(summary["figures"]) >= 12
    # every study that ran has its section, and each of its figures sits under it
    studies = list(summary["studies"])
    assert {f"study-{s}" for s in studies} <= set(page.ids)
    assert {fi["study"] for fi in summary["figure_info"]} <= set(studies)
    tables = {Path(t).stem for t in summary["tables"]}
    assert all(any(t.startswith(f"{s}_") for s in studies) for t in tables)
    assert len(tables) == len([h for h in page.h3 if h.startswith("table-")])
