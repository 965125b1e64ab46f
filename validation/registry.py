"""The model registry: every model of the suite by name, behind one contract.

In the way :func:`scipy.integrate.solve_ivp` keeps ``METHODS`` and meshio keeps
``register_format``, the harness knows its models only through this table.  A model is a
module that implements the contract

* ``solve_static(design, load, options) -> vp_model.results.StaticResult``
* ``solve_modes(design, load, n_modes, options) -> vp_model.results.ModalResult`` (if it
  can compute modes)
* ``simulate(design, load, t_end_s, options, **run) -> DynamicResult`` (if it can
  integrate in time)

with one frozen options dataclass (``VPOptions``, ``BeamOptions``, ...), plus a command
line adapter (``add_args(group)`` and ``options_from_args(args) -> options``) in
``validation/cli/``.  Adding a model is adding its module and one :func:`register_model`
line below (another package's model: an entry point of the group ``vpfea.models``,
:func:`_entry_point_models`); the CLI (``vpfea static|modes|dynamic --model``: each command offers the models with
its capability, ``dynamic`` those that can ``"dynamics"``), the studies and ``vpfea select`` all
read :data:`MODELS`.

Loads: a model's own ``solve_static`` / ``solve_modes`` / ``simulate`` binds the load to the
design (:meth:`vp_model.loadcase.LoadCase.bind`: the one check of the rod names), and a load the
CLI already bound (:class:`vp_model.loadcase.BoundLoad`) passes through unchanged; the registry
only refuses loads a model cannot take (:meth:`ModelSpec.check_load`: rod tensions on a gravity-only
model, tendon tensions or a tip load on a model without the ``"tendons"`` / ``"tip-load"``
capability).

Modules are imported lazily, on first use, so ``vpfea static --model vp`` never imports
scikit-fem or gmsh.
"""

from __future__ import annotations

import ast
import functools
import importlib
import importlib.util
import os
from dataclasses import dataclass, fields, is_dataclass
from types import SimpleNamespace
from typing import Any

from vp_model.results import InputError

__all__ = [
    "ModelSpec",
    "MODELS",
    "CAPABILITIES",
    "register_model",
    "get_model",
    "model_names",
    "availability",
    "is_available",
    "source_defaults",
]

#: What a model can do: static equilibria, natural modes, time integration, rod tensions
#: as loads, gravity as a load, export of a field file (VTU), tendon tensions as loads, a tip
#: force and moment as loads (a model without "tendons" / "tip-load" refuses them:
#: :meth:`ModelSpec.check_load`).
CAPABILITIES = frozenset({"static", "modes", "dynamics", "tensions", "gravity", "export", "tendons", "tip-load"})


@dataclass(frozen=True)
class ModelSpec:
    """One registered model: where it lives and what it can do."""

    #: The name used by ``--model`` and in every result and table.
    name: str
    #: Module implementing the contract (``solve_static`` / ``solve_modes`` / ``simulate``).
    module: str
    #: Name of the options dataclass in :attr:`module`.
    options: str
    #: Command-line adapter module (``add_args``, ``options_from_args``).
    cli: str
    #: Subset of :data:`CAPABILITIES`.
    capabilities: frozenset
    #: One line for ``--help`` and the report.
    summary: str = ""

    def __post_init__(self) -> None:
        unknown = set(self.capabilities) - CAPABILITIES
        if unknown:
            raise ValueError(
                f"ModelSpec {self.name!r}: unknown capabilities {sorted(unknown)}; allowed: {sorted(CAPABILITIES)}"
            )
        object.__setattr__(self, "capabilities", frozenset(self.capabilities))

    # --- lazy access -------------------------------------------------------------------------
    def implementation(self):
        """The model's module (imported on first use)."""
        return importlib.import_module(self.module)

    def options_class(self) -> type:
        return getattr(self.implementation(), self.options)

    def make_options(self, options: Any = None, **overrides) -> Any:
        """An options instance: ``options`` (default: the class defaults) with ``overrides``.

        Overrides are field names of the options dataclass; an unknown name raises
        :class:`~vp_model.results.InputError` naming it and the allowed fields.
        """
        cls = self.options_class()
        if options is None and not overrides:
            return cls()
        if options is not None and not isinstance(options, cls):
            raise InputError(f"model {self.name!r} takes {cls.__name__}, got {type(options).__name__}", field="options")
        if is_dataclass(cls):
            allowed = {f.name for f in fields(cls)}
            bad = sorted(set(overrides) - allowed)
            if bad:
                raise InputError(
                    f"{cls.__name__} has no field {', '.join(bad)}; fields: {', '.join(sorted(allowed))}", field=bad[0]
                )
        if options is None:
            return cls(**overrides)
        if cls.__name__ == "VPOptions":  # its own rule (the hole model follows a changed contact)
            return cls.resolve(options, **overrides)
        from dataclasses import replace

        return replace(options, **overrides)

    def can(self, capability: str) -> bool:
        return capability in self.capabilities

    def require(self, capability: str, what: str = "") -> None:
        """Raise :class:`InputError` if the model lacks ``capability``."""
        if capability not in CAPABILITIES:
            raise ValueError(f"unknown capability {capability!r}")
        if capability not in self.capabilities:
            able = [m.name for m in MODELS.values() if capability in m.capabilities]
            raise InputError(
                f"model {self.name!r} cannot {what or capability} (models that can: {', '.join(able) or 'none'})",
                field="model",
            )

    def check_load(self, load, design=None) -> None:
        """Refuse a load the model cannot take (rod tensions on a gravity-only model; given the
        design, tendon tensions or a tip load on a model without ``"tendons"`` / ``"tip-load"``:
        :meth:`vp_model.loadcase.BoundLoad.require_supported`, naming the model), or what is not
        a load at all (:func:`vp_model.loadcase.require_load`), before any work."""
        if load is not None:
            from vp_model.loadcase import require_load

            require_load(load)
        tendons = set(design.tendon_names) if design is not None else set()
        nonzero = {} if load is None else {k: v for k, v in load.tensions_n.items() if v and k not in tendons}
        if nonzero and "tensions" not in self.capabilities:
            able = [m.name for m in MODELS.values() if "tensions" in m.capabilities]
            raise InputError(
                f"model {self.name!r} takes gravity only; rod tensions {nonzero} (N) need a model "
                f"that takes them ({', '.join(able)})",
                field="tensions_n",
            )
        if load is not None and design is not None:
            from vp_model.loadcase import bind

            bind(load, design).require_supported(self.name, tendons=self.can("tendons"), tip=self.can("tip-load"))

    # --- the contract ------------------------------------------------------------------------
    def solve_static(self, design, load=None, options=None, **overrides):
        self.require("static", "solve statics")
        _require_design(design)
        self.check_load(load, design)
        return self.implementation().solve_static(design, load, self.make_options(options, **overrides))

    def solve_modes(self, design, load=None, n_modes: int = 6, options=None, **overrides):
        self.require("modes", "compute natural modes")
        _require_design(design)
        self.check_load(load, design)
        return self.implementation().solve_modes(design, load, n_modes, self.make_options(options, **overrides))

    def simulate(self, design, load=None, t_end_s: float = 2.56, options=None, **kw):
        """A time response; keywords that are fields of the options class go into the
        options, the rest (method, start, rtol, ...) to the model's ``simulate``."""
        self.require("dynamics", "integrate in time")
        _require_design(design)
        self.check_load(load, design)
        names = {f.name for f in fields(self.options_class())}
        opts = self.make_options(options, **{k: v for k, v in kw.items() if k in names})
        run = {k: v for k, v in kw.items() if k not in names}
        return self.implementation().simulate(design, load, t_end_s=t_end_s, options=opts, **run)

    def cli_adapter(self):
        return importlib.import_module(self.cli)

    def describe(self) -> dict:
        return {
            "name": self.name,
            "module": self.module,
            "options": self.options,
            "capabilities": sorted(self.capabilities),
            "summary": self.summary,
        }


def _require_design(design) -> None:
    """A :class:`~vp_model.design.RobotDesign`, or an InputError naming ``design`` with a hint."""
    from vp_model.design_io import require_design

    require_design(design)


#: name -> :class:`ModelSpec`, in the order of ``--model`` choices.
MODELS: dict[str, ModelSpec] = {}


@functools.cache
def source_defaults(module: str, cls: str) -> SimpleNamespace:
    """Defaults of an options dataclass and its module's constants, read without importing it.

    The CLI builds every model's flag group (and its ``--help`` text) on each call; importing
    the model modules for their defaults would load scipy.sparse and scikit-fem for a
    ``vpfea static --model vp``.  The module's source is parsed instead: its module-level
    literal constants (``NAME = ("a", "b")``) and the literal field defaults of class ``cls``
    become attributes.  Anything not a literal, or a module that cannot be located, falls back
    to importing the module (the same values, only slower).
    """
    try:
        top, *rest = module.split(".")
        spec = importlib.util.find_spec(top)
        base = os.path.join(spec.submodule_search_locations[0], *rest)
        path = base + ".py" if os.path.exists(base + ".py") else os.path.join(base, "__init__.py")
        with open(path, encoding="utf-8") as fh:
            tree = ast.parse(fh.read(), path)
        out: dict[str, Any] = {}
        found = False
        for node in tree.body:
            if isinstance(node, ast.Assign) and len(node.targets) == 1 and isinstance(node.targets[0], ast.Name):
                try:
                    out[node.targets[0].id] = ast.literal_eval(node.value)
                except ValueError:
                    pass
            elif isinstance(node, ast.ClassDef) and node.name == cls:
                found = True
                for item in node.body:
                    if isinstance(item, ast.AnnAssign) and isinstance(item.target, ast.Name) and item.value is not None:
                        out[item.target.id] = ast.literal_eval(item.value)  # ValueError -> fallback
        if not found:
            raise LookupError(cls)
        return SimpleNamespace(**out)
    except Exception:
        mod = importlib.import_module(module)
        consts = {k: v for k, v in vars(mod).items() if k.isupper()}
        d = getattr(mod, cls)()
        return SimpleNamespace(**consts, **{f.name: getattr(d, f.name) for f in fields(d)})


def register_model(spec: ModelSpec) -> ModelSpec:
    """Add a model to :data:`MODELS` (a name may be registered once)."""
    if spec.name in MODELS:
        raise ValueError(f"model {spec.name!r} is already registered ({MODELS[spec.name].module})")
    MODELS[spec.name] = spec
    return spec


def get_model(name: str) -> ModelSpec:
    try:
        return MODELS[name]
    except KeyError:
        raise InputError(f"unknown model {name!r}; choose one of: {', '.join(MODELS)}", field="model") from None


def model_names(capability: str | None = None) -> list[str]:
    """Registered names, optionally only those with ``capability``."""
    return [n for n, m in MODELS.items() if capability is None or capability in m.capabilities]


register_model(
    ModelSpec(
        "vp",
        "vp_model",
        "VPOptions",
        "validation.cli._vp",
        {"static", "modes", "dynamics", "tensions", "gravity", "tendons", "tip-load"},
        "virtual-power (Kane) model of the paper: constant-curvature arcs, rod contact",
    )
)
register_model(
    ModelSpec(
        "beam",
        "fea_reference.beam",
        "BeamOptions",
        "validation.cli._beam",
        {"static", "modes", "gravity"},
        "linear 3D frame FE (scikit-fem): core and rods as beams tied to rigid disks",
    )
)
register_model(
    ModelSpec(
        "solid",
        "fea_reference.solid",
        "SolidOptions",
        "validation.cli._solid",
        {"static", "modes", "gravity", "export"},
        "linear 3D elasticity FE (scikit-fem, gmsh tetrahedra)",
    )
)
register_model(
    ModelSpec(
        "rods",
        "fea_reference.rods",
        "RodsOptions",
        "validation.cli._rods",
        {"static", "modes", "dynamics", "tensions", "gravity"},
        "exact multi-backbone Kirchhoff rods (every backbone its own rod, with mass): rod-actuated statics, "
        "modes about any actuated equilibrium, transients",
    )
)


# --- optional models: an extra's (the PyElastica peer) and other packages' (entry points) -------
#: The entry-point group through which other packages register models.
ENTRY_POINT_GROUP = "vpfea.models"


@dataclass(frozen=True)
class _OptionalSpec(ModelSpec):
    """A model that may be missing (an extra, another package): where its module cannot be imported,
    every call says why (the ImportError, with how to install it) before what it cannot do."""

    def require(self, capability: str, what: str = "") -> None:
        self.implementation()
        super().require(capability, what)


@dataclass(frozen=True)
class _EntryPointSpec(_OptionalSpec):
    """A model registered by another package (:func:`_entry_point_models`): an object with ``name``,
    ``solve_static`` and optionally ``solve_modes``, ``simulate``, ``capabilities``, ``description``
    and ``Options`` (a dataclass: then the registry's option overrides work); a broken entry point
    keeps ``error`` and raises it (as ImportError) on use, so :func:`availability` reports it."""

    target: Any = None
    error: str = ""

    def implementation(self):
        if self.error:
            raise ImportError(self.error)
        return self.target

    def make_options(self, options: Any = None, **overrides) -> Any:
        if getattr(self.implementation(), "Options", None) is not None:
            return super().make_options(options, **overrides)
        if overrides:
            raise InputError(
                f"model {self.name!r} takes no options; got {', '.join(overrides)}", field=next(iter(overrides))
            )
        return options

    def cli_adapter(self):
        return SimpleNamespace(add_args=lambda group: None, options_from_args=lambda args: self.make_options())


def _findable(module: str) -> bool:
    """Whether ``module`` can be found (not imported: ``import elastica`` compiles for seconds)."""
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        return False


# the PyElastica peer (the peers extra)
register_model(
    _OptionalSpec(
        "pyelastica",
        "fea_reference.peers.pyelastica_model",  # its import fails without PyElastica: availability says so
        "PyElasticaOptions",
        "fea_reference.peers.pyelastica_cli",
        # without PyElastica no command offers it (availability() tells why)
        {"static", "modes", "gravity", "tendons", "tip-load"} if _findable("elastica") else set(),
        "PyElastica Cosserat rod (optional peer, pip install -e .[peers]): backbone with the rods smeared, "
        "tendons as eyelet forces; statics by damped relaxation, f1 by a release transient",
    )
)


def _entry_point_models(group: str = ENTRY_POINT_GROUP) -> list[str]:
    """Register the models of the entry-point ``group`` not yet registered, broken ones with their
    error (:func:`validation.entry_points.discover`); returns the names it registered."""
    from .entry_points import discover

    return discover(group, _EntryPointSpec, MODELS, register_model)


from validation import registry_ladder  # noqa: E402, F401  (the ladder's tendon rungs: cc, pcc, prb, cosserat)

_entry_point_models()


def availability(*names: str) -> dict[str, str]:
    """Model name -> ``"available"`` or why its module cannot be imported (for the report): every
    registered model, or only ``names`` (a study imports the models it asks about, not all;
    "not registered ..." for a name the registry lacks)."""
    out = {}
    for name in names or tuple(MODELS):
        spec = MODELS.get(name)
        if spec is None:
            out[name] = f"not registered (validation.registry has no model {name!r})"
            continue
        try:
            spec.implementation()
        except ImportError as exc:
            out[name] = f"not available: importing {spec.module} failed ({exc})"
        else:
            out[name] = "available"
    return out


def is_available(name: str) -> bool:
    return availability(name)[name].startswith("available")
