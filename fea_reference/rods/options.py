"""Options of the multi-backbone Kirchhoff-rod reference (:class:`RodsOptions`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from vp_model.results import InputError

__all__ = ["HOLE_MODELS", "METHODS", "ROD_CONTROLS", "TENSION_READINGS", "RodsOptions"]

#: Hole models: "free" (rod slope free through the thin disk) or "tied" (rod held along
#: the disk normal in every hole, the VP's kinematic assumption).
HOLE_MODELS = ("free", "tied")
#: What the tension T of a load case means: the actuator force behind the base guide, or
#: the axial force in the rod just in front of the base plate.
TENSION_READINGS = ("actuator", "plate")
#: "shooting": primary method (multiple shooting, fixed-step RK4 planar / RKMK4 spatial);
#: "ivp": the same shooting equations with every span integrated by scipy's adaptive DOP853
#: at rtol 1e-13 (planar: theta form; spatial: rotation-matrix form, re-orthonormalised);
#: "energy": the independent discretised-energy / KKT formulation (planar cases).
METHODS = ("shooting", "ivp", "energy")
#: How the actuator holds a rod in the dynamics and modes: "force" (T a dead load, the rod
#: slides freely at constant T) or "displacement" (the rod's length in front of the base
#: plate held at its equilibrium value: a position-controlled actuator).
ROD_CONTROLS = ("force", "displacement")


def _bad(field: str, allowed: str, value) -> InputError:
    return InputError(f"RodsOptions.{field} must be {allowed}, got {value!r}", field=field)


def _is_int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


@dataclass(frozen=True)
class RodsOptions:
    """Modelling and solver choices of the rods reference model (SI units).

    Attributes
    ----------
    holes
        ``"free"`` (default) or ``"tied"``, see :data:`HOLE_MODELS`.
    tension_at
        ``"actuator"`` (default): T is the actuator force behind the slope-holding base
        guide; the axial force just in front of the plate is then T - m0^2 / (2 E I)
        (m0 the rod's bending moment at the guide, the sliding-sleeve configurational
        force).  ``"plate"``: T is the axial force just in front of the plate.
    mu
        Coulomb friction coefficient at the holes (-), >= 0 (default 0: frictionless).  At
        every hole the friction force on the rod, mu |f_n| (f_n the normal contact force),
        opposes the rod's sliding there (Eq. (46)'s displacement d_c, sign taken from the
        frictionless solution), so the axial force drops by mu |f_n| across the hole for a
        rod drawn toward the base (see :mod:`fea_reference.rods.friction`).
    friction_regularization_m
        Length eps (m, > 0) of the friction law's tanh(d_c / eps): exact Coulomb sliding
        where a rod slides by |d_c| >> eps, a stiff regularised stick where it barely
        slides (exact sticking is statically indeterminate for inextensible rods).
    method
        ``"shooting"`` (primary), ``"ivp"`` (the shooting equations by an adaptive
        integrator) or ``"energy"`` (the independent discrete-energy / KKT method, planar
        cases), see :data:`METHODS`.
    steps_per_spacing
        Shooting: RK4 (planar) / RKMK4 (spatial) steps per span between two disks (>= 1).
        The default 8 converges the tips to well below 0.01 mm (4th order).
    elements_per_spacing
        Energy method: elements per span of every backbone (>= 2).  Second order: the
        default 32 is within 4e-4 mm of the converged tip on the 30 N cases.
    planar
        Solve the in-plane (x-z) problem only; ``None`` decides from the load (planar when
        tensioned rods and gravity lie in the x-z plane and the rod layout is mirror
        symmetric about it).  ``True`` on a non-planar case raises ValueError.
    tol
        Newton tolerance on the residual, as an equivalent length (m): position mismatch
        (m), angle mismatch times the disk spacing, force / moment residuals converted by
        the core stiffness (see ``details['residual_unit']``).
    max_iterations
        Newton iterations per continuation step (>= 1).
    continuation_steps
        Tension ramps tried in turn when Newton fails from the previous start, e.g.
        (1, 4, 16): first the full load at once, then 4 equal steps, then 16.
    raise_on_failure
        Raise :class:`vp_model.results.ConvergenceError` instead of returning
        ``converged=False``.
    dyn_elements_per_spacing
        Modes and dynamics (:mod:`fea_reference.rods.director`): elements per disk spacing
        of every backbone (>= 1).  Second order; the default 4 puts f1 within about 0.1 %
        of the converged value on the paper's robot (see the convergence test).
    rod_control
        Modes and dynamics: ``"force"`` (default; T a dead load of the actuator) or
        ``"displacement"`` (each rod's length in front of the plate held), see
        :data:`ROD_CONTROLS`.
    rayleigh_alpha_per_s, rayleigh_beta_s
        Dynamics: Rayleigh damping C = alpha M + beta K, with M and K the mass and stiffness
        about the start state (1/s and s, >= 0; default 0: undamped).
    fast
        Shooting statics: ``True`` (default) integrates the spans by the compiled kernels of
        :mod:`fea_reference.rods.flow_kernels` (numba; the numpy twins where the suite's
        backend is numpy) and forms the Newton Jacobian from the span-flow Jacobians
        (:mod:`fea_reference.rods.flow_jacobian`, sparse); ``False`` is the previous path
        (complex steps through the numpy integrator, one lane per column colour).  Both give
        the same iterates to round-off.
    actuator_mass_kg
        Dynamics: a mass (kg, >= 0) moving axially with each rod behind the base (the
        actuator's moving part); the rod length pulled in behind the plate moves too.
    planar_start
        Shooting statics, fast path, spatial solve of an in-plane load (``planar=False`` on a
        planar case): ``True`` (default) starts the spatial Newton from the planar path's
        solution mapped to the spatial unknowns (:mod:`fea_reference.rods.planar_start`; the
        same equilibrium to round-off, ``iterations`` counts both solves); a spatial load whose
        pulled rods and gravity lie in one mirror plane of the rod layout (rod 1-2 alone
        without gravity) from the planar solution of the case turned into that plane
        (:mod:`fea_reference.rods.rotated_start`); any other spatial load from the pulled rods'
        constant-curvature arcs (:mod:`fea_reference.rods.arc_start`, which also starts the
        turned planar solve, the planar solve of an in-plane spatial load and the planar path
        itself, a sweep's warm start excepted).  From these starts Newton takes chord steps on its last LU factors
        while they contract the residual (counted in ``iterations``).  ``False`` from the
        straight guess with plain Newton, as before.
    """

    holes: str = "free"
    tension_at: str = "actuator"
    mu: float = 0.0
    friction_regularization_m: float = 1e-8
    method: str = "shooting"
    steps_per_spacing: int = 8
    elements_per_spacing: int = 32
    planar: bool | None = None
    tol: float = 1e-11
    max_iterations: int = 30
    continuation_steps: tuple[int, ...] = (1, 4, 16)
    raise_on_failure: bool = False
    dyn_elements_per_spacing: int = 4
    rod_control: str = "force"
    rayleigh_alpha_per_s: float = 0.0
    rayleigh_beta_s: float = 0.0
    actuator_mass_kg: float = 0.0
    fast: bool = True
    planar_start: bool = True

    def __post_init__(self) -> None:
        if self.holes not in HOLE_MODELS:
            raise _bad("holes", f"one of {', '.join(HOLE_MODELS)}", self.holes)
        if self.tension_at not in TENSION_READINGS:
            raise _bad("tension_at", f"one of {', '.join(TENSION_READINGS)}", self.tension_at)
        if not (
            isinstance(self.mu, (int, float))
            and not isinstance(self.mu, bool)
            and math.isfinite(self.mu)
            and self.mu >= 0
        ):
            raise _bad("mu", "a finite number >= 0", self.mu)
        fr = self.friction_regularization_m
        if not (isinstance(fr, (int, float)) and math.isfinite(fr) and fr > 0):
            raise _bad("friction_regularization_m", "a finite number > 0 (m)", fr)
        if self.method not in METHODS:
            raise _bad("method", f"one of {', '.join(METHODS)}", self.method)
        for name in ("steps_per_spacing", "max_iterations"):
            v = getattr(self, name)
            if not _is_int(v) or v < 1:
                raise _bad(name, "an integer >= 1", v)
        if not _is_int(self.elements_per_spacing) or self.elements_per_spacing < 2:
            raise _bad("elements_per_spacing", "an integer >= 2", self.elements_per_spacing)
        if self.fast not in (True, False):
            raise _bad("fast", "True or False", self.fast)
        if not isinstance(self.planar_start, bool):
            raise _bad("planar_start", "True or False", self.planar_start)
        if self.planar not in (None, True, False):
            raise _bad("planar", "None, True or False", self.planar)
        if not (isinstance(self.tol, (int, float)) and math.isfinite(self.tol) and self.tol > 0):
            raise _bad("tol", "a finite number > 0 (m)", self.tol)
        steps = tuple(self.continuation_steps)
        if not steps or any(not _is_int(s) or s < 1 for s in steps):
            raise _bad("continuation_steps", "a non-empty tuple of integers >= 1", self.continuation_steps)
        object.__setattr__(self, "continuation_steps", steps)
        if not _is_int(self.dyn_elements_per_spacing) or not 1 <= self.dyn_elements_per_spacing <= 64:
            raise _bad("dyn_elements_per_spacing", "an integer in 1..64", self.dyn_elements_per_spacing)
        if self.rod_control not in ROD_CONTROLS:
            raise _bad("rod_control", f"one of {', '.join(ROD_CONTROLS)}", self.rod_control)
        for name, unit in (("rayleigh_alpha_per_s", "1/s"), ("rayleigh_beta_s", "s"), ("actuator_mass_kg", "kg")):
            x = getattr(self, name)
            if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x) or x < 0:
                raise _bad(name, f"a finite number >= 0 ({unit})", x)
