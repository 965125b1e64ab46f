"""The model registry: one contract, one entry per model, read by the CLI, the studies and select."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import pytest

from vp_model import LoadCase, Lumping, StaticResult
from vp_model.results import InputError

from validation.registry import MODELS, ModelSpec, get_model, model_names, register_model

# --- a toy model: a rigid robot that only knows gravity --------------------------------------------


@dataclass(frozen=True)
class RigidOptions:
    """Options of the toy rigid model (for the registry test only)."""

    #: added to every disk's x (m), to see the options reach the model
    offset_m: float = 0.0


def solve_static(design, load=None, options=None):
    """The straight robot: disks at their arc-length stations (m), shifted by ``offset_m``."""
    options = options or RigidOptions()
    z = np.asarray(design.disk_arc_lengths_m, float)
    pos = np.column_stack([np.full_like(z, options.offset_m), np.zeros_like(z), z])
    return StaticResult(model="rigid", converged=True, disk_positions_m=pos, dofs=0, wall_time_s=0.0)


@pytest.fixture
def toy_model():
    spec = register_model(
        ModelSpec("rigid", __name__, "RigidOptions", __name__, {"static", "gravity"}, "a rigid robot (test)")
    )
    yield spec
    del MODELS["rigid"]


def add_args(group) -> None:
    group.add_argument("--offset", type=float, default=0.0, help="rigid: x offset (m)")


def options_from_args(args):
    return RigidOptions(offset_m=args.offset)


def test_a_new_model_is_one_module_and_one_entry(toy_model, prototype, cli_json):
    """Registering the toy model (this module) makes it a --model choice of vpfea static with its
    own flag, and the registry's contract call gives the model's answer."""
    r = toy_model.solve_static(prototype, LoadCase(), offset_m=0.002)
    assert r.tip_position_m == pytest.approx([0.002, 0.0, prototype.length_m], abs=1e-15)
    code, d = cli_json("static", "--model", "rigid", "--offset", "0.003")
    assert d["model"] == "rigid" and d["tip_position_m"][0] == pytest.approx(0.003, abs=1e-15)
    assert "rigid" in model_names("static") and "rigid" not in model_names("modes")


def test_capabilities_refuse_what_a_model_cannot_do(toy_model, prototype):
    with pytest.raises(InputError, match="gravity only") as exc:
        toy_model.solve_static(prototype, LoadCase(tensions_n={"1-1": 5.0}))
    assert exc.value.field == "tensions_n" and "1-1" in str(exc.value)
    with pytest.raises(InputError, match="cannot compute natural modes"):
        toy_model.solve_modes(prototype)
    with pytest.raises(InputError, match="no field nonsense"):
        toy_model.solve_static(prototype, nonsense=1)


def test_every_registered_model_honours_the_contract(prototype):
    """solve_static(design, load, options) for every model with statics: common result shape, the
    sag under gravity along -x.  The beam is the closed-form stepped cantilever (measured 1.4e-12
    relative); the paper's VP sags 6.26 % more (its Table 1 lumping: 4.669 vs 4.394 mm); the solid
    runs on a coarse locking mesh here (its accuracy is test_solid's business), so only its sign
    and shape are checked."""
    from meshes.params import MeshParams

    from conftest import cantilever_sag_m

    opts = {
        "solid": get_model("solid").make_options(
            mesh=MeshParams(element_length_m=0.02, circumferential=6, disk_size_m=8e-3, order=1)
        ),
        "vp": get_model("vp").make_options(contact="paper", lumping=Lumping.paper()),
    }  # the paper's VP (its contact and lumping, Table 1's masses): 4.67 mm
    sags = {}
    opts["pcc"] = get_model("pcc").make_options(vp=opts["vp"])
    for name in model_names("static"):
        # rods: its own tests; pyelastica: a minutes-long relaxation (test_peers); the tendon rungs
        # refuse a rod robot (test_the_tendon_rungs_honour_the_contract)
        if name in ("rigid", "rods", "pyelastica") or name in TENDON_RUNGS:
            continue
        spec = get_model(name)
        r = spec.solve_static(prototype, LoadCase(), opts.get(name))
        assert isinstance(r, StaticResult) and r.converged and r.model == name
        assert r.disk_positions_m.shape == (prototype.n_disks, 3) and r.dofs > 0
        assert np.all(np.diff(-r.disk_positions_m[:, 0]) > 0)  # sag grows toward the tip
        sags[name] = -r.tip_position_m[0]
    assert set(sags) >= {"vp", "beam", "solid"}
    assert sags["beam"] == pytest.approx(cantilever_sag_m(prototype), rel=1e-9)
    assert sags["vp"] / sags["beam"] - 1 == pytest.approx(0.0626, abs=1e-3)
    assert sags["pcc"] == pytest.approx(sags["vp"], rel=1e-12)  # PCC is the VP at one subsegment


#: the ladder's tendon-robot models (they refuse designs with rods)
TENDON_RUNGS = ("cc", "prb", "cosserat-segment", "cosserat-subsegment")


def test_the_tendon_rungs_honour_the_contract():
    """Every tendon rung on the benchmark robot (tendon 1-1 at 2 N, no gravity): the common result
    shape, a bend toward +y in the y-z plane, and a rod robot refused with a clear error."""
    from vp_model.shipped import rao2021

    d = rao2021()
    load = LoadCase(tensions_n={"1-1": 2.0}, gravity_m_s2=0.0)
    tips = {}
    for name in TENDON_RUNGS + ("vp", "pcc"):
        r = get_model(name).solve_static(d, load)
        assert isinstance(r, StaticResult) and r.converged and r.model == name, name
        assert r.disk_positions_m.shape == (d.n_disks, 3) and r.dofs > 0
        assert abs(r.tip_position_m[0]) < 1e-12 and r.tip_position_m[1] > 0.1
        tips[name] = r.tip_position_m
    # the chord models (tendons straight between disks) against the Cosserat reference: the VP at one
    # subsegment (PCC) within 0.1 mm, the one-joint PRB within 2 mm (its error is O(h^2): 1.5 mm here)
    ref = tips["cosserat-subsegment"]
    assert np.linalg.norm(tips["pcc"] - ref) < 1e-4 and np.linalg.norm(tips["prb"] - ref) < 2e-3
    # the arc models (cc, cosserat-segment: tendons along the backbone) agree with each other exactly
    assert np.linalg.norm(tips["cc"] - tips["cosserat-segment"]) < 1e-9
    from vp_model.design import prototype as rod_robot

    for name in TENDON_RUNGS:
        with pytest.raises(InputError):
            get_model(name).solve_static(rod_robot(), LoadCase(gravity_m_s2=0.0))


def test_unknown_model_names_the_choices():
    with pytest.raises(InputError, match="choose one of: vp, beam"):
        get_model("comsol")


def test_flags_of_other_models_are_refused(capsys):
    from validation.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["static", "--model", "beam", "--mu", "0.2"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "--mu does not apply to --model beam" in err and "vp" in err
    with pytest.raises(SystemExit) as exc:
        main(["static", "--model", "vp", "--elements-per-spacing", "8"])
    assert exc.value.code == 2


def test_input_errors_from_the_library_name_the_flag(capsys):
    """A library InputError (field 'element_length_m') reaches the user naming --mesh-size, exit 2."""
    from validation.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["modes", "--model", "vp", "--n-modes", "3", "--subsegments", "1", "--tension", "9-9=1"])
    assert exc.value.code == 2 and "9-9" in capsys.readouterr().err
    from validation.cli import build_parser, flag_for

    parser = build_parser()
    args = parser.parse_args(["modes", "--model", "solid"])
    assert flag_for("element_length_m", parser, args) == "--mesh-size"
    assert flag_for("order", parser, args) == "--order"
    assert flag_for("no_such_field", parser, args) is None


def test_results_are_frozen(prototype):
    r = get_model("vp").solve_static(prototype, LoadCase())
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.converged = False  # type: ignore[misc]
    assert math.isfinite(r.residual)


def test_package_faces_are_lazy():
    """The package faces and the registry import no heavy dependency until a model is used."""
    import subprocess
    import sys

    code = (
        "import sys, vp_model, fea_reference, validation, validation.registry;"
        "print(sorted(m for m in ('skfem', 'gmsh', 'matplotlib', 'pyvista', 'meshio') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
    import fea_reference

    import validation

    assert set(fea_reference.__all__) >= {"BeamOptions", "SolidOptions", "RodsOptions"}
    assert validation.get_model("beam").options == "BeamOptions"
