"""The design sweep (issue 14, part 2): sampling, refusal before submission, resume, rules, select."""

from __future__ import annotations

import csv
import functools
import json

import numpy as np
import pytest

from vp_model.results import InputError

from conftest import cheap_design_params  # noqa: E402
from validation import sweep as ds
from validation.execution.runner import GridRunner
from validation.sweep import sweep_map as sm
from validation.sweep.trust_rules import evaluate, fit_rule

_cheap = cheap_design_params


@functools.cache
def _direct_errors(**params) -> dict:
    """A design's errors (%) computed here, outside the sweep: the VP coupled contact (free holes,
    n = 1) against the free-hole rods on each actuated case, and the paper VP's gravity sag
    (n = 1) against the rods (the sweep's sag reference); the paper's lumping, as the sweep's main grid."""
    from fea_reference.rods import RodsOptions
    from fea_reference.rods import solve_static as rods_static
    from vp_model import Lumping, solve_static

    from validation.sweep.protocol import ACTUATED_CASES, load_cases

    design = ds.build_design(params)
    cases = load_cases(design, params["tension_fraction"])
    straight = np.array([0.0, 0.0, design.length_m])

    def err(tip, ref):
        return float(np.linalg.norm(tip - ref) / np.linalg.norm(ref - straight) * 100)

    out = {}
    for c in ACTUATED_CASES:
        ref = rods_static(design, cases[c], RodsOptions(holes="free")).tip_position_m
        vp = solve_static(
            design, cases[c], contact="coupled", holes="free", lumping=Lumping.paper(), torsion=False
        ).tip_position_m
        out[c] = err(vp, ref)
        # the adaptive grid: today's default VP refined to --tol 1% (quick: up to n = 4)
        from vp_model.refinement import solve_static_refined

        r = solve_static_refined(design, cases[c], tol="1%", max_subsegments=4)
        out[f"adapt_{c}"] = (err(r.result.tip_position_m, ref), r.estimate.level, r.estimate.estimate_m)
        out[f"adapt_{c}_err_m"] = float(np.linalg.norm(r.result.tip_position_m - ref))
    ref = rods_static(design, cases["zero"], RodsOptions(holes="free")).tip_position_m
    sag = solve_static(design, cases["zero"], contact="paper", lumping=Lumping.paper(), torsion=False).tip_position_m
    out["sag"] = err(sag, ref)
    return out


def test_sampling_deterministic_nested_and_within_ranges():
    a, b = ds.sample_designs(24), ds.sample_designs(24)
    assert a.designs == b.designs
    small = ds.sample_designs(8)
    assert small.designs == a.designs[:8]  # nested: a bigger run extends a smaller one
    for d in a.designs:
        for k, (lo, hi, kind) in ds.SPACE.items():
            assert lo <= d[k] <= hi, (k, d[k])
            if kind == "int":
                assert isinstance(d[k], int)
        ds.design_from_params({k: d[k] for k in ds.PARAMS})  # every kept design is valid
    # dropped samples are counted with the parameter at fault and the reason
    assert a.drawn == len(a.designs) + len(a.dropped)
    assert all(f in ds.PARAMS and why for _, _, why, f in a.dropped)


@pytest.mark.parametrize(
    "change, field",
    [
        ({"hole_radius_m": 0.030}, "hole_radius_m"),  # outside the range
        ({"disks_per_segment": 1}, "disks_per_segment"),
        ({"disks_per_segment": 2.5}, "disks_per_segment"),  # not an integer
        (
            {
                "n_segments": 3,
                "disks_per_segment": 12,
                "spacing_m": 0.06,
                "core_diameter_m": 0.6e-3,
                "rod_diameter_m": 0.6e-3,
            },
            "spacing_m",
        ),  # cannot hold itself up under gravity
        (
            {
                "disks_per_segment": 12,
                "spacing_m": 0.015,
                "hole_radius_m": 0.02,
                "tension_fraction": 1.0,
                "rod_diameter_m": 0.6e-3,
                "core_diameter_m": 1.5e-3,
            },
            "tension_fraction",
        ),  # would curl past 270 deg
    ],
)
def test_impossible_design_refused_naming_the_parameter(change, field):
    with pytest.raises(InputError) as exc:
        ds.design_from_params(_cheap(**change))
    assert exc.value.field == field and field in str(exc.value) or exc.value.field == field


def test_impossible_design_refused_before_any_point(tmp_path):
    calls = []

    def spy(p):  # a serial runner may take a closure
        calls.append(p)
        return {}

    runner = GridRunner(tmp_path, fingerprint="test")
    with pytest.raises(InputError) as exc:
        ds.run_sweep(runner, explicit=[_cheap(), _cheap(spacing_m=0.1)], quick=True, point_fn=spy)
    assert "spacing_m" in str(exc.value)
    assert calls == [] and runner.computed == 0 and not any(tmp_path.rglob("*.json"))


class Interrupting:
    """design_point that raises KeyboardInterrupt after ``k`` points (an interrupted run)."""

    def __init__(self, k: int):
        self.k, self.calls = k, 0

    def __call__(self, p):
        if self.calls >= self.k:
            raise KeyboardInterrupt
        self.calls += 1
        return ds.design_point(p)


def test_tiny_sweep_runs_and_resumes(tmp_path):
    designs = [_cheap(), _cheap(n_segments=2), _cheap(disks_per_segment=3, tension_fraction=0.1)]
    runner = GridRunner(tmp_path, fingerprint="test")
    with pytest.raises(KeyboardInterrupt):
        ds.run_sweep(runner, explicit=designs, quick=True, point_fn=Interrupting(2))
    assert len(list((tmp_path / ds.NAME).glob("*.json"))) == 2
    fn = Interrupting(10)
    res = ds.run_sweep(runner, explicit=designs, quick=True, point_fn=fn)
    assert fn.calls == 1 and res.computed == 1 and res.loaded == 2  # only the missing point ran
    assert len(res.rows) == 3
    for r in res.rows:  # each row: the worst of its three cases, and the smallest level meeting 1 %
        cases = [r[f"{c}|coupled_n1_pct"] for c in ("proximal", "distal", "mixed")]
        assert r["rods_converged"] and r["act_coupled_n1_pct"] == max(cases)
        assert (r["min_n_coupled"] == 1) == (max(cases) <= 1.0)
    # the first design's numbers are the models' own, computed outside the sweep (measured 0.147,
    # 0.178 and 0.010 % for the coupled contact, 9.40 % for the paper VP's sag)
    direct = _direct_errors(**_cheap())
    row = res.rows[0]
    for c in ("proximal", "distal", "mixed"):
        assert row[f"{c}|coupled_n1_pct"] == pytest.approx(direct[c], rel=1e-9), c
    assert row["sag_n1_pct"] == pytest.approx(direct["sag"], rel=1e-9)
    res2 = ds.run_sweep(runner, explicit=designs, quick=True, point_fn=Interrupting(0))
    assert res2.computed == 0 and res2.loaded == 3
    assert [r["act_coupled_n1_pct"] for r in res2.rows] == [r["act_coupled_n1_pct"] for r in res.rows]
    # --cached-only: the finished designs of a bigger plan, nothing computed
    more = designs + [_cheap(disks_per_segment=4)]
    res3 = ds.run_sweep(runner, explicit=more, quick=True, point_fn=Interrupting(0), cached_only=True)
    assert res3.computed == 0 and [r["id"] for r in res3.rows] == [r["id"] for r in res.rows]
    # the tributary-lumping grid: its own points, errors against the main grid's references
    res4 = ds.run_sweep(runner, explicit=designs[:1], quick=True, point_fn=Interrupting(0), tributary=True)
    assert res4.computed == 1 and res4.rows[0]["act_trib_coupled_n1_pct"] is not None
    assert res4.rows[0]["trib_sag_n1_pct"] is not None and res4.rows[0]["min_n_trib"] in (1, 2, None)


def test_rule_recovers_a_known_threshold_and_holds_out():
    rng = np.random.default_rng(3)
    n = 400
    x, z = rng.uniform(0, 1, n), rng.uniform(0, 10, n)
    y = x <= 0.3
    tr, he = np.arange(n) < 280, np.arange(n) >= 280
    X = {"x": x[tr], "z": z[tr]}
    exact = fit_rule("t", "claim", X, y[tr], ["x", "z"], min_precision=1.0)
    assert [c[:2] for c in exact.conditions] == [("x", "<=")] and 0.25 <= exact.conditions[0][2] <= 0.30
    # at 95 % precision the region may reach a little past the threshold (0.3 / 0.95 = 0.32)
    rule = fit_rule("t", "claim", X, y[tr], ["x", "z"], min_precision=0.95)
    assert len(rule.conditions) == 1
    g, op, t = rule.conditions[0]
    assert g == "x" and op == "<=" and 0.27 <= t <= 0.33 and rule.train_precision >= 0.95
    evaluate(rule, {"x": x[he], "z": z[he]}, y[he])
    inside = x[he] <= t
    assert rule.held_support == int(inside.sum())
    assert rule.held_precision == pytest.approx(float(y[he][inside].mean()))
    assert rule.held_precision >= 0.95
    # the sweep's criterion: the 95 % Wilson lower bound of the precision (8 of 8 is only 0.68)
    from validation.sweep.trust_rules import wilson_lower

    assert float(wilson_lower(8, 8)) == pytest.approx(0.676, abs=0.01)
    w = fit_rule("t", "claim", X, y[tr], ["x", "z"], min_precision=0.8, wilson=True)
    assert [c[:2] for c in w.conditions] == [("x", "<=")] and 0.25 <= w.conditions[0][2] <= 0.33
    # a target no box predicts gives no region, and says so
    none = fit_rule("t", "claim", X, rng.uniform(size=tr.sum()) < 0.5, ["x", "z"], min_precision=0.99)
    assert none.conditions == [] and none.note


def _synthetic_map(tmp_path):
    plan = ds.sample_designs(30)
    rows = []
    for d in plan.designs:
        g = ds.groups(d)
        ok = g["theta_sp"] < 0.1
        rows.append(
            {
                **d,
                **g,
                "rods_converged": True,
                "min_n_coupled": 1 if ok else 2,
                "act_coupled_n1_pct": 0.5 if ok else 3.0,
                "act_paper_n1_pct": 2.0,
                "paper_failed": False,
                "coupled_failed": False,
                "sag_n1_pct": 6.0,
                "sag_n2_pct": 6.5,
                "sag_n4_pct": 7.0,
                "f1_n1_pct": 4.0,
                **{f"{c}|coupled_n1_pct": 0.5 if ok else 3.0 for c in ds.ACTUATED_CASES},
                **{f"{c}|coupled_n2_pct": 0.4 for c in ds.ACTUATED_CASES},
            }
        )
    train, held = ds.split([r["id"] for r in rows])
    rules = sm.fit_rules(rows, train, held)
    m = sm.make_map(rows, rules, train, held, ds.LADDER)
    path = tmp_path / "map.json"
    path.write_text(json.dumps(m))
    return path


def test_select_with_map_says_when_it_extrapolates(tmp_path, capsys):
    from vp_model.design_io import save_design

    from validation.cli import main

    path = _synthetic_map(tmp_path)
    far = ds.build_design(_cheap(n_segments=2, disks_per_segment=4, spacing_m=0.03)).with_segments(
        disk_spacing_m=0.08
    )  # 80 mm spacing: outside the sweep's 15-60 mm
    save_design(far, tmp_path / "far.toml")
    rc = main(
        [
            "select",
            "--robot",
            str(tmp_path / "far.toml"),
            "--case",
            "rod11-10N",
            "--tol",
            "1",
            "--map",
            str(path),
            "--json",
        ]
    )
    d = json.loads(capsys.readouterr().out)
    assert rc == 0 and d["mode"] == "sweep map"
    assert any("spacing_m" in e for e in d["extrapolation"])
    rc = main(
        ["select", "--robot", str(tmp_path / "far.toml"), "--case", "rod11-10N", "--tol", "1", "--map", str(path)]
    )
    assert "EXTRAPOLATION" in capsys.readouterr().out
    # a design inside the ranges: no extrapolation, an answer from the nearest designs
    near = ds.build_design(_cheap(n_segments=2, disks_per_segment=4))
    save_design(near, tmp_path / "near.toml")
    rc = main(
        [
            "select",
            "--robot",
            str(tmp_path / "near.toml"),
            "--case",
            "rod11-10N",
            "--tol",
            "1",
            "--map",
            str(path),
            "--json",
        ]
    )
    d = json.loads(capsys.readouterr().out)
    assert rc == 0 and d["extrapolation"] == [] and d["recommendation"]["model"] == "vp"
    assert d["neighbours"] and all("min_n_coupled" in n for n in d["neighbours"])


def test_sweep_cli_quick(tmp_path, capsys, monkeypatch):
    """vpfea sweep end to end on two cheap designs (the sampler replaced), outputs written."""
    from validation.cli import main

    monkeypatch.setattr(
        "validation.sweep.run.plan_sweep",
        lambda n=None, explicit=None, seed=ds.SEED, max_disks=None: ds.SweepPlan(
            designs=[{"id": "a", **_cheap()}, {"id": "b", **_cheap(n_segments=2)}], drawn=2
        ),
    )
    rc = main(
        [
            "sweep",
            "--out",
            str(tmp_path / "out"),
            "--quick",
            "--cache",
            str(tmp_path / "cache"),
            "--json",
            "--no-figures",
        ]
    )
    d = json.loads(capsys.readouterr().out)
    # the main grid and the adaptive grid (today's default VP refined to --tol 1%), 2 designs each
    assert rc == 0 and d["designs"] == 2 and (d["computed"], d["loaded"]) == (4, 0)
    out = tmp_path / "out"
    with open(out / "sweep_designs.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["id"] for r in rows] == ["a", "b"]
    for r, params in zip(rows, (_cheap(), _cheap(n_segments=2))):
        assert {k: float(r[k]) for k in ds.PARAMS} == pytest.approx({k: float(params[k]) for k in ds.PARAMS})
    # the numbers in the table are the models' own (computed here, outside the sweep)
    direct = _direct_errors(**_cheap())
    for c in ("proximal", "distal", "mixed"):
        assert float(rows[0][f"{c}|coupled_n1_pct"]) == pytest.approx(direct[c], rel=1e-9), c
    assert float(rows[0]["act_coupled_n1_pct"]) == pytest.approx(
        max(direct[c] for c in ("proximal", "distal", "mixed"))
    )
    assert float(rows[0]["sag_n1_pct"]) == pytest.approx(direct["sag"], rel=1e-9)
    for c in ("proximal", "distal", "mixed"):
        err, level, est_m = direct[f"adapt_{c}"]
        assert float(rows[0][f"adapt_{c}_true_pct"]) == pytest.approx(err, rel=1e-9), c
        assert int(rows[0][f"adapt_{c}_level"]) == level and float(rows[0][f"adapt_{c}_est_pct"]) > 0
        assert (rows[0][f"adapt_{c}_bracket"] == "True") == (est_m >= direct[f"adapt_{c}_err_m"])
    # design b (two segments) needs n = 2 to meet 1 % (measured 5.56 % at n = 1), design a n = 1
    assert [r["min_n_coupled"] for r in rows] == ["1", "2"] and float(rows[1]["act_coupled_n1_pct"]) > 1.0
    summary = json.loads((out / "sweep_summary.json").read_text())
    assert summary["designs"] == 2 and summary["coupled"]["n<=1"] == {"count": 1, "of": 2, "fraction": 0.5}
    m = json.loads((out / "design_sweep_map.json").read_text())
    assert [x["id"] for x in m["designs"]] == ["a", "b"] and m["quick"] is True
    assert json.loads((tmp_path / "cache" / "design_sweep_map.json").read_text()) == m
    rules = json.loads((out / "sweep_rules.json").read_text())
    md = (out / "sweep_rules.md").read_text()
    assert rules and all(r["claim"] in md for r in rules)


@pytest.mark.slow
def test_twenty_design_sweep(tmp_path, capsys):
    """The first 20 designs of the default sweep end to end (the default 300 take about an hour on
    2 cores: docs/design-sweep), on the default process pool."""
    from validation.cli import main

    rc = main(
        ["sweep", "--out", str(tmp_path / "out"), "--cache", str(tmp_path / "cache"), "--json", "--designs", "20"]
    )
    d = json.loads(capsys.readouterr().out)
    assert rc == 0 and d["designs"] == 20 and len(d["figures"]) == 5
    assert ds.DEFAULT_DESIGNS >= 200
