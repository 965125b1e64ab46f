"""``vpfea modes``: natural frequencies and mode shapes with any registered model that has modes.

An unstable equilibrium is never printed as an ordinary frequency.  One rule for every model
(:func:`stability`): the model's own check where it makes one (``ModalResult.stable`` and
``unstable_modes``: the VP and the rods reference, negative, complex or negatively damped
eigenvalues), else the same classification
(:func:`vp_model.dynamics.modes.classify_spectrum`) of the eigenvalues the model exposes, else its
frequencies (a linear model about the straight pose: symmetric K and M, nothing to flag but a
non-finite frequency).  Unstable: the JSON says ``"stable": false`` with ``"unstable_modes"``
(kind, eigenvalue, growth rate) and the negative eigenvalues, the text output marks each such
mode UNSTABLE with its growth rate, (with ``--json``) stderr says so in one line, and the exit
status is 1 (a computation whose answer is not a set of vibrations).

``--n-modes`` above what the model can give is refused by the model before its solve (exit 2,
the allowed maximum in the message).
"""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np

from .common import add_common, emit, load_robot, positive_int
from .loads import add_load_args, emit_cases, load_case_from_args
from .models import add_model_args, check_resources, defaults_used, model_adapter, one_off


def add_parser(sub) -> None:
    p = sub.add_parser(
        "modes",
        help="natural frequencies and mode shapes",
        description="Natural frequencies (Hz) and mode shapes sampled at the disks; an unstable "
        "linearisation (negative or complex omega^2, negative damping) is marked UNSTABLE with its "
        "growth rate and exits with status 1.",
    )
    add_common(p)
    add_load_args(p)
    add_model_args(p, "modes")
    p.add_argument(
        "--n-modes",
        type=positive_int,
        default=6,
        help="number of lowest modes (default 6; at most what the model has, e.g. 16 for the VP at one "
        "subsegment, 8 planar)",
    )
    p.set_defaults(handler=run)


def _exposed_eigenvalues(details: dict) -> np.ndarray:
    """The omega^2 (rad^2/s^2, complex) a model put in its details (real values or [re, im] pairs)."""
    w2 = np.asarray(details.get("eigenvalues_rad2_s2", details.get("omega2_rad2_s2", [])), dtype=float)
    if w2.ndim == 2 and w2.shape[1] == 2:
        w2 = w2[:, 0] + 1j * w2[:, 1]
    w2 = np.asarray(w2, dtype=complex).ravel()
    return w2[np.isfinite(w2)]


def stability(result) -> tuple[bool, list[dict], str]:
    """(stable, unstable modes (dicts: mode, kind, eigenvalue_rad2_s2, growth_rate_per_s), source) of a
    modal result, by the one rule of the module text."""
    from vp_model.dynamics.modes import classify_spectrum

    if result.stable is not None:
        return bool(result.stable), [dict(u) for u in result.unstable_modes], "model"
    d = result.details
    w2 = _exposed_eigenvalues(d)
    if w2.size:
        order = np.lexsort((w2.imag, w2.real))
        listed = classify_spectrum(w2[order], len(result.frequencies_hz))
        if d.get("stable") is False and not listed:
            listed = [{"mode": None, "kind": "flagged by the model", "eigenvalue_rad2_s2": None}]
            listed[0]["growth_rate_per_s"] = None
        return not listed, listed, "the model's eigenvalues (classify_spectrum)"
    f = np.asarray(result.frequencies_hz, dtype=float)
    bad = [k for k in range(f.size) if not math.isfinite(f[k])]
    listed = [{"mode": k + 1, "kind": "non-finite frequency", "eigenvalue_rad2_s2": None} for k in bad]
    for u in listed:
        u["growth_rate_per_s"] = None
    if d.get("stable") is False and not listed:
        listed = [{"mode": None, "kind": "flagged by the model", "eigenvalue_rad2_s2": None, "growth_rate_per_s": None}]
    return not listed, listed, "frequencies (a linear model about the straight pose: K and M symmetric)"


def _summary(unstable: list[dict]) -> tuple[str, list[float]]:
    """The one-line reason and the negative omega^2 (rad^2/s^2)."""
    neg = [u["eigenvalue_rad2_s2"][0] for u in unstable if u["kind"].startswith("divergence")]
    n_cplx = sum(u["kind"].startswith("flutter") for u in unstable)
    n_damp = sum(u["kind"].startswith("negative damping") for u in unstable)
    parts = []
    if neg:
        parts.append(f"{len(neg)} negative omega^2 ({', '.join(f'{x:.4g}' for x in neg)} rad^2/s^2: divergence)")
    if n_cplx:
        parts.append(f"{n_cplx} complex omega^2 ({math.ceil(n_cplx / 2)} flutter pairs)")
    if n_damp:
        parts.append(f"{n_damp} negatively damped mode(s) (friction feeds them)")
    if not parts:
        parts.append("the model's own flag")
    growth = [u["growth_rate_per_s"] for u in unstable if u.get("growth_rate_per_s") is not None]
    tail = f"; fastest growth {max(growth):.4g} 1/s" if growth else ""
    return "; ".join(parts) + tail + ": not vibrations, their frequencies are not given", neg


def run(args: argparse.Namespace) -> int:
    if args.list_cases:
        emit_cases(args)
        return 0
    design = load_robot(args)
    load = load_case_from_args(args, design)
    spec, options = model_adapter(args)
    spec.check_load(load, design)  # tendons or a tip load the model cannot take: refused before any work
    check_resources(spec, options, design)
    one_off("modes", spec, options, design)
    result = spec.solve_modes(design, load, args.n_modes, options)
    stable, unstable, source = stability(result)
    by_mode = {u["mode"]: u for u in unstable if u.get("mode") is not None}
    lines = [f"{result.model} modes: dofs={result.dofs} wall time={result.wall_time_s:.3f} s"]
    for k, f in enumerate(result.frequencies_hz):
        lab = result.labels[k] if k < len(result.labels) else ""
        u = by_mode.get(k + 1)
        if u is not None:
            g = u.get("growth_rate_per_s")
            grow = f", growth {g:.4g} 1/s" if g is not None else ""
            lines.append(f"  mode {k + 1}:   UNSTABLE  {u['kind']}{grow}  {lab}")
        else:
            lines.append(f"  mode {k + 1}: {f:10.4f} Hz  {lab}")
    lines += [f"warning: {w}" for w in result.warnings if not w.startswith("UNSTABLE")]
    payload = result.to_dict()
    payload.update(stable=stable, unstable=not stable, unstable_modes=unstable, stability_source=source)
    if not stable:
        what, neg = _summary(unstable)
        beyond = sorted(m for m in by_mode if m > len(result.frequencies_hz))
        if beyond:
            what += f" (modes {', '.join(map(str, beyond))} lie beyond the {len(result.frequencies_hz)} asked)"
        warn = f"UNSTABLE equilibrium: {what}"
        lines.append(warn)
        payload["unstable_omega2_rad2_s2"] = neg
        if args.json:  # the text output says it in its lines; a JSON caller learns it on stderr
            print(f"vpfea modes: {warn}", file=sys.stderr)
    payload["defaults"] = defaults = defaults_used(spec, args)
    lines += [f"default {k} = {v['value']} ({v['flag']}): {v['reason']}" for k, v in defaults.items()]
    emit(args, payload, "\n".join(lines))
    return 0 if stable else 1
