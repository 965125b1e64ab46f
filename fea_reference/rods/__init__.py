"""Geometrically exact multi-backbone Kirchhoff-rod reference for rod-actuated statics.

    from fea_reference.rods import RodsOptions, solve_static
    result = solve_static(prototype(), LoadCase(tensions_n={"1-1": 30.0}), RodsOptions(holes="tied"))

Model.  Every backbone (the core and each actuation rod) is its own inextensible, unshearable
Kirchhoff rod (bending E I, torsion G J), coupled only through the rigid disks, which are
fixed to the core at their stations and carry their weight; the wires' self-weight is
distributed along every backbone.  The core is clamped at the base along z0.  A rod passes a
hole of every intermediate disk: a point constraint in the disk's plane at the hole point
(disk centre + R r_h, moving and rotating with the disk); ``holes="free"`` leaves the rod's
slope through the thin disk free, ``holes="tied"`` holds it along the disk normal (the VP's
kinematic assumption).  A rod is clamped to its end disk.  At the base it passes a
slope-holding guide in the plate behind which an actuator pulls with T (T = 0: the rod
slides freely); the rod length pulled in behind the plate keeps its weight at the hole
position (it leaves the robot).  Sliding through the holes is frictionless by default;
``mu > 0`` adds Coulomb friction (:mod:`.friction`: mu |f_n| against the sliding direction of
Eq. (46), a tanh-regularised stick where a rod barely slides).

What T means (``tension_at``).  ``"actuator"`` (default): T is the actuator force behind
the guide; the axial force in the rod just in front of the plate is then
N0 = T - m0^2 / (2 E I) (m0 the rod's bending moment at the guide: the sliding-sleeve
configurational force).  ``"plate"``: T is N0 itself.  Both are in
``details["base_reactions"]`` (``rod_actuator_force_n``, ``rod_axial_force_at_plate_n``).

Methods (``RodsOptions.method``):

* ``"shooting"`` (default): multiple shooting (:mod:`.unknowns`), one start state per span
  and backbone, the Kirchhoff ODEs integrated by fixed-step RK4 (planar path, x-z plane,
  mirror rods merged, :mod:`.shooting_planar`) or the Lie-group RKMK4 (spatial path, with
  torsion, :mod:`.shooting_spatial`); the disk and hole jump conditions carry the contact
  forces, the tied-hole configurational force (m+^2 - m-^2) / (2 E I) and the friction;
  damped Newton with a coloured complex-step Jacobian and SuperLU (:mod:`.newton`), load
  continuation (:mod:`.solve`).  Measured order 4 in the step (2-16 steps per spacing); the
  default 8 steps is within 2.4e-4 mm of the converged tip on the 30 N cases.
  ``RodsOptions.fast`` (default True): the spans integrated by
  compiled kernels with their tangents (:mod:`.flow_kernels`, :mod:`.spatial_kernel`) and the
  coloured lanes run through the linearised span flows into a sparse Jacobian
  (:mod:`.flow_jacobian`, the lanes' inputs compiled by :mod:`.lane_inputs`): the same
  iterates as ``fast=False`` (the previous path) to round-off.
  :func:`.sweep.solve_tension_sweep` warm-starts Newton along a tension sweep.  Spatial
  solves start better (``RodsOptions.planar_start``): an in-plane load from the planar
  solution (:mod:`.planar_start`), a load exactly planar in another mirror plane of the rod
  layout from that turned planar solution (:mod:`.rotated_start`), any other from the
  constant-curvature arcs of the pulled rods (:mod:`.arc_start`), the last two with chord
  steps on the last LU factors (:func:`.newton.newton` ``reuse``); the planar path and the
  planar solves start from the planar arcs with chord steps too: the same equilibrium to
  round-off, fewer Jacobians.
* ``"ivp"``: the same shooting equations with every span by scipy's adaptive DOP853 (rtol
  1e-13; planar in the tangent angle, spatial on the rotation-matrix form without the
  Lie-group structure), chord iterations from the fixed-step solution: a check of the
  integrators, not of the equations.
* ``"energy"`` (planar): the independent discretised-energy / KKT method
  (:mod:`.energy_planar`): node positions and tangent angles on N elements per span, the
  span lengths of the rods as unknowns (sliding), trapezoidal inextensibility constraints,
  total potential = bending + gravity (disks, wires, the weight pulled in behind the plate)
  - actuator work T x pull-in, hole / tie / clamp equality constraints whose Lagrange
  multipliers are the contact forces and reactions, Newton on the sparse KKT system with
  element complex-step tangents.  No Kirchhoff ODE or jump condition is used: the
  configurational forces and the friction drops come out of the stationarity in the span
  lengths.  Measured order 2.00 in the element length; Richardson of 32 and 64 elements
  agrees with the shooting (16 steps) to 1e-6 mm on the 30 N cases, with and without
  friction to 2e-5 mm.

Results: :class:`vp_model.results.StaticResult` with ``curvatures_per_m`` (per span, from the
relative rotation of consecutive disk frames), ``contact_forces_n`` (force of each disk on
each rod, base frame, rows disk 1..end disk), and ``details``: ``holes``, ``tension_at``,
``mu``, ``method``, ``path``, ``rod_pull_in_m``, ``base_reactions``, global force and moment
balance, ``disk_rotations`` (n_disks, 3, 3: columns disk x, y, normal), ``backbones_m``
({"core": (n, 3), rod name: (n, 3) from the base plate to its end disk}, base frame, m),
``rod_axial_force_at_holes`` (shooting), ``friction`` (per hole displacement and force),
energies, span lengths, ``attempts`` (continuation report).

Assumptions: thin disks (the hole constraint acts in the disk mid-plane), point contact, no
rod-rod or rod-core contact, rods and core of uniform section and naturally straight, rods
carry no torsion (zero at the guide and conserved), the actuator does not spin the rod.

Modules: :mod:`.options` (RodsOptions), :mod:`.layout` (arrays from the design),
:mod:`.unknowns`, :mod:`.shooting_planar`, :mod:`.shooting_spatial`, :mod:`.energy_planar`,
:mod:`.friction`, :mod:`.newton`, :mod:`.solve`, :mod:`.result`, :mod:`.api`,
:mod:`.flow_jacobian`, :mod:`.flow_kernels`, :mod:`.spatial_kernel`, :mod:`.lane_inputs`,
:mod:`.planar_start`, :mod:`.rotated_start`, :mod:`.arc_start`, :mod:`.sweep`.
"""

from .api import solve_static
from .dynamics_api import solve_modes
from .options import HOLE_MODELS, METHODS, ROD_CONTROLS, TENSION_READINGS, RodsOptions
from .simulate import START_RULES, simulate

__all__ = [
    "HOLE_MODELS",
    "METHODS",
    "ROD_CONTROLS",
    "START_RULES",
    "TENSION_READINGS",
    "RodsOptions",
    "simulate",
    "solve_modes",
    "solve_static",
]
