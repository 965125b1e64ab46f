"""The suite's reference models of the robot.

* :mod:`fea_reference.beam`: linear 3D frame FE (scikit-fem; core and rods as beams tied to
  rigid disks) -- gravity statics and modes;
* :mod:`fea_reference.solid`: linear 3D elasticity FE (scikit-fem on gmsh tetrahedra) --
  gravity statics and modes;
* :mod:`fea_reference.rods`: the exact multi-backbone Kirchhoff-rod model (every backbone
  its own rod, coupled through the disks) -- rod-actuated statics.

Each follows the suite's contract ``solve_static(design, load, options)`` /
``solve_modes(design, load, n_modes, options)``.  The names below are imported on first
use, so ``import fea_reference`` does not load scikit-fem or gmsh.
"""

from __future__ import annotations

import importlib

#: public name -> module that defines it
_FACE = {
    "BeamOptions": "fea_reference.beam",
    "build_beam_model": "fea_reference.beam",
    "SolidOptions": "fea_reference.solid",
    "RodsOptions": "fea_reference.rods",
}

__all__ = sorted(_FACE) + ["beam", "solid", "rods"]


def __getattr__(name: str):
    if name in ("beam", "solid", "rods"):
        return importlib.import_module(f"fea_reference.{name}")
    if name in _FACE:
        return getattr(importlib.import_module(_FACE[name]), name)
    raise AttributeError(f"module 'fea_reference' has no attribute {name!r}")
