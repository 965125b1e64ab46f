"""Pushing rods: a negative tension is a compressive rod force, checked against Euler buckling.

A rod's tension T (N, :class:`vp_model.loadcase.LoadCase`) is the axial force the actuator
applies at the base.  Positive T pulls; a negative T *pushes*: the rod carries a compressive
force, which the paper allows for its rods ("enabling transmission of compressive forces"), and
every model here takes it (the VP's Eqs. (31)-(50) are linear in T, the rods reference applies
the actuator force as given).  A tendon, which can only pull, is not a rod; the designs of this
suite have rods only.

A rod in compression can buckle between its supports, which none of the models represents (the
VP's rods follow the core's arcs; the references' rods are held at every hole).  This module
checks every span of a pushing rod against its Euler load

    P_cr = pi^2 E I / (K L)^2      (N; E I the rod's bending stiffness, N m^2; L the span, m)

and :func:`buckling_warnings` writes one warning per rod whose compressive force exceeds it
(the VP statics put them in ``StaticResult.warnings``; ``details["rod_buckling"]`` holds the
numbers of every rod in compression, warned or not).

Spans and end conditions (the rod passes a hole of every disk up to its end disk):

* the free span behind the base, from the base plate's guide to disk 1 (length: the first disk
  spacing): the guide holds the rod's slope (a slope-holding guide in the plate, as the rods
  reference models it), the hole of disk 1 holds only its position (a 1.04 mm rod in a 1.75 mm
  by 2 mm hole can tilt by about 20 degrees): clamped-pinned, K = 0.6992 (pi / 4.4934, the
  root of tan(x) = x);
* every span between two consecutive disks it passes (disk k to disk k + 1, k + 1 up to its end
  disk): pinned-pinned, K = 1.  The holes hold position but not slope; the end disk, where the
  rod is fixed, rotates with the core (on the prototype exactly as stiff as one rod, 0.01206 N m^2),
  so its slope restraint is not counted: the lower, conservative bound.

The force in each span: the base force T, less the friction taken up at the holes before it
(T_k = T - sum_{c <= k} f_fr,c, Eq. (41)); friction opposes the sliding, so it lowers the
magnitude of a pushing rod's force along the rod, and the base span carries the largest.
Without friction data the base force is used for every span (an upper bound).

On the prototype (rod 1.04 mm, E 210 GPa, E I = 0.01206 N m^2, spacing 30 mm): 132.2 N for a
span between disks, 270.5 N for the guide span; a rod pushing with 5 N is far from either, one
pushing with 200 N is beyond the spans between disks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .design import RobotDesign

__all__ = [
    "K_GUIDE_SPAN",
    "K_DISK_SPAN",
    "Span",
    "euler_load_n",
    "rod_spans",
    "span_forces_n",
    "buckling_report",
    "buckling_warnings",
]

#: Effective-length factor of the guide-to-disk-1 span: clamped (guide) - pinned (hole).
K_GUIDE_SPAN = math.pi / 4.493409457909064
#: Effective-length factor of a span between two disks: pinned-pinned.
K_DISK_SPAN = 1.0


def euler_load_n(bending_stiffness_n_m2: float, length_m: float, k_factor: float) -> float:
    """Euler's critical load pi^2 E I / (K L)^2 (N)."""
    return math.pi**2 * bending_stiffness_n_m2 / (k_factor * length_m) ** 2


@dataclass(frozen=True)
class Span:
    """One free span of a rod between two supports."""

    rod: str
    #: 0 for the guide-to-disk-1 span, k for the span from disk k to disk k + 1.
    index: int
    #: "base guide - disk 1" or "disk k - disk k+1".
    name: str
    length_m: float
    end_conditions: str
    k_factor: float
    bending_stiffness_n_m2: float

    @property
    def critical_load_n(self) -> float:
        return euler_load_n(self.bending_stiffness_n_m2, self.length_m, self.k_factor)


def rod_spans(design: RobotDesign) -> dict[str, tuple[Span, ...]]:
    """rod name -> its spans, base first (see the module text for the end conditions)."""
    spacings = design.disk_spacings_m
    out = {}
    for rod in design.rods:
        ei = float(rod.wire.bending_stiffness_n_m2)
        spans = [Span(rod.name, 0, "base guide - disk 1", float(spacings[0]), "clamped-pinned", K_GUIDE_SPAN, ei)]
        for k in range(1, rod.termination_disk):
            spans.append(
                Span(rod.name, k, f"disk {k} - disk {k + 1}", float(spacings[k]), "pinned-pinned", K_DISK_SPAN, ei)
            )
        out[rod.name] = tuple(spans)
    return out


def span_forces_n(design: RobotDesign, tensions, friction_n: dict | None = None) -> dict[str, np.ndarray]:
    """rod name -> axial force (N, positive in tension) in each of its spans (:func:`rod_spans`).

    ``tensions`` (R,) N in the design's rod order (Eq. (51)); ``friction_n``: rod name -> the
    friction forces f_fr (N) at disks 1, 2, ... it passes (Eq. (41): the force beyond disk k is
    T - sum_{c <= k} f_fr,c); missing: the base force in every span."""
    tensions = np.asarray(tensions, dtype=float)
    out = {}
    for j, rod in enumerate(design.rods):
        n = rod.termination_disk
        f = np.full(n, float(tensions[j]))
        fr = None if friction_n is None else friction_n.get(rod.name)
        if fr is not None and n > 1:
            fr = np.asarray(fr, dtype=float).ravel()[: n - 1]
            f[1 : 1 + fr.size] -= np.cumsum(fr)
        out[rod.name] = f
    return out


def buckling_report(design: RobotDesign, tensions, friction_n: dict | None = None) -> dict:
    """rod name -> the check of every rod in compression (rods in tension are left out):
    ``compressive_force_n`` (the largest, N), per span ``spans`` (name, length_m,
    end_conditions, k_factor, critical_load_n, axial_force_n) and ``buckles`` (the spans whose
    compressive force exceeds their critical load)."""
    forces = span_forces_n(design, tensions, friction_n)
    out = {}
    for name, spans in rod_spans(design).items():
        f = forces[name]
        if not np.any(f < 0):
            continue
        rows = []
        for sp, fk in zip(spans, f):
            rows.append(
                {
                    "span": sp.name,
                    "length_m": sp.length_m,
                    "end_conditions": sp.end_conditions,
                    "k_factor": sp.k_factor,
                    "critical_load_n": sp.critical_load_n,
                    "axial_force_n": float(fk),
                }
            )
        out[name] = {
            "compressive_force_n": float(-np.min(f)),
            "bending_stiffness_n_m2": spans[0].bending_stiffness_n_m2,
            "spans": rows,
            "buckles": [r["span"] for r in rows if -r["axial_force_n"] > r["critical_load_n"]],
        }
    return out


def buckling_warnings(report: dict) -> tuple[str, ...]:
    """One sentence per rod of :func:`buckling_report` whose compressive force exceeds the Euler
    load of a span: the worst span (largest force over critical load), its end conditions and
    critical load (N), and how many spans are beyond theirs."""
    out = []
    for name, rep in report.items():
        bad = [r for r in rep["spans"] if -r["axial_force_n"] > r["critical_load_n"]]
        if not bad:
            continue
        w = max(bad, key=lambda r: -r["axial_force_n"] / r["critical_load_n"])
        out.append(
            f"rod {name} pushes (a negative tension is a compressive rod force) with {-w['axial_force_n']:.4g} N "
            f"in span {w['span']} ({w['length_m'] * 1e3:.4g} mm, {w['end_conditions']}, K = {w['k_factor']:.4f}), "
            f"above its Euler load pi^2 E I / (K L)^2 = {w['critical_load_n']:.4g} N "
            f"(E I = {rep['bending_stiffness_n_m2']:.4g} N m^2); {len(bad)} of its {len(rep['spans'])} spans are "
            "beyond their critical load: the rod would buckle there, which the model does not represent"
        )
    return tuple(out)
