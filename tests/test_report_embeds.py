"""The report embeds every figure it wrote and links and shows every table it wrote.

One cheap end-to-end report (``vpfea validate --quick --only friction --no-render``) and one
report built from hand-made study results with several figures and tables (no study run):
``report.html`` carries each PNG of ``figures/`` as a data URI (byte for byte), with its title
and caption, links each CSV/JSON of ``tables/`` and shows each table; ``report.md`` references
each PNG and names each CSV; ``summary.json`` lists each figure with its title.
"""

from __future__ import annotations

import base64
import csv
import html.parser
import json
import re
from pathlib import Path

import pytest

pytest.importorskip("matplotlib")

from validation.report_tables import MAX_ROWS, _fmt  # noqa: E402


class _Page(html.parser.HTMLParser):
    """The parts of report.html the checks need: figures (id, file, img src/alt, caption), links, ids, h3s."""

    def __init__(self):
        super().__init__()
        self.figures: list[dict] = []
        self.imgs: list[dict] = []
        self.links: list[str] = []
        self.ids: list[str] = []
        self.h3: list[str] = []
        self.tables = 0
        #: h3 id of a table section -> {"cols": header cells, "rows": [cells of each body row]} or "empty"
        self.sections: dict[str, dict | str] = {}
        self._in: str | None = None
        self._section: str | None = None  # a table section waiting for its table
        self._table: dict | None = None  # the table being read
        self._cell: list[str] | None = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if "id" in a:
            self.ids.append(a["id"])
        if tag == "figure":
            self.figures.append({"id": a.get("id"), "file": a.get("data-file"), "caption": ""})
        elif tag == "img":
            self.imgs.append(a)
            if self.figures:
                self.figures[-1]["img"] = a
        elif tag == "a" and "href" in a:
            self.links.append(a["href"])
        elif tag == "table":
            self.tables += 1
            if self._section is not None:
                self._table = self.sections[self._section] = {"cols": [], "rows": []}
                self._section = None
        elif tag == "tr" and self._table is not None and self._table["cols"]:
            self._table["rows"].append([])
        elif tag in ("th", "td") and self._table is not None:
            self._cell = []
        if tag in ("figcaption", "h3", "em"):
            self._in = tag
            if tag == "h3":
                self.h3.append(a.get("id", ""))
                self._section = a["id"] if a.get("id", "").startswith("table-") else None

    def handle_endtag(self, tag):
        if tag == self._in:
            self._in = None
        if tag in ("th", "td") and self._cell is not None and self._table is not None:
            text = "".join(self._cell)
            (self._table["cols"] if tag == "th" else self._table["rows"][-1]).append(text)
            self._cell = None
        elif tag == "table":
            self._table = None

    def handle_data(self, data):
        if self._in == "figcaption":
            self.figures[-1]["caption"] += data
        elif self._in == "em" and self._section is not None and data == "(empty)":
            self.sections[self._section] = "empty"
            self._section = None
        if self._cell is not None:
            self._cell.append(data)


def _png_bytes(src: str) -> bytes:
    prefix = "data:image/png;base64,"
    assert src.startswith(prefix), src[:40]
    return base64.b64decode(src[len(prefix) :])


def _check_report(out: Path) -> _Page:
    """Every PNG under figures/ embedded (bytes equal) with a title, every table linked and shown."""
    page = _Page()
    page.feed((out / "report.html").read_text())
    md = (out / "report.md").read_text()
    summary = json.loads((out / "summary.json").read_text())

    pngs = sorted((out / "figures").glob("*.png"))
    assert pngs, "the report wrote no figure"
    embedded = {f["file"]: f for f in page.figures}
    assert sorted(embedded) == [p.name for p in pngs], "figures/ and the report's <figure>s differ"
    assert len(page.imgs) == len(pngs), "an <img> outside a <figure>, or a figure shown twice"
    for p in pngs:
        f = embedded[p.name]
        assert _png_bytes(f["img"]["src"]) == p.read_bytes(), f"{p.name}: embedded bytes differ from the file"
        assert f["img"].get("alt"), p.name
        assert f["caption"].strip(), f"{p.name}: no caption"
        assert f"(figures/{p.name})" in md, f"report.md does not show {p.name}"
    info = {Path(fi["file"]).name: fi for fi in summary["figure_info"]}
    assert sorted(info) == [p.name for p in pngs]
    assert [Path(f).name for f in summary["figures"]] == [Path(fi["file"]).name for fi in summary["figure_info"]]
    for name, fi in info.items():
        assert fi["title"] and fi["id"] == embedded[name]["id"], name

    csvs = sorted((out / "tables").glob("*.csv"))
    assert csvs, "the report wrote no table"
    # the report's own list of tables is what tables/ holds, each as CSV and JSON
    assert sorted(Path(t).name for t in summary["tables"]) == sorted(
        p.name for p in (out / "tables").iterdir() if p.suffix in (".csv", ".json")
    )
    for c in csvs:
        for ext in (".csv", ".json"):
            rel = f"tables/{c.stem}{ext}"
            assert rel in page.links, f"report.html does not link {rel}"
            assert (out / rel).is_file()
        assert f"table-{c.stem}" in page.h3, f"report.html has no section for table {c.stem}"
        assert f"`tables/{c.stem}.csv`" in md, f"report.md does not name {c.stem}.csv"
        # the table shown is the table written: its columns, its rows (the first MAX_ROWS), its cells
        with open(c, newline="") as fh:
            header, *body = list(csv.reader(fh))
        rows = json.loads((out / "tables" / f"{c.stem}.json").read_text())
        shown = page.sections.get(f"table-{c.stem}")
        if not rows:
            assert shown == "empty", c.stem
            continue
        assert isinstance(shown, dict), f"{c.stem}: no table under its section"
        assert shown["cols"] == header, c.stem
        assert len(shown["rows"]) == min(len(body), MAX_ROWS) == min(len(rows), MAX_ROWS), c.stem
        for cells, row in zip(shown["rows"], rows):
            for col, cell in zip(header, cells):
                if row.get(col) is not None:  # null in JSON: a non-finite number, shown as nan/inf
                    assert cell == _fmt(row[col]), (c.stem, col, cell, row[col])
    # every table section is followed by its table (or the empty-table note); the studies table is one more
    assert page.tables >= len([h for h in page.h3 if h.startswith("table-")])
    # every internal link resolves (the browser test checks the same in chromium)
    for href in page.links:
        if href.startswith("#"):
            assert href[1:] in page.ids, f"dangling internal link {href}"
    assert len(page.ids) == len(set(page.ids)), "duplicate ids"
    return page


def test_quick_friction_report_embeds_every_figure_and_table(tmp_path):
    from validation.report import build_report

    out = tmp_path / "report"
    summary = build_report(out, quick=True, only=["friction"], cache_dir=tmp_path / "cache", render=False)
    page = _check_report(out)
    assert list(summary["studies"]) == ["friction"]
    assert {"#study-friction", "#fig-friction_table2"} <= set(page.links)


def test_report_from_fixture_results_embeds_several_figures_and_tables(tmp_path, monkeypatch):
    """Two studies, three figures (one with characters an id must not carry), four tables, one empty."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from validation import report as rep
    from validation.studies import StudyResult

    def fake_figures(name, res, ctx, figdir, render, notes):
        out = []
        for stem in {"alpha": ["friction_table2", "render_rods_rod22-30N"], "beta": ["unknown figure+1"]}[name]:
            fig, ax = plt.subplots(figsize=(2, 1.5))
            ax.plot([0, 1], [0, len(out) + 1])
            ax.set_title(stem)
            p = figdir / f"{stem}.png"
            fig.savefig(p, dpi=50, metadata={"Title": f"title of {stem}"})
            plt.close(fig)
            out.append(str(p))
        return out

    results = {
        "alpha": StudyResult(
            name="alpha", title="Alpha study", tables={"one": [{"a": 1.0, "b": "x"}], "two": [{"c": None}]}
        ),
        "beta": StudyResult(name="beta", title="Beta study", tables={"three": [{"d": 2}], "empty": []}),
    }

    class FakeContext:
        def __init__(self, **kw):
            self.results = {}
            self.runner = type("R", (), {"parallel": False})()

        def close(self):
            pass

    monkeypatch.setattr(rep, "STUDIES", {"alpha": "x", "beta": "y"})
    monkeypatch.setattr(rep, "Context", FakeContext)
    monkeypatch.setattr(rep, "run_study", lambda n, ctx: results[n])
    monkeypatch.setattr(rep, "study_figures", fake_figures)
    out = tmp_path / "report"
    summary = rep.build_report(out, quick=True, cache_dir=tmp_path / "cache", render=False)
    page = _check_report(out)
    assert len(page.figures) == 3
    assert all(re.fullmatch(r"[A-Za-z0-9_-]+", f["id"]) for f in page.figures)
    titles = {Path(fi["file"]).name: fi["title"] for fi in summary["figure_info"]}
    assert titles["render_rods_rod22-30N.png"] == "Rods reference render, rod22-30N"
    assert titles["unknown figure+1.png"] == "title of unknown figure+1"  # no caption entry: the PNG's own title
    assert [fi["study"] for fi in summary["figure_info"]] == ["alpha", "alpha", "beta"]
    assert {s: v["title"] for s, v in summary["studies"].items()} == {"alpha": "Alpha study", "beta": "Beta study"}
