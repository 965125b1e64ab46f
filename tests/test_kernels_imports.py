"""Lean imports: the statics path loads neither the dynamics nor scipy.integrate."""

from __future__ import annotations

import subprocess
import sys

import vp_model
import vp_model.backend


def _modules(code: str) -> set:
    out = subprocess.run(
        [sys.executable, "-c", code + "\nimport sys; print(' '.join(sys.modules))"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    return set(out.split())


def test_vp_model_is_a_lazy_face_with_the_same_names():
    assert set(vp_model.__all__) <= set(dir(vp_model))
    for name in vp_model.__all__:
        assert getattr(vp_model, name) is not None


def test_statics_does_not_import_dynamics_or_scipy_integrate():
    mods = _modules("import vp_model.statics.solve, vp_model")
    assert "scipy.integrate" not in mods and "vp_model.dynamics.system" not in mods and "numba" not in mods


def test_static_kernel_imports_its_stages_only():
    """The compiled statics load the static and spatial stages, not the dynamics' (bias
    accelerations, the spatial right-hand side, VPDynamics) nor scipy.integrate."""
    import pytest

    if not vp_model.backend.numba_importable()[0]:
        pytest.skip("numba unavailable")
    mods = _modules("import vp_model.kernels.static")
    assert {
        "vp_model.kernels.static_newton",
        "vp_model.kernels.static_spatial",
        "vp_model.kernels.chain_spatial",
        "vp_model.kernels.contact_spatial",
        "vp_model.kernels.linalg",
        "vp_model.kernels.friction",
    } <= mods
    for m in (
        "vp_model.kernels.bias_spatial",
        "vp_model.kernels.spatial",
        "vp_model.dynamics.system",
        "scipy.integrate",
    ):
        assert m not in mods, m


def test_cli_flag_defaults_from_source_equal_the_dataclasses():
    from dataclasses import fields

    from fea_reference.beam import BeamOptions
    from fea_reference.rods.options import HOLE_MODELS, METHODS, RodsOptions

    from validation.registry import source_defaults

    for mod, cls in (("fea_reference.beam", BeamOptions), ("fea_reference.rods.options", RodsOptions)):
        d = source_defaults(mod, cls.__name__)
        for f in fields(cls):  # the declared defaults (before __post_init__)
            assert getattr(d, f.name) == f.default, f.name
    d = source_defaults("fea_reference.rods.options", "RodsOptions")
    assert d.HOLE_MODELS == HOLE_MODELS and d.METHODS == METHODS
