"""The VP model's options: one frozen dataclass for statics, modes and dynamics.

Every model of the suite takes ``solve_static(design, load, options)`` and
``solve_modes(design, load, n_modes, options)`` with its own options dataclass
(:class:`VPOptions` here).  The VP entry points also accept the fields as keywords
(``solve_static(design, load, friction=Friction(mu=0.2))``), which override ``options``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from . import backend as _backend
from .contact import Friction
from .lumping import Lumping
from .results import InputError

__all__ = ["VPOptions", "CONTACT_METHODS", "CONTACT_MODELS", "HOLE_MODELS"]

#: Contact solvers: closed-form least squares, or the paper's lsqnonlin route.
CONTACT_METHODS = ("direct", "iterative")
#: Contact models: the paper's rod equilibrium (Eqs. (32)-(34), least squares with Tikhonov
#: ``Friction.contact_regularization``), or the coupled model (every rod elastic with its own
#: arc curvatures and sliding span lengths, contact forces = Lagrange multipliers of the hole
#: compatibility: :mod:`vp_model.coupled`).
CONTACT_MODELS = ("paper", "coupled")
#: Hole models of the coupled contact: rod along the disk normal in every hole, or slope free.
HOLE_MODELS = ("tied", "free")


@dataclass(frozen=True)
class VPOptions:
    """How the VP model is discretised and solved (SI units).

    Model
        ``subsegments``: circular arcs per disk spacing (1 = the paper; 2 n coordinates per
        spacing).  ``lumping``: mass and inertia lumping (:class:`vp_model.lumping.Lumping`).
        ``friction``: friction coefficient and contact/friction iteration rule
        (:class:`vp_model.contact.Friction`; mu (-), d_sat (m/s)).  ``planar``: solve only the
        in-plane unknowns beta; ``None`` decides from the load (statics and dynamics, see
        :func:`vp_model.model.is_planar`); the modes read ``None`` as ``False`` (both bending
        planes, so out-of-plane modes are found).
    Statics (:func:`vp_model.statics.solve.solve_static`)
        ``contact_method``: ``"direct"`` (closed-form least squares) or ``"iterative"`` (the
        paper's lsqnonlin route; the Newton Jacobian always uses the direct solver).
        ``contact``: ``"paper"`` (default: Eqs. (32)-(34) with the contact least squares) or
        ``"coupled"`` (:mod:`vp_model.coupled`: rod elasticity inside the rod equilibrium,
        contact forces as Lagrange multipliers).  ``holes`` (coupled only): ``"tied"`` (rod along
        the disk normal in every hole, the paper's kinematic assumption) or ``"free"``.
        ``rod_subsegments`` (coupled only): arcs per disk spacing of every rod, >= 2 (``None``:
        2 x ``subsegments``; one arc per spacing over-determines a free rod and leaves the tied
        multipliers non-unique).
        ``tol``: Newton residual tolerance as an equivalent curvature (1/m).
        ``max_iterations``: Newton iterations per attempt.  ``two_step``: first solve without
        contact forces, then with them (Sec. 6.1).  ``continuation``: if Newton fails, ramp the
        tensions from zero with adaptive increments.  ``raise_on_failure``: raise
        :class:`vp_model.results.ConvergenceError` instead of returning ``converged=False``.
    Execution
        ``backend``: ``"auto"`` (default), ``"numba"`` (the compiled kernels) or ``"numpy"``
        (the reference path); the one rule is :func:`vp_model.backend.decide`, and every
        result records what ran (``result.backend``).
    """

    subsegments: int = 1
    lumping: Lumping = Lumping()
    friction: Friction = Friction()
    planar: bool | None = None
    contact_method: str = "direct"
    tol: float = 1e-9
    max_iterations: int = 50
    two_step: bool = True
    continuation: bool = True
    raise_on_failure: bool = False
    contact: str = "paper"
    holes: str = "tied"
    rod_subsegments: int | None = None
    backend: str = "auto"

    def __post_init__(self) -> None:
        # None means the default, as the keyword interface always allowed
        if self.lumping is None:
            object.__setattr__(self, "lumping", Lumping())
        if self.friction is None:
            object.__setattr__(self, "friction", Friction())
        if not isinstance(self.lumping, Lumping):
            raise ValueError(f"VPOptions.lumping must be a Lumping, got {type(self.lumping).__name__}")
        if not isinstance(self.friction, Friction):
            raise ValueError(f"VPOptions.friction must be a Friction, got {type(self.friction).__name__}")
        s = self.subsegments
        if not isinstance(s, (int, np.integer)) or isinstance(s, bool) or s < 1:
            raise ValueError(f"subsegments must be an integer >= 1, got {s!r}")
        if self.contact_method not in CONTACT_METHODS:
            raise ValueError(f"contact_method must be 'direct' or 'iterative', got {self.contact_method!r}")
        if not (self.tol > 0):
            raise ValueError(f"tol must be > 0 (1/m), got {self.tol!r}")
        m = self.max_iterations
        if not isinstance(m, (int, np.integer)) or isinstance(m, bool) or m < 0:
            raise ValueError(f"max_iterations must be an integer >= 0, got {m!r}")
        if self.planar is not None:
            object.__setattr__(self, "planar", bool(self.planar))
        if self.contact not in CONTACT_MODELS:
            raise InputError(f"VPOptions.contact must be one of {', '.join(CONTACT_MODELS)}, got {self.contact!r}",
                             field="contact")
        if self.holes not in HOLE_MODELS:
            raise InputError(f"VPOptions.holes must be one of {', '.join(HOLE_MODELS)}, got {self.holes!r}",
                             field="holes")
        if self.contact == "paper" and self.holes != "tied":
            raise InputError("VPOptions.holes='free' needs contact='coupled': the paper's contact model "
                             "(Eqs. (32)-(34)) has the rods along the disk normals (tied holes) only",
                             field="holes")
        _backend.check(self.backend)
        rs = self.rod_subsegments
        if rs is not None and (not isinstance(rs, (int, np.integer)) or isinstance(rs, bool) or rs < 2):
            raise InputError(f"VPOptions.rod_subsegments must be None or an integer >= 2 (arcs per disk spacing "
                             f"of every rod), got {rs!r}", field="rod_subsegments")

    @classmethod
    def resolve(cls, options: "VPOptions | None" = None, **overrides) -> "VPOptions":
        """``options`` (default: the defaults) with ``overrides`` (field names) applied."""
        if options is not None and not isinstance(options, cls):
            raise TypeError(f"options must be a VPOptions, got {type(options).__name__}")
        names = {f.name for f in dataclasses.fields(cls)}
        bad = sorted(set(overrides) - names)
        if bad:
            raise TypeError(f"unexpected keyword argument(s) {', '.join(map(repr, bad))}; "
                            f"VPOptions fields: {', '.join(sorted(names))}")
        if options is None:
            return cls(**overrides)
        return dataclasses.replace(options, **overrides) if overrides else options

    def modes_planar(self) -> bool:
        """``planar`` as the modes read it (None -> False: both bending planes)."""
        return bool(self.planar)
