"""``python -m validation.gallery``: the page and PNGs of docs/gallery from a finished report (no study run)."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("PIL")


def _fake_report(d, names):
    import numpy as np
    from PIL import Image

    (d / "figures").mkdir(parents=True)
    rng = np.random.default_rng(0)
    for n in names:  # noisy images: a palette makes them much smaller, recompression does not
        Image.fromarray(rng.integers(0, 255, (120, 160, 3), dtype=np.uint8)).save(d / "figures" / n)
    (d / "report.md").write_text("# r\n\n- **git revision**: abc123\n- **date**: today\n\n## s\n- **x**: y\n")
    info = [
        {"file": str(d / "figures" / n), "name": n, "title": f"Title {i}", "caption": f"Caption {i}.", "study": "s1"}
        for i, n in enumerate(names)
    ]
    summary = {"quick": True, "figure_info": info, "studies": {"s1": {"title": "Study one"}, "s2": {"title": "Two"}}}
    (d / "summary.json").write_text(json.dumps(summary))
    return d


def test_gallery_page_pngs_and_stale_files(tmp_path):
    from validation.gallery import MARKER, build_gallery

    out = tmp_path / "gallery"
    res = build_gallery(_fake_report(tmp_path / "r1", ["a.png", "b.png"]), out)
    page = (out / "README.md").read_text()
    assert page.startswith(MARKER)
    assert "python -m validation.gallery --out docs/gallery" in page
    from PIL import Image

    for i, n in enumerate(["a.png", "b.png"]):
        with Image.open(out / n) as img:  # the figure itself (recompressed), at its own size
            assert img.format == "PNG" and img.size == (160, 120)
        assert f"![Title {i}]({n})" in page and f"Caption {i}." in page
    assert page.index("## Study one") < page.index("### Title 0") < page.index("### Title 1")
    assert "Two (`s2`): no figures" in page and "**git revision**: abc123" in page
    assert res["figures"] == ["a.png", "b.png"] and not res["over_budget"]

    (out / "unrelated.png").write_bytes(b"x")  # not shown by the gallery: left alone
    res = build_gallery(_fake_report(tmp_path / "r2", ["b.png", "c.png"]), out)
    assert res["removed"] == ["a.png"] and not (out / "a.png").exists()
    assert (out / "c.png").is_file() and (out / "unrelated.png").is_file()


def test_gallery_over_budget_uses_a_palette_and_refuses_foreign_pages(tmp_path):
    from PIL import Image

    from validation.gallery import build_gallery

    rep = _fake_report(tmp_path / "r", ["a.png"])
    full = build_gallery(rep, tmp_path / "g1")["total_bytes"]
    small = build_gallery(rep, tmp_path / "g2", max_total_mb=full / 2e6)
    assert small["total_bytes"] < full
    with Image.open(tmp_path / "g2" / "a.png") as im:
        assert im.mode == "P" and im.size == (160, 120)

    foreign = tmp_path / "g3"
    foreign.mkdir()
    (foreign / "README.md").write_text("# somebody's page\n")
    with pytest.raises(SystemExit, match="not written by validation.gallery"):
        build_gallery(rep, foreign)
