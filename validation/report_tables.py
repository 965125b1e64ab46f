"""The report's tables: every study table written as CSV and JSON (:func:`write_table`), and
shown in the report as Markdown (:func:`md_table`) or HTML (:func:`html_table`), the first
:data:`MAX_ROWS` rows with short cell formatting.
"""

from __future__ import annotations

import csv
import html
import json
import math
from pathlib import Path

from vp_model.results import to_jsonable, to_strict_json

__all__ = ["MAX_ROWS", "html_table", "md_table", "write_table"]

#: rows shown per table in the report (all rows are in the CSV/JSON)
MAX_ROWS = 80
#: long columns left out of the report tables (kept in CSV/JSON)
_HIDE = {"traceback", "error_pct_plotted"}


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


def md_table(rows: list[dict]) -> str:
    if not rows:
        return "_(empty)_\n"
    cols = _columns(rows)
    out = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in rows[:MAX_ROWS]:
        out.append("| " + " | ".join(_fmt(r.get(c)) for c in cols) + " |")
    if len(rows) > MAX_ROWS:
        out.append(f"\n_{len(rows) - MAX_ROWS} more rows in the CSV._")
    return "\n".join(out) + "\n"


def html_table(rows: list[dict]) -> str:
    if not rows:
        return "<p><em>(empty)</em></p>"
    cols = _columns(rows)
    h = ["<table><thead><tr>" + "".join(f"<th>{html.escape(c)}</th>" for c in cols) + "</tr></thead><tbody>"]
    for r in rows[:MAX_ROWS]:
        cls = ""
        v = str(r.get("verdict", "")) + str(r.get("converged", ""))
        if "differs" in v or "False" in v or r.get("stable") is False:  # stable: a linearisation's flag
            cls = ' class="bad"'
        h.append(f"<tr{cls}>" + "".join(f"<td>{html.escape(_fmt(r.get(c)))}</td>" for c in cols) + "</tr>")
    h.append("</tbody></table>")
    if len(rows) > MAX_ROWS:
        h.append(f"<p><em>{len(rows) - MAX_ROWS} more rows in the CSV.</em></p>")
    return "\n".join(h)
