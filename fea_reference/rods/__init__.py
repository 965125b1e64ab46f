"""Geometrically exact multi-backbone Kirchhoff-rod reference for rod-actuated statics.

Every backbone (the core and each actuation rod) is its own inextensible, unshearable
Kirchhoff rod (bending E I, torsion G J), coupled only through the rigid disks: rods slide
frictionless through the disk holes (``holes="free"``: slope free; ``"tied"``: slope held
along the disk normal, the VP's kinematic assumption), are clamped to their end disk, and
pass a slope-holding guide in the base plate behind which the actuator pulls with T.

    from fea_reference.rods import RodsOptions, solve_static
    result = solve_static(prototype(), LoadCase(tensions_n={"1-1": 30.0}), RodsOptions(holes="tied"))

Modules: :mod:`.options` (RodsOptions), :mod:`.layout` (arrays from the design),
:mod:`.unknowns` (multiple-shooting bookkeeping), :mod:`.shooting_planar` (RK4) and
:mod:`.shooting_spatial` (RKMK4), :mod:`.newton` (complex-step Newton, column colouring),
:mod:`.solve` (problem set-up, continuation), :mod:`.result` (StaticResult fields),
:mod:`.api`.
"""

from .api import solve_static
from .options import HOLE_MODELS, METHODS, TENSION_READINGS, RodsOptions

__all__ = ["RodsOptions", "solve_static", "HOLE_MODELS", "TENSION_READINGS", "METHODS"]
