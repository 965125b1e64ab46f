"""The VP model's options: one frozen dataclass for statics, modes and dynamics.

Every model of the suite takes ``solve_static(design, load, options)`` and
``solve_modes(design, load, n_modes, options)`` with its own options dataclass
(:class:`VPOptions` here).  The VP entry points also accept the fields as keywords
(``solve_static(design, load, friction=Friction(mu=0.2))``), which override ``options``.

The defaults are defined here, once: the field defaults of :class:`VPOptions` (and of
:class:`~vp_model.contact.Friction`, :class:`~vp_model.lumping.Lumping` inside it) are what
``VPOptions()``, every ``vpfea`` command (``static``, ``modes``, ``dynamic`` read them from here)
and :meth:`VPOptions.from_toml` of an empty file give.  The integrator's defaults are those of
:func:`vp_model.dynamics.simulation.simulate`'s signature.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import backend as _backend
from .contact import Friction
from .lumping import Lumping
from .results import InputError

__all__ = ["VPOptions", "CONTACT_METHODS", "CONTACT_MODELS", "HOLE_MODELS", "TOML_TABLE"]

#: Contact solvers: closed-form least squares, or the paper's lsqnonlin route.
CONTACT_METHODS = ("direct", "iterative")
#: Contact models: the paper's rod equilibrium (Eqs. (32)-(34), least squares with Tikhonov
#: ``Friction.contact_regularization``), or the coupled model (every rod elastic with its own
#: arc curvatures and sliding span lengths, contact forces = Lagrange multipliers of the hole
#: compatibility: :mod:`vp_model.coupled`).
CONTACT_MODELS = ("paper", "coupled")
#: Hole models of the coupled contact: rod along the disk normal in every hole, or slope free.
HOLE_MODELS = ("tied", "free")
#: The table of an options file that holds the VP options (:meth:`VPOptions.from_toml`).
TOML_TABLE = "vp"
#: Sub-tables of the options table: field name -> the dataclass it holds.
_NESTED = {"friction": Friction, "lumping": Lumping}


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
        ``contact_method`` (the contact SOLVER of the paper contact; ``vpfea --contact-solver``):
        ``"direct"`` (closed-form least squares) or ``"iterative"`` (the paper's lsqnonlin route;
        the Newton Jacobian always uses the direct solver).
        ``contact`` (the contact MODEL; ``vpfea --contact-model``): ``"coupled"`` (default:
        :mod:`vp_model.coupled`, rod elasticity inside the rod equilibrium, contact forces as
        Lagrange multipliers; within 1 % of the exact rods reference on the paper's cases and
        converging on every one) or ``"paper"`` (Eqs. (32)-(34) with the regularised contact
        least squares: what reproduces the paper's numbers).  ``holes`` (coupled only):
        ``"free"`` (the coupled contact's default: a 1.04 mm rod in a 1.75 mm by 2 mm hole can
        tilt) or ``"tied"`` (rod along the disk normal in every hole, the paper's kinematic
        assumption); ``None`` (the field default) is the contact's own: ``"free"`` for the
        coupled contact, ``"tied"`` for the paper contact (tied by construction).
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
    contact: str = "coupled"
    holes: str | None = None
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
            raise InputError(
                f"VPOptions.contact must be one of {', '.join(CONTACT_MODELS)}, got {self.contact!r}", field="contact"
            )
        if self.holes is None:  # the contact's own hole model
            object.__setattr__(self, "holes", "free" if self.contact == "coupled" else "tied")
        if self.holes not in HOLE_MODELS:
            raise InputError(
                f"VPOptions.holes must be one of {', '.join(HOLE_MODELS)}, got {self.holes!r}", field="holes"
            )
        if self.contact == "paper" and self.holes != "tied":
            raise InputError(
                "VPOptions.holes='free' needs contact='coupled': the paper's contact model "
                "(Eqs. (32)-(34)) has the rods along the disk normals (tied holes) only",
                field="holes",
            )
        _backend.check(self.backend)
        rs = self.rod_subsegments
        if rs is not None and (not isinstance(rs, (int, np.integer)) or isinstance(rs, bool) or rs < 2):
            raise InputError(
                f"VPOptions.rod_subsegments must be None or an integer >= 2 (arcs per disk spacing "
                f"of every rod), got {rs!r}",
                field="rod_subsegments",
            )

    @classmethod
    def resolve(cls, options: VPOptions | None = None, **overrides) -> VPOptions:
        """``options`` (default: the defaults) with ``overrides`` (field names) applied.  A changed
        ``contact`` without ``holes`` takes the new contact's own hole model when ``options`` had
        its contact's default (``resolve(VPOptions(), contact="paper")`` is tied, not an error)."""
        if options is not None and not isinstance(options, cls):
            raise TypeError(f"options must be a VPOptions, got {type(options).__name__}")
        names = {f.name for f in dataclasses.fields(cls)}
        bad = sorted(set(overrides) - names)
        if bad:
            raise TypeError(
                f"unexpected keyword argument(s) {', '.join(map(repr, bad))}; "
                f"VPOptions fields: {', '.join(sorted(names))}"
            )
        if options is None:
            return cls(**overrides)
        if (
            "contact" in overrides
            and "holes" not in overrides
            and overrides["contact"] != options.contact
            and options.holes == cls(contact=options.contact).holes
        ):
            overrides = {**overrides, "holes": None}  # the hole model follows the new contact's default
        return dataclasses.replace(options, **overrides) if overrides else options

    # --- options files ---------------------------------------------------------------------------
    @classmethod
    def from_dict(cls, data: dict, where: str = "options") -> VPOptions:
        """Options from a mapping of field names (``friction`` and ``lumping`` as mappings of their
        own fields); omitted fields take the defaults; an unknown name raises InputError."""
        if not isinstance(data, dict):
            raise InputError(f"{where}: expected a table of VPOptions fields, got {type(data).__name__}")
        kw = _checked_fields(cls, data, where)
        for name, sub in _NESTED.items():
            if name in kw:
                kw[name] = sub(**_checked_fields(sub, kw[name], f"{where}.{name}"))
        try:
            return cls(**kw)
        except InputError as exc:
            raise InputError(f"{where}: {exc}", field=exc.field) from None
        except (TypeError, ValueError) as exc:
            raise InputError(f"{where}: {exc}") from None

    @classmethod
    def from_toml(cls, path: str | Path) -> VPOptions:
        """Options from a TOML file: its ``[vp]`` table, or (a file without one) its top level, with
        the field names of :class:`VPOptions` and ``[vp.friction]`` / ``[vp.lumping]`` sub-tables
        (fields of :class:`~vp_model.contact.Friction`, :class:`~vp_model.lumping.Lumping`).
        Omitted fields take the defaults (an empty file gives ``VPOptions()``); TOML has no null,
        so a field whose value is ``None`` is written by leaving it out.  Unknown keys raise
        :class:`~vp_model.results.InputError`."""
        return cls.from_dict(read_toml(path), str(path))

    def to_dict(self) -> dict:
        """Every field that is not ``None``, ``friction`` and ``lumping`` as dicts (what
        :meth:`from_dict` reads back equal)."""
        out = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if f.name in _NESTED:
                v = {g.name: getattr(v, g.name) for g in dataclasses.fields(v) if getattr(v, g.name) is not None}
            if v is not None:
                out[f.name] = v
        return out

    def to_toml(self, path: str | Path | None = None) -> str:
        """These options as a ``[vp]`` table (every field written); written to ``path`` if given.
        :meth:`from_toml` reads it back equal."""
        from .design_io import _toml_table

        lines = ["# VPOptions (SI units) written by vp_model.options.VPOptions.to_toml", f"[{TOML_TABLE}]"]
        _toml_table(self.to_dict(), f"{TOML_TABLE}.", lines)
        text = "\n".join(lines) + "\n"
        if path is not None:
            Path(path).write_text(text)
        return text

    def modes_planar(self) -> bool:
        """``planar`` as the modes read it (None -> False: both bending planes)."""
        return bool(self.planar)


def _checked_fields(cls, data, where: str) -> dict:
    if not isinstance(data, dict):
        raise InputError(f"{where}: expected a table of {cls.__name__} fields, got {type(data).__name__}")
    names = {f.name for f in dataclasses.fields(cls)}
    bad = sorted(set(data) - names)
    if bad:
        raise InputError(
            f"{where}: {cls.__name__} has no field {', '.join(map(repr, bad))}; fields: {', '.join(sorted(names))}",
            field=bad[0],
        )
    return dict(data)


def read_toml(path: str | Path) -> dict:
    """The options table of a TOML options file (see :meth:`VPOptions.from_toml`), as a dict."""
    import tomllib

    path = Path(path)
    try:
        with path.open("rb") as fh:
            data = tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: not valid TOML ({exc})") from None
    if TOML_TABLE in data:
        extra = sorted(set(data) - {TOML_TABLE})
        if extra:
            raise InputError(
                f"{path}: an options file holds the [{TOML_TABLE}] table only, got also {', '.join(map(repr, extra))}",
                field=extra[0],
            )
        data = data[TOML_TABLE]
    return data
