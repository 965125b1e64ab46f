"""``--model`` and the per-model flags, read from the model registry.

Every registered model (:data:`validation.registry.MODELS`) has a command-line adapter
with ``add_args(group)`` and ``options_from_args(args)``; :func:`add_model_args` gives each
its argument group.  Two models may declare the same flag (``--rods`` for the FE models,
``--mu`` for the VP and the rods reference): it is defined once and belongs to both.  A
flag given on the command line that belongs to none of the chosen model's flags is refused
(:func:`check_flags`), never silently ignored.
"""

from __future__ import annotations

import argparse

from validation.registry import MODELS, get_model

from .common import CLIError

__all__ = ["add_model_args", "check_flags", "model_adapter"]


class _SharedGroup:
    """An argument group that skips flags already defined and records who owns each."""

    def __init__(self, parser: argparse.ArgumentParser, group, model: str, owners: dict):
        self._parser, self._group, self._model, self._owners = parser, group, model, owners

    def add_argument(self, *flags, **kw):
        dest = kw.get("dest") or flags[0].lstrip("-").replace("-", "_")
        self._owners.setdefault(dest, set()).add(self._model)
        if any(f in self._parser._option_string_actions for f in flags):
            return None
        return self._group.add_argument(*flags, **kw)

    def add_mutually_exclusive_group(self, **kw):
        return _SharedGroup(self._parser, self._group.add_mutually_exclusive_group(**kw), self._model, self._owners)


def add_model_args(parser: argparse.ArgumentParser, capability: str) -> None:
    """``--model`` (the registered models with ``capability``) and every model's flags."""
    names = [n for n, m in MODELS.items() if m.can(capability)]
    parser.add_argument(
        "--model",
        choices=names,
        default="vp",
        help="which model (default vp): " + "; ".join(f"{n}: {MODELS[n].summary}" for n in names),
    )
    owners: dict[str, set] = {}
    if {"beam", "solid"} & set(names):
        parser.add_argument(
            "--rods",
            choices=["sliding", "bonded", "free", "smeared", "sliding-base-fixed", "sliding-base-free"],
            default=None,
            help="how rods couple to the disks in the FE models (beam default sliding, solid smeared)",
        )
        owners["rods"] = {"beam", "solid"}
    for name in names:
        mod = MODELS[name].cli_adapter()
        mod.add_args(_SharedGroup(parser, parser.add_argument_group(f"{name} model options"), name, owners))
    parser.set_defaults(_flag_owners=owners, _flag_defaults={d: parser.get_default(d) for d in owners})


def check_flags(args: argparse.Namespace) -> None:
    """Refuse flags that the chosen ``--model`` does not read (set to a non-default value)."""
    owners = getattr(args, "_flag_owners", {})
    defaults = getattr(args, "_flag_defaults", {})
    for dest, models in owners.items():
        if args.model in models:
            continue
        if getattr(args, dest, None) != defaults.get(dest):
            flag = "--" + dest.replace("_", "-")
            raise CLIError(
                f"{flag} does not apply to --model {args.model} (it is a flag of {', '.join(sorted(models))})"
            )


def model_adapter(args: argparse.Namespace):
    """(ModelSpec, options) for ``args.model`` from the parsed flags."""
    check_flags(args)
    spec = get_model(args.model)
    return spec, spec.cli_adapter().options_from_args(args)


def check_resources(spec, options, design) -> None:
    """Refuse discretisations that would need absurd memory or time (with the estimate)."""
    from . import limits

    if spec.name == "vp":
        limits.check_vp(design, options.subsegments)
    elif spec.name == "beam":
        limits.check_beam(design, options.elements_per_spacing)
    elif spec.name == "solid":
        limits.check_solid(design, options.mesh)


def defaults_used(spec, args: argparse.Namespace) -> dict:
    """The consequential defaults the user did not set (value, flag, reason), for the JSON and text
    output; an adapter without ``defaults_used`` has none to declare."""
    fn = getattr(spec.cli_adapter(), "defaults_used", None)
    return fn(args) if fn is not None else {}


def one_off(command: str, spec, options, design) -> None:
    """A ``vpfea static`` or ``vpfea modes`` of the VP model under ``--backend auto``: declare the
    process one-off (:func:`vp_model.backend.declare_one_off`, rule 2 of :mod:`vp_model.backend`),
    so a small model solves on numpy instead of importing numba and loading its kernels (whole
    processes 0.5-1.4 s instead of 0.8-2.9 s with cached kernels, tens of seconds cold).  Other
    models, explicit backends and larger models are left as they are."""
    if spec.name != "vp" or getattr(options, "backend", None) != "auto":
        return
    from vp_model.backend import declare_one_off, one_off_arcs

    declare_one_off(command, one_off_arcs(design, options.subsegments, options.rod_subsegments, options.contact))
