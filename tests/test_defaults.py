"""One set of defaults and one load path.

Every entry point (``vpfea static|modes|dynamic``, ``VPOptions()``, the registry, an empty
options file, ``simulate``'s signature, the rods reference) has the same defaults, field by
field; the CLI and the Python API give the same static answer; a load's rod names are checked
once on the way from the command line to the residuals.
"""

from __future__ import annotations

import dataclasses
import inspect
import json

import numpy as np
import pytest

from vp_model import Friction, LoadCase, Lumping, VPOptions, prototype, simulate, solve_static
from vp_model.loadcase import BoundLoad

from validation.cli import _vp, build_parser, main
from validation.registry import get_model, model_names

#: the decided default set (README "Defaults")
DECIDED = {
    "contact": "coupled",
    "holes": "free",
    "subsegments": 1,
    "backend": "auto",
    "tol": 1e-9,
    "max_iterations": 50,
    "contact_method": "direct",
    "planar": None,
    "rod_subsegments": None,
}
DECIDED_RUN = {"method": "newmark", "rho_inf": 1.0, "period_tol": 1e-3, "rtol": 1e-3, "t_end_s": 2.56, "dt_out": 1e-3}


def fields_of(opts) -> dict:
    """Every field, ``friction`` and ``lumping`` as dicts of their fields."""
    out = {}
    for f in dataclasses.fields(opts):
        v = getattr(opts, f.name)
        out[f.name] = dataclasses.asdict(v) if dataclasses.is_dataclass(v) else v
    return out


def parsed_options(*argv):
    args = build_parser(list(argv)).parse_args(list(argv))
    return _vp.options_from_args(args)


def entry_points(tmp_path) -> dict:
    empty = tmp_path / "empty.toml"
    empty.write_text("")
    table = tmp_path / "table.toml"
    table.write_text("[vp]\n")
    written = tmp_path / "written.toml"
    VPOptions().to_toml(written)
    return {
        "VPOptions()": VPOptions(),
        "vpfea static": parsed_options("static"),
        "vpfea modes": parsed_options("modes"),
        "vpfea dynamic": parsed_options("dynamic"),
        "registry make_options()": get_model("vp").make_options(),
        "VPOptions.from_toml(empty file)": VPOptions.from_toml(empty),
        "VPOptions.from_toml([vp] only)": VPOptions.from_toml(table),
        "vpfea static --options empty.toml": parsed_options("static", "--options", str(empty)),
        "VPOptions.from_toml(VPOptions().to_toml())": VPOptions.from_toml(written),
    }


def test_every_entry_point_has_the_same_defaults_field_by_field(tmp_path):
    ref = fields_of(VPOptions())
    for name, opts in entry_points(tmp_path).items():
        got = fields_of(opts)
        for field, value in ref.items():
            assert got[field] == value, f"{name}: {field} = {got[field]!r}, VPOptions() has {value!r}"
    for field, value in DECIDED.items():
        assert ref[field] == value, field
    assert ref["friction"] == dataclasses.asdict(Friction()) and ref["friction"]["mu"] == 0.0
    assert ref["lumping"] == dataclasses.asdict(Lumping())


def test_friction_defaults_agree_with_the_rods_reference_and_the_paper_estimate_keeps_its_name():
    from fea_reference.rods import RodsOptions

    from validation.cases import PAPER_MU_ESTIMATE

    rods_cli = (
        get_model("rods")
        .cli_adapter()
        .options_from_args(build_parser(["static"]).parse_args(["static", "--model", "rods"]))
    )
    assert VPOptions().friction.mu == RodsOptions().mu == rods_cli.mu == parsed_options("static").friction.mu == 0.0
    assert PAPER_MU_ESTIMATE == 0.22  # available by name, used only when asked for


def test_integrator_defaults_are_simulate_s_signature():
    from validation.cli import dynamic

    sig = {k: v.default for k, v in inspect.signature(simulate).parameters.items()}
    for k, v in DECIDED_RUN.items():
        assert sig[k] == v, k
    assert sig["atol"] is None  # rtol x 1e-3, as ode45
    args = build_parser(["dynamic"]).parse_args(["dynamic"])
    assert args.t_end == sig["t_end_s"] and args.dt_out == sig["dt_out"]
    for k in ("method", "rho_inf", "period_tol", "rtol", "atol"):  # None: simulate's own default
        assert getattr(args, k) is None and dynamic._run_defaults()[k] == sig[k]


def test_dynamic_resolves_its_model_through_the_registry():
    p = build_parser(["dynamic"])
    sub = p._subparsers._group_actions[0].choices["dynamic"]
    model = sub._option_string_actions["--model"]
    assert list(model.choices) == model_names("dynamics") == ["vp", "rods"] and model.default == "vp"
    for flag in ("--backend", "--options", "--contact-solver", "--contact-model"):
        assert flag in sub._option_string_actions


def test_cli_defaults_block_gives_value_and_reason(cli_json):
    _, s = cli_json("static")
    _, d = cli_json("dynamic", "--t-end", "0.02")
    for payload in (s, d):
        block = payload["defaults"]
        for key, value in (
            ("contact_model", "coupled"),
            ("holes", "free"),
            ("mu", 0.0),
            ("subsegments", 1),
            ("backend", "auto"),
        ):
            assert block[key]["value"] == value and block[key]["reason"] and block[key]["flag"].startswith("--")
    assert d["defaults"]["method"]["value"] == "newmark" and d["method"] == "newmark"
    assert d["defaults"]["rho_inf"]["value"] == 1.0 and d["defaults"]["period_tol"]["value"] == 1e-3
    assert d["contact"] == "coupled" and d["friction"]["mu"] == 0.0


@pytest.mark.parametrize("tensions", [{}, {"1-1": 10.0}])
def test_cli_static_equals_python(cli_json, tensions):
    argv = [f"--tension={k}={v:g}" for k, v in tensions.items()]
    _, d = cli_json("static", *argv)
    r = solve_static(prototype(), LoadCase(tensions_n=tensions))
    assert d["converged"] and r.converged
    assert np.max(np.abs(np.array(d["tip_position_m"]) - r.tip_position_m)) <= 1e-12


def test_deprecated_contact_flag_works_and_says_what_to_use(capsys):
    argv = ["static", "--contact", "iterative", "--contact-model", "paper"]
    args = build_parser(argv).parse_args(argv)
    err = capsys.readouterr().err
    assert err.strip().splitlines() == ["vpfea static: warning: --contact is deprecated: use --contact-solver"]
    assert _vp.options_from_args(args).contact_method == "iterative"
    new = ["static", "--contact-solver", "iterative", "--contact-model", "paper"]
    assert _vp.options_from_args(build_parser(new).parse_args(new)).contact_method == "iterative"
    assert capsys.readouterr().err == ""


def test_options_file_then_flags(tmp_path, capsys):
    f = tmp_path / "o.toml"
    f.write_text('[vp]\ncontact = "paper"\nsubsegments = 2\n[vp.friction]\nmu = 0.22\n')
    o = parsed_options("static", "--options", str(f))
    assert (o.contact, o.holes, o.subsegments, o.friction.mu) == ("paper", "tied", 2, 0.22)
    o = parsed_options("static", "--options", str(f), "--mu", "0.1", "--backend", "numpy")
    assert o.friction.mu == 0.1 and o.backend == "numpy" and o.contact == "paper"
    argv = ["static", "--options", str(f)]
    block = _vp.defaults_used(build_parser(argv).parse_args(argv))
    assert "contact_model" not in block and "mu" not in block and "subsegments" not in block
    assert block["contact_regularization"]["value"] == 1e-3
    bad = tmp_path / "bad.toml"
    bad.write_text("[vp]\ncontacts = 'paper'\n")
    with pytest.raises(SystemExit) as exc:
        main(["static", "--options", str(bad)])
    assert exc.value.code == 2 and "no field 'contacts'" in capsys.readouterr().err


def test_a_rod_name_is_checked_once_from_the_command_line_to_the_residuals(monkeypatch, capsys):
    from vp_model import loadcase

    calls = []
    real = loadcase._check_rods
    monkeypatch.setattr(loadcase, "_check_rods", lambda d, names: calls.append(tuple(names)) or real(d, names))
    for argv in (
        ["static", "--tension", "1-1=10"],
        ["static", "--tension", "1-1=10", "--contact-model", "paper"],
        ["modes", "--tension", "1-1=10", "--n-modes", "2"],
        ["dynamic", "--case", "rod11-10N", "--t-end", "0.01", "--contact-model", "paper"],
    ):
        calls.clear()
        assert main(argv + ["--json"]) == 0
        json.loads(capsys.readouterr().out)
        assert len(calls) == 1, (argv, calls)
    # the Python API binds at its entry point, once, and takes a bound load as it is
    d = prototype()
    calls.clear()
    solve_static(d, LoadCase(tensions_n={"1-1": 10.0}), contact="paper", backend="numpy")
    assert len(calls) == 1
    bound = LoadCase(tensions_n={"1-1": 10.0}).bind(d)
    assert isinstance(bound, BoundLoad) and bound.bind(d) is bound and list(bound.tensions) == [10, 0, 0, 0, 0, 0]
    calls.clear()
    solve_static(d, bound, contact="paper", backend="numpy")
    simulate(d, bound, 0.01, contact="paper", start="equilibrium", energy=False)
    assert calls == []


def test_unknown_rod_is_refused_once_naming_the_flag(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["static", "--tension", "9-9=1"])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and "--tension" in err and "unknown rod '9-9'" in err
