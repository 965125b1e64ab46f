"""The grid runner caches every point atomically and resumes an interrupted study."""

import json

import pytest

from validation.execution.cache import code_fingerprint, point_key
from validation.execution.runner import GridRunner


def test_interrupted_study_resumes_without_recomputing(tmp_path):
    calls = []

    def fn(p):
        calls.append(p["i"])
        if p["i"] == 3 and len(calls) == 4:  # the first run is interrupted at point 3
            raise KeyboardInterrupt
        return {"square": p["i"] ** 2}

    points = [{"i": i} for i in range(6)]
    r = GridRunner(tmp_path, fingerprint="fp")
    with pytest.raises(KeyboardInterrupt):
        r.run("demo", points, fn)
    assert calls == [0, 1, 2, 3]
    assert len(list((tmp_path / "demo").glob("*.json"))) == 3  # finished points only, no temp files
    assert not list((tmp_path / "demo").glob(".tmp-*"))
    calls.clear()
    r2 = GridRunner(tmp_path, fingerprint="fp")
    out = r2.run("demo", points, fn)
    assert calls == [3, 4, 5]  # only the missing points
    assert (r2.loaded, r2.computed) == (3, 3)
    assert [o["square"] for o in out] == [i * i for i in range(6)]
    calls.clear()
    GridRunner(tmp_path, fingerprint="fp").run("demo", points, fn)
    assert calls == []  # everything cached
    GridRunner(tmp_path, fingerprint="other").run("demo", points[:1], fn)
    assert calls == [0]  # a code change recomputes


def test_errors_are_recorded_not_raised(tmp_path):
    def fn(p):
        raise RuntimeError("solver blew up")

    out = GridRunner(tmp_path, fingerprint="x").run("bad", [{"a": 1}], fn)
    assert "RuntimeError: solver blew up" in out[0]["error"]
    files = list((tmp_path / "bad").glob("*.json"))
    assert json.loads(files[0].read_text())["params"] == {"a": 1}


def test_keys_and_fingerprint_are_stable():
    assert point_key("s", {"a": 1, "b": 2}, "f") == point_key("s", {"b": 2, "a": 1}, "f")
    assert point_key("s", {"a": 1}, "f") != point_key("s", {"a": 2}, "f")
    assert code_fingerprint() == code_fingerprint() and len(code_fingerprint()) == 16


def test_study_resumes_from_cache_counting_model_calls(tmp_path, monkeypatch):
    """A real study (friction grid) interrupted midway recomputes only the missing points."""
    from validation.studies import Context, friction

    calls = []
    real = friction._point

    def counting(p):
        calls.append(p["mu"])
        if len(calls) == 3 and not getattr(counting, "resumed", False):
            raise KeyboardInterrupt
        return real(p)

    monkeypatch.setattr(friction, "_point", counting)
    mus = [0.1, 0.2, 0.3, 0.4]
    ctx = Context(quick=True, cache_dir=tmp_path, fingerprint="test")
    with pytest.raises(KeyboardInterrupt):
        friction.evaluate(ctx, "T22", mus)
    assert calls == [0.1, 0.2, 0.3]
    counting.resumed = True
    calls.clear()
    rows = friction.evaluate(Context(quick=True, cache_dir=tmp_path, fingerprint="test"), "T22", mus)
    assert calls == [0.3, 0.4]
    assert all(len(r["errors_pct"]) == 9 for r in rows)


@pytest.mark.parametrize(
    "content",
    [
        b"\x89\xff\x00random bytes\xfe",
        b"[1, 2, 3]",
        b'{"params": {"x": 1}}',
        b'{"_schema": 999, "params": {"x": 1}, "y": 2}',
        b'{"_schema": 1, "params": {"x": 2}}',
    ],
)
def test_damaged_cache_entries_are_named_and_recomputed(tmp_path, content):
    """Random bytes, valid JSON of the wrong shape, another schema, another point's record: each
    is named in a CacheWarning and the point recomputed (and the file repaired)."""
    from validation.execution.cache import CacheWarning
    from validation.execution.runner import GridRunner

    r = GridRunner(tmp_path, "fp")
    path = r.path("s", {"x": 1})
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(content)
    with pytest.warns(CacheWarning, match=path.name):
        (rec,) = r.run("s", [{"x": 1}], lambda p: {"y": p["x"] * 2})
    assert rec["y"] == 2 and r.computed == 1
    (again,) = GridRunner(tmp_path, "fp").run("s", [{"x": 1}], lambda p: {"y": -1})
    assert again["y"] == 2  # the repaired entry is read back
