"""The virtual-power (Kane's method) model of multisegment rod-driven continuum robots.

Rone & Ben-Tzvi, "Mechanics Modeling of Multisegment Rod-Driven Continuum Robots",
ASME J. Mechanisms Robotics 6(4), 2014.  Equation numbers in docstrings are the paper's.

Public API (numpy/scipy only; nothing heavy is imported here)::

    from vp_model import prototype, LoadCase, Friction, Lumping, solve_static
    result = solve_static(prototype(), LoadCase(tensions_n={"1-1": 10.0}), friction=Friction(mu=0.3))
"""

from .contact import Friction
from .design import (Disk, Material, RobotDesign, Segment, Wire, bare_wire, disk_rigid_bodies, load_design,
                     prototype, save_design)
from .loadcase import LoadCase
from .lumping import Lumping, build_frames
from .model import VPModel
from .results import ConvergenceError, ModalResult, StaticResult
from .statics import solve_static

__all__ = [
    "Disk", "Material", "RobotDesign", "Segment", "Wire", "bare_wire", "disk_rigid_bodies", "load_design",
    "prototype", "save_design", "LoadCase", "Friction", "Lumping", "build_frames", "VPModel",
    "ConvergenceError", "ModalResult", "StaticResult", "solve_static",
]
