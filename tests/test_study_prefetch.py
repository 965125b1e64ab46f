"""A study computed by the prefetch process (validation.execution.study_prefetch) is the study run
here: same tables, and its points are in the shared cache under the parent's fingerprint (a run
here afterwards computes none); a study that fails there is handed back as None (run here)."""

from __future__ import annotations

import pytest


@pytest.fixture
def prefetch_friction(monkeypatch):
    from validation.execution import study_prefetch

    monkeypatch.setattr(study_prefetch, "PREFETCH", ("friction", "no-such-study"))
    return study_prefetch


def test_prefetched_study_equals_the_study_run_here(prefetch_friction, tmp_path, prototype):
    from validation.execution.runner import GridRunner
    from validation.studies import Context, run_study

    fp = "test-fingerprint"
    pre = prefetch_friction.StudyPrefetch(["friction", "convergence"], True, tmp_path, fp, prototype)
    try:
        assert pre.take("convergence") is None  # not a prefetched study
        remote = pre.take("friction")
        assert pre.take("friction") is None  # handed over once
        assert pre.taken == ["friction"]
    finally:
        pre.close()
    assert remote is not None and remote.points_computed > 0 and remote.points_cached == 0
    ctx = Context(quick=True, cache_dir=tmp_path, design=prototype)
    ctx._runner = GridRunner(tmp_path, fp)
    here = run_study("friction", ctx)
    ctx.close()
    assert here.points_computed == 0 and here.points_cached == remote.points_computed
    assert here.tables == remote.tables


def test_a_study_failing_there_is_run_here(prefetch_friction, tmp_path, prototype):
    pre = prefetch_friction.StudyPrefetch(["no-such-study"], True, tmp_path, "fp", prototype)
    try:
        assert pre.take("no-such-study") is None
    finally:
        pre.close()


def test_report_takes_the_prefetched_study(prefetch_friction, tmp_path, prototype):
    from validation.report import build_report

    kw = dict(quick=True, only=["friction"], cache_dir=tmp_path / "cache", render=False, design=prototype)
    with_pre = build_report(tmp_path / "a", prefetch=True, **kw)
    without = build_report(tmp_path / "b", **kw)
    assert with_pre["prefetched_studies"] == ["friction"] and without["prefetched_studies"] == []
    assert sorted(with_pre["tables"]) != [] and len(with_pre["tables"]) == len(without["tables"])
    assert [p.rsplit("/", 1)[1] for p in with_pre["figures"]] == [p.rsplit("/", 1)[1] for p in without["figures"]]
    md = (tmp_path / "a" / "report.md").read_text()
    assert "computed by a second process of vpfea validate" in md


def test_prefetch_only_with_three_cores_or_more():
    from validation.cli.validate import prefetch_default

    assert [prefetch_default(n) for n in (1, 2, 3, 16)] == [False, False, True, True]
