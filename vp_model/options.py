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
import math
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
#: Largest Newton tolerance ``VPOptions.tol`` (1/m): about 0.03 mm of tip error on the prototype.
MAX_TOL = 1e-3
#: Largest ``VPOptions.max_iterations`` (Newton iterations per attempt).
MAX_NEWTON_ITERATIONS = 10_000
#: Sub-tables of the options table: field name -> the dataclass it holds.
_NESTED = {"friction": Friction, "lumping": Lumping}


@dataclass(frozen=True)
class VPOptions:
    """How the VP model is discretised and solved (SI units).

    Model
        ``subsegments``: circular arcs per disk spacing (1 = the paper; 2 n coordinates per
        spacing).  ``lumping``: mass and inertia lumping (:class:`vp_model.lumping.Lumping`;
        default ``Lumping()``: tributary lumping of the geometry's masses, which converges to the
        references with ``subsegments``; ``Lumping.paper()``, Table 1's masses with the wire
        lumped one spacing per disk, reproduces the paper's numbers; a preset's name is taken
        too, ``VPOptions(lumping="paper")``, ``lumping = "paper"`` in an options file, or the
        fields in a ``[vp.lumping]`` sub-table).
        ``friction``: friction coefficient and contact/friction iteration rule
        (:class:`vp_model.contact.Friction`; mu (-), d_sat (m/s)).  ``planar``: solve only the
        in-plane unknowns beta; ``None`` decides from the load (statics and dynamics, see
        :func:`vp_model.model.is_planar`); the modes read ``None`` as ``False`` (both bending
        planes, so out-of-plane modes are found).  ``planar=True`` on a load that leaves the
        x-z plane (a rod tensioned off it, gravity with a y component, a layout that is not
        mirror-symmetric) is refused (:meth:`planar_for`), never solved as gamma = 0.
    Types
        Every field is checked on construction (:class:`~vp_model.results.InputError` naming
        it): the bool fields (``planar``, ``two_step``, ``continuation``, ``raise_on_failure``)
        take only ``True``/``False`` (``planar`` also ``None``; ``"no"``, 0 and 1 are refused,
        not read as truth values), integers only integers (not ``True``, not ``2.0``), and
        ``tol`` lies in (0, :data:`MAX_TOL`], ``max_iterations`` in [0, :data:`MAX_NEWTON_ITERATIONS`].
    Statics (:func:`vp_model.statics.solve.solve_static`)
        ``contact_method`` (the contact SOLVER of the paper contact; ``vpfea --contact-solver``):
        ``"direct"`` (closed-form least squares) or ``"iterative"`` (the paper's lsqnonlin route;
        the Newton Jacobian always uses the direct solver).
        ``contact`` (the contact MODEL; ``vpfea --contact-model``): ``"coupled"`` (default:
        :mod:`vp_model.coupled`, rod elasticity inside the rod equilibrium, contact forces as
        Lagrange multipliers; converging to the exact rods reference on every one of the paper's
        cases: with the default lumping 0.4-3.7 % of the tip deflection at ``subsegments=1`` and
        0.03-0.34 % at 2, on the cases deflecting more than 10 mm) or ``"paper"`` (Eqs. (32)-(34)
        with the regularised contact least squares: what reproduces the paper's numbers).  ``holes`` (coupled only):
        ``"free"`` (the coupled contact's default: a 1.04 mm rod in a 1.75 mm by 2 mm hole can
        tilt) or ``"tied"`` (rod along the disk normal in every hole, the paper's kinematic
        assumption); ``None`` (the field default) is the contact's own: ``"free"`` for the
        coupled contact, ``"tied"`` for the paper contact (tied by construction).
        ``rod_subsegments`` (coupled only): arcs per disk spacing of every rod, >= 2 (``None``:
        2 x ``subsegments``; one arc per spacing over-determines a free rod and leaves the tied
        multipliers non-unique).
        ``tol``: Newton residual tolerance as an equivalent curvature (1/m); a result is
        ``converged`` only if every inner iteration met its own tolerance (Newton, the friction
        iteration in tolerance mode), and ``result.warnings`` names what was accepted but is
        suspicious (the Newton round-off floor, the fixed friction iterations' distance from
        their fixed point, a large ``contact_regularization``, a pushing rod beyond its span's
        Euler load, :mod:`vp_model.buckling`).
        ``max_iterations``: Newton iterations per attempt.  ``two_step``: first solve without
        contact forces, then with them (Sec. 6.1; frictionless rod loads first try the tied start,
        :mod:`vp_model.statics.solve`, and the coupled contact its own start, the two steps where
        Newton fails from those).  ``continuation``: if Newton fails, ramp the
        tensions from zero with adaptive increments.  ``raise_on_failure``: raise
        :class:`vp_model.results.ConvergenceError` instead of returning ``converged=False``.
    Tendons (:mod:`vp_model.tendons`)
        ``tendon_mu``: the eyelet friction coefficient of every tendon in [0, 2] (default 0,
        frictionless): capstan law, the tension drops by exp(-mu theta) across each eyelet (theta
        the tendon's turn there), the tendon assumed pulling (drawn towards the base).
    Torsion (the paper's Sec. 7 future work, :mod:`vp_model.twist_kinematics`)
        ``torsion``: ``None`` (default) or ``True``: every spatial solve (statics, modes,
        dynamics) carries a twist rate tau (rad/m) per subsegment with the core's G J (from E and
        Poisson's ratio, :attr:`vp_model.design.Wire.torsional_stiffness_n_m2`); planar solves have
        none (exactly zero there, :meth:`torsion_for`).  ``False``: the torsion-free model (the
        paper's two curvatures per subsegment), kept by name.  The compiled kernels have no twist
        coordinate: a torsion solve runs on the numpy path and ``result.backend`` says so.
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
    tendon_mu: float = 0.0
    torsion: bool | None = None

    def __post_init__(self) -> None:
        # None means the default, as the keyword interface always allowed
        if self.lumping is None:
            object.__setattr__(self, "lumping", Lumping())
        elif isinstance(self.lumping, str):  # a preset by name: VPOptions(lumping="paper")
            object.__setattr__(self, "lumping", Lumping.named(self.lumping))
        if self.friction is None:
            object.__setattr__(self, "friction", Friction())
        if not isinstance(self.lumping, Lumping):
            raise InputError(
                f"VPOptions.lumping must be a Lumping, got {self.lumping!r} ({type(self.lumping).__name__})",
                field="lumping",
            )
        if not isinstance(self.friction, Friction):
            raise InputError(
                f"VPOptions.friction must be a Friction, got {self.friction!r} ({type(self.friction).__name__})",
                field="friction",
            )
        _check_int("subsegments", self.subsegments, 1)
        _check_choice("contact_method", self.contact_method, CONTACT_METHODS)
        t = self.tol
        if not (_is_real(t) and math.isfinite(t) and 0 < t <= MAX_TOL):
            raise InputError(
                f"VPOptions.tol must be a number in (0, {MAX_TOL:g}] (1/m, an equivalent curvature: the tip "
                f"error is about tol L^2 / 2), got {t!r}",
                field="tol",
            )
        _check_int("max_iterations", self.max_iterations, 0, MAX_NEWTON_ITERATIONS)
        _check_bool("planar", self.planar, none_ok=True)
        _check_bool("torsion", self.torsion, none_ok=True)
        for name in ("two_step", "continuation", "raise_on_failure"):
            _check_bool(name, getattr(self, name))
            object.__setattr__(self, name, bool(getattr(self, name)))
        if self.planar is not None:
            object.__setattr__(self, "planar", bool(self.planar))
        _check_choice("contact", self.contact, CONTACT_MODELS)
        if self.holes is None:  # the contact's own hole model
            object.__setattr__(self, "holes", "free" if self.contact == "coupled" else "tied")
        _check_choice("holes", self.holes, HOLE_MODELS)
        if self.contact == "paper" and self.holes != "tied":
            raise InputError(
                "VPOptions.holes='free' needs contact='coupled': the paper's contact model "
                "(Eqs. (32)-(34)) has the rods along the disk normals (tied holes) only",
                field="holes",
            )
        _backend.check(self.backend)
        from .tendons import check_tendon_mu

        object.__setattr__(self, "tendon_mu", check_tendon_mu(self.tendon_mu))
        rs = self.rod_subsegments
        if rs is not None and (not _is_int(rs) or rs < 2):
            raise InputError(
                f"VPOptions.rod_subsegments must be None or an integer >= 2 (arcs per disk spacing "
                f"of every rod), got {rs!r}",
                field="rod_subsegments",
            )

    def torsion_for(self, planar: bool) -> bool:
        """Does a solve with this ``planar`` decision carry the core's twist coordinate?

        ``torsion=None`` (default) and ``True``: yes for every spatial solve (three coordinates
        (beta, gamma, tau) per subsegment, :mod:`vp_model.twist_kinematics`); a planar solve has no
        twist either way (in a load mirror-symmetric about the x-z plane the twist is identically
        zero, so dropping it is exact).  ``False``: the torsion-free model of the paper (two
        coordinates per subsegment) everywhere."""
        return (not planar) and self.torsion is not False

    def planar_for(self, frames, tensions, gravity, *, known: bool | None = None) -> bool:
        """``planar`` as a solve of this load takes it: ``None`` decides from the load
        (:func:`vp_model.model.is_planar`), ``False`` is ``False``, and ``True`` is refused
        (:class:`~vp_model.results.InputError` naming ``planar``, before any work) when the load
        leaves the x-z plane: a planar solve sets gamma = 0 and would report a converged,
        wrong, in-plane answer.  ``frames`` (:class:`~vp_model.lumping.Frames`), ``tensions``
        (R,) N (any rod ever tensioned, pulling or pushing), ``gravity`` (3,) m/s^2; ``known``:
        :func:`is_planar` of these if already computed."""
        return planar_for(self.planar, frames, tensions, gravity, known=known)

    @classmethod
    def resolve(cls, options: VPOptions | None = None, **overrides) -> VPOptions:
        """``options`` (default: the defaults) with ``overrides`` (field names) applied.  A changed
        ``contact`` without ``holes`` takes the new contact's own hole model when ``options`` had
        its contact's default (``resolve(VPOptions(), contact="paper")`` is tied, not an error)."""
        if not overrides and type(options) is cls:  # the solvers' usual call: the options as given
            return options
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
        own fields; ``lumping`` also as a preset name of :data:`vp_model.lumping.LUMPINGS`);
        omitted fields take the defaults; an unknown name raises InputError."""
        if not isinstance(data, dict):
            raise InputError(f"{where}: expected a table of VPOptions fields, got {type(data).__name__}")
        kw = _checked_fields(cls, data, where)
        for name, sub in _NESTED.items():
            if name in kw and not isinstance(kw[name], (sub, str)):  # lumping = "paper": a preset's name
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
        (fields of :class:`~vp_model.contact.Friction`, :class:`~vp_model.lumping.Lumping`; or
        ``lumping = "paper"`` / ``"tributary"``, a preset by name).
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

    def modes_planar(self, frames=None, tensions=None, gravity=None) -> bool:
        """``planar`` as the modes read it (None -> False: both bending planes); with ``frames``,
        ``tensions`` and ``gravity`` given, ``True`` is checked as :meth:`planar_for` does."""
        if self.planar and frames is not None:
            return self.planar_for(frames, tensions, gravity)
        return bool(self.planar)


def planar_for(planar, frames, tensions, gravity, *, known: bool | None = None) -> bool:
    """:meth:`VPOptions.planar_for` for a ``planar`` value (None, True or False)."""
    from .model import is_planar

    _check_bool("planar", planar, none_ok=True)
    tensions = np.asarray(tensions, dtype=float)
    gravity = np.asarray(gravity, dtype=float)
    if planar is False:
        return False
    ok = is_planar(frames, tensions, gravity) if known is None else bool(known)
    if planar is None or ok:
        return ok
    raise InputError(
        f"VPOptions.planar=True cannot represent this load: {_why_not_planar(frames, tensions, gravity)}, so "
        "the robot leaves the x-z plane, and a planar solve (gamma = 0) would report a converged in-plane "
        "answer; use planar=None (decide from the load) or False",
        field="planar",
    )


def _why_not_planar(frames, tensions, gravity) -> str:
    holes = frames.holes_m
    scale = max(float(np.abs(holes).max(initial=0.0)), 1e-30)
    names = [r.name for r in frames.design.rods]
    off = [j for j in np.flatnonzero(tensions) if abs(holes[j, 1]) > 1e-12 * scale]
    why = []
    if off:
        why.append(
            "rod(s) "
            + ", ".join(f"{names[j]} (hole y = {holes[j, 1] * 1e3:.2f} mm)" for j in off)
            + " are tensioned off the x-z plane"
        )
    if abs(gravity[1]) > 1e-12 * max(float(np.linalg.norm(gravity)), 1e-30):
        why.append(f"gravity has a y component ({gravity[1]:g} m/s^2)")
    if not why:
        why.append("the rod layout (holes, stiffness, end disks) is not mirror-symmetric about the x-z plane")
    return " and ".join(why)


def _is_int(v) -> bool:
    return isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_))


def _is_real(v) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))


def _check_int(name: str, v, lo: int, hi: int | None = None) -> None:
    if not _is_int(v) or v < lo or (hi is not None and v > hi):
        rng = f"an integer >= {lo}" if hi is None else f"an integer in [{lo}, {hi}]"
        raise InputError(f"VPOptions.{name} must be {rng}, got {v!r}", field=name)


def _check_bool(name: str, v, none_ok: bool = False) -> None:
    if isinstance(v, (bool, np.bool_)) or (none_ok and v is None):
        return
    allowed = "True, False or None" if none_ok else "True or False"
    raise InputError(
        f"VPOptions.{name} must be {allowed} (a bool; strings such as 'no' and numbers are not read as "
        f"booleans), got {v!r}",
        field=name,
    )


def _check_choice(name: str, v, allowed) -> None:
    if not isinstance(v, str) or v not in allowed:
        raise InputError(f"VPOptions.{name} must be one of {', '.join(allowed)}, got {v!r}", field=name)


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
    from .design_io import read_toml as _read  # missing, directory, device, size, encoding, depth

    path = Path(path)
    data = _read(path, "a VPOptions TOML file")
    if TOML_TABLE in data:
        extra = sorted(set(data) - {TOML_TABLE})
        if extra:
            raise InputError(
                f"{path}: an options file holds the [{TOML_TABLE}] table only, got also {', '.join(map(repr, extra))}",
                field=extra[0],
            )
        data = data[TOML_TABLE]
    return data
