"""Model-form errors of the coupled VP on the design sweep's unconverged designs (issue 22).

On 49 of the sweep's 300 designs (``docs/design-sweep/sweep_designs.csv``, column
``min_n_trib`` empty) the tributary coupled VP misses 1 % of the rods reference's tip
deflection at n = 1, 2, 4.  They fall into three classes (:data:`CLASS_PICKS`): A one segment,
the "distal" rod 1-3 (240 deg, out of the gravity plane); B two segments with 2-3 disks each;
C three segments (no mirror plane).  This module measures, per (design, case):

* :func:`ladder_rows`: the VP tip at n = 1, 2, 4, 8 (coupled contact with free and tied holes,
  tributary and paper wire lumping, the paper contact) against the rods reference with free and
  tied holes (:func:`validation.sweep.protocol.tip_error_pct`, % of the reference deflection,
  and the distance in mm);
* :func:`reference_rows`: the reference's own convergence (8 vs 16 RK steps per spacing), its
  hole model, and its torsion: the core's shear modulus x :data:`RIGID_TORSION` (a torsion-rigid
  core, which the torsion-free VP is: its arcs rotate about axes normal to the tangent);
* :func:`cause_rows`: the VP at one n against the reference with and without gravity and with
  and without torsion, and the case's scales (gravity sag, tension-only deflection, net
  deflection: their ratio is the cancellation that amplifies a fixed absolute error);
* :func:`shape_rows`: where along the robot the VP's disk positions leave the reference's;
* :func:`force_rows`: contact forces, the rods' axial forces (pushing?) against the span
  Euler load, and the core's compression against T_E.

Base condition: both models hold every rod along z0 at the base plate (the reference: a
slope-holding guide behind which the actuator pulls with T, ``tension_at="actuator"``; the
coupled VP: each rod's arc chain starts at the hole point along z0 and T does work on the rod
length in front of the plate, :mod:`vp_model.coupled.system`), so the base condition is the
same in both; :func:`force_rows` reports the reference's axial force at the plate against T.

``python -m validation.studies.model_form`` prints the tables (a few minutes).
"""

from __future__ import annotations

import csv
import dataclasses
import math
import time
import warnings
from functools import cache, lru_cache
from pathlib import Path

import numpy as np

from validation.sweep.protocol import load_cases, tip_error_pct
from validation.sweep.space import PARAMS, build_design, euler_load_n

__all__ = [
    "CLASS_PICKS",
    "RIGID_TORSION",
    "SWEEP_CSV",
    "VARIANTS",
    "design_of",
    "torsion_rigid",
    "reference",
    "vp",
    "ladder_rows",
    "reference_rows",
    "cause_rows",
    "shape_rows",
    "force_rows",
    "main",
]

SWEEP_CSV = Path(__file__).resolve().parents[2] / "docs" / "design-sweep" / "sweep_designs.csv"
#: (design id, case) measured per class: A one segment, B two segments with few disks,
#: C three segments (spatial, the case that misses).  The first of each class is the cheapest;
#: also measured for the report: d0315 distal/mixed (A), d0286 mixed, d0378 and d0446 proximal (C).
CLASS_PICKS = {
    "A": (("d0003", "distal"), ("d0147", "distal")),
    "B": (("d0074", "proximal"), ("d0050", "mixed")),
    "C": (("d0286", "distal"), ("d0446", "distal")),
}
#: factor on the core's shear modulus that makes the reference's core torsion-rigid
RIGID_TORSION = 1e3
#: VP variants of :func:`ladder_rows`: name -> solve_static keywords
VARIANTS = {
    "coupled-free": {"contact": "coupled", "holes": "free", "wire": "tributary"},
    "coupled-tied": {"contact": "coupled", "holes": "tied", "wire": "tributary"},
    "coupled-free-paperlump": {"contact": "coupled", "holes": "free", "wire": "paper"},
    "paper-contact": {"contact": "paper", "holes": "tied", "wire": "tributary"},
}
_STRAIGHT = np.array([0.0, 0.0, 1.0])


@cache
def _sweep_params() -> dict:
    with open(SWEEP_CSV, newline="") as fh:
        return {r["id"]: r for r in csv.DictReader(fh)}


def design_of(design_id: str):
    """(RobotDesign, tension fraction tau) of a sweep design id ("d0003")."""
    rows = _sweep_params()
    if design_id not in rows:
        raise KeyError(f"design {design_id!r} is not in {SWEEP_CSV}")
    r = rows[design_id]
    p = {k: int(r[k]) if k in ("n_segments", "disks_per_segment") else float(r[k]) for k in PARAMS}
    return build_design(p), p["tension_fraction"]


def torsion_rigid(design, factor: float = RIGID_TORSION):
    """The design with every segment's core shear modulus G (Pa) times ``factor``."""
    segs = []
    for s in design.segments:
        m = s.core.material
        m2 = dataclasses.replace(m, given_shear_modulus_pa=m.shear_modulus_pa * factor)
        segs.append(dataclasses.replace(s, core=dataclasses.replace(s.core, material=m2)))
    return dataclasses.replace(design, segments=tuple(segs))


def _load(design_id: str, case: str, gravity: bool):
    from vp_model.loadcase import LoadCase

    design, tau = design_of(design_id)
    ld = load_cases(design, tau)[case]
    if not gravity:
        ld = LoadCase(tensions_n=dict(ld.tensions_n), gravity_m_s2=0.0, name=f"{case}, g = 0")
    return design, ld


@lru_cache(maxsize=256)
def reference(
    design_id: str, case: str, holes: str = "free", steps: int = 8, gravity: bool = True, rigid: bool = False
):
    """The rods reference (:func:`fea_reference.rods.solve_static`) of a case, cached;
    ``rigid``: the torsion-rigid core (:func:`torsion_rigid`); ``gravity=False``: g = 0."""
    from fea_reference.rods import RodsOptions
    from fea_reference.rods import solve_static as rods_static

    design, ld = _load(design_id, case, gravity)
    if rigid:
        design = torsion_rigid(design)
    t0 = time.perf_counter()
    r = rods_static(design, ld, RodsOptions(holes=holes, steps_per_spacing=steps))
    r.details["study_wall_time_s"] = time.perf_counter() - t0
    return r


@lru_cache(maxsize=256)
def vp(design_id: str, case: str, n: int, variant: str = "coupled-free", gravity: bool = True, torsion=False):
    """The VP static answer of a case at n subsegments (``VARIANTS[variant]``), cached.
    ``torsion``: ``VPOptions.torsion`` (False: the torsion-free model the sweep ran)."""
    from vp_model import Friction, solve_static
    from vp_model.lumping import Lumping

    v = VARIANTS[variant]
    design, ld = _load(design_id, case, gravity)
    kw = {"subsegments": n, "contact": v["contact"], "lumping": Lumping(wire=v["wire"]), "torsion": torsion}
    if v["contact"] == "coupled":
        kw["holes"] = v["holes"]
    else:  # the sweep's paper contact: frictionless, regularisation 1e-3 (points.PAPER_REGULARIZATION)
        kw["friction"] = Friction(mu=0.0, contact_regularization=1e-3)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return solve_static(design, ld, **kw)


def _rec(r) -> dict:
    """A result as the sweep's record (what :func:`tip_error_pct` takes)."""
    rec = {"converged": bool(r.converged), "tip_m": np.asarray(r.tip_position_m).tolist()}
    if not r.converged:
        rec["error"] = r.message
    return rec


def _err(r, ref, length_m: float) -> tuple:
    """(% of the reference deflection, mm) of a tip against a reference tip."""
    pct = tip_error_pct(length_m, _rec(r), _rec(ref))
    mm = float(np.linalg.norm(np.asarray(r.tip_position_m) - np.asarray(ref.tip_position_m))) * 1e3
    return pct, mm


def _length(design_id: str) -> float:
    return design_of(design_id)[0].length_m


def ladder_rows(
    design_id: str, case: str, ns=(1, 2, 4, 8), variants=tuple(VARIANTS), torsion=False, tied: bool = True
) -> list[dict]:
    """One row per (VP variant, n): tip error against the free- and (``tied``) the tied-hole
    references (``err_tied_pct`` None without)."""
    L = _length(design_id)
    rf = reference(design_id, case, "free")
    rt = reference(design_id, case, "tied") if tied else None
    rows = []
    for name in variants:
        for n in ns:
            r = vp(design_id, case, n, name, torsion=torsion)
            ef, mm = _err(r, rf, L)
            et = _err(r, rt, L)[0] if rt is not None else None
            rows.append(
                {
                    "design": design_id,
                    "case": case,
                    "variant": name,
                    "torsion": bool(r.details.get("torsion", False)),
                    "n": n,
                    "converged": bool(r.converged),
                    "err_free_pct": ef,
                    "err_free_mm": mm,
                    "err_tied_pct": et,
                    "wall_time_s": float(r.wall_time_s),
                }
            )
    return rows


def _twist_rad(r) -> float:
    """The reference core's total twist (rad): sum of ``core_twist_per_span_rad``."""
    return float(np.sum(r.details.get("core_twist_per_span_rad", [0.0])))


def reference_rows(design_id: str, case: str) -> list[dict]:
    """The reference's variants against its default (free holes, 8 steps per spacing)."""
    L = _length(design_id)
    base = reference(design_id, case)
    rows = []
    for label, kw in (
        ("free, 8 steps (default)", {}),
        ("free, 16 steps", {"steps": 16}),
        ("tied holes", {"holes": "tied"}),
        ("free, torsion-rigid core", {"rigid": True}),
    ):
        r = reference(design_id, case, **kw)
        pct, mm = _err(r, base, L)
        rows.append(
            {
                "design": design_id,
                "case": case,
                "reference": label,
                "converged": bool(r.converged),
                "path": r.details.get("path"),
                "tip_mm": (np.asarray(r.tip_position_m) * 1e3).round(3).tolist(),
                "vs_default_pct": pct,
                "vs_default_mm": mm,
                "core_twist_rad": _twist_rad(r),
                "wall_time_s": float(r.details.get("study_wall_time_s", r.wall_time_s)),
            }
        )
    return rows


def _deflection_mm(r, length_m: float) -> np.ndarray:
    return (np.asarray(r.tip_position_m) - length_m * _STRAIGHT) * 1e3


def cause_rows(design_id: str, case: str, n: int = 4) -> list[dict]:
    """The VP (coupled, free holes, tributary, torsion-free) at n against the reference with
    gravity on/off and a real/torsion-rigid core; each row carries the case's scales."""
    L = _length(design_id)
    sag = np.linalg.norm(_deflection_mm(reference(design_id, "zero"), L))
    bend = np.linalg.norm(_deflection_mm(reference(design_id, case, gravity=False), L))
    net = np.linalg.norm(_deflection_mm(reference(design_id, case), L))
    rows = []
    for gravity in (True, False):
        for rigid in (False, True):
            ref = reference(design_id, case, gravity=gravity, rigid=rigid)
            pct, mm = _err(vp(design_id, case, n, gravity=gravity), ref, L)
            rows.append(
                {
                    "design": design_id,
                    "case": case,
                    "n": n,
                    "gravity": gravity,
                    "ref_core": "torsion-rigid" if rigid else "real G",
                    "err_pct": pct,
                    "err_mm": mm,
                    "ref_twist_rad": _twist_rad(ref),
                    "sag_mm": float(sag),
                    "tension_only_mm": float(bend),
                    "net_mm": float(net),
                    "cancellation": float((sag + bend) / net) if net > 0 else math.inf,
                }
            )
    return rows


def shape_rows(design_id: str, case: str, n: int = 4) -> list[dict]:
    """Per disk: |p_VP - p_ref| (mm) against the real and the torsion-rigid reference, and the
    reference's disk deflection (mm).  The VP is coupled, free holes, tributary, torsion-free."""
    L = _length(design_id)
    design = design_of(design_id)[0]
    p = np.asarray(vp(design_id, case, n).disk_positions_m)
    ref, rig = reference(design_id, case), reference(design_id, case, rigid=True)
    pr, pg = np.asarray(ref.disk_positions_m), np.asarray(rig.disk_positions_m)
    z = np.cumsum([s.disk_spacing_m for s in design.segments for _ in range(s.n_disks)])
    straight = np.column_stack([np.zeros_like(z), np.zeros_like(z), z])
    rows = []
    for k in range(p.shape[0]):
        rows.append(
            {
                "design": design_id,
                "case": case,
                "disk": k + 1,
                "s_over_L": float(z[k] / L),
                "ref_deflection_mm": float(np.linalg.norm(pr[k] - straight[k]) * 1e3),
                "diff_mm": float(np.linalg.norm(p[k] - pr[k]) * 1e3),
                "diff_rigid_mm": float(np.linalg.norm(p[k] - pg[k]) * 1e3),
            }
        )
    return rows


def _rod_ei(design, name: str) -> float:
    rod = next(r for r in design.rods if r.name == name)
    return rod.wire.bending_stiffness_n_m2


def _hole_max(forces) -> float:
    """Largest contact force (N) at the holes a rod passes (its end-disk row left out)."""
    f = np.asarray(forces)[:-1]
    return float(np.max(np.linalg.norm(f, axis=1), initial=0.0))


def force_rows(design_id: str, case: str, n: int = 4) -> list[dict]:
    """Per rod: T (N), the reference's axial force at the plate and its minimum along the rod
    (N, < 0 pushes), the span Euler load pi^2 E I / L0^2 (N), the largest contact force of
    the reference and of the VP (N) and the VP's end-disk axial force (N).  The core's
    compression sum T against T_E is in every row (``core_load_over_TE``)."""
    design, tau = design_of(design_id)
    ld = load_cases(design, tau)[case]
    ref, v = reference(design_id, case), vp(design_id, case, n)
    base = ref.details.get("base_reactions", {})
    axial = ref.details.get("rod_axial_force_at_holes", {})
    vrods = v.details.get("rods", {})
    l0 = design.segments[0].disk_spacing_m
    core_ratio = sum(max(t, 0.0) for t in ld.tensions_n.values()) / euler_load_n(design)
    rows = []
    for name in ref.contact_forces_n:
        ax = axial.get(name, {})
        along = list(ax.get("before_n", [])) + list(ax.get("after_n", []))
        plate = base.get("rod_axial_force_at_plate_n", {}).get(name, float("nan"))
        vr = vrods.get(name) or next((d for d in vrods.values() if name in d.get("merged_with", [])), {})
        cf_v = (v.contact_forces_n or {}).get(name)
        rows.append(
            {
                "design": design_id,
                "case": case,
                "rod": name,
                "tension_n": float(ld.tensions_n.get(name, 0.0)),
                "ref_axial_at_plate_n": float(plate),
                "ref_axial_min_n": float(min(along + [plate])),
                "euler_span_n": math.pi**2 * _rod_ei(design, name) / l0**2,
                "ref_contact_max_n": _hole_max(ref.contact_forces_n[name]),
                "vp_contact_max_n": _hole_max(cf_v) if cf_v is not None else float("nan"),
                "vp_end_tension_n": float(vr.get("end_tension_n", float("nan"))),
                "core_load_over_TE": float(core_ratio),
            }
        )
    return rows


def _fmt(v) -> str:
    if isinstance(v, float):
        return "-" if v is None or not math.isfinite(v) else f"{v:.4g}"
    if v is None:
        return "-"
    return str(v)


def _table(title: str, rows: list[dict], keys=None) -> str:
    if not rows:
        return f"{title}: (no rows)"
    keys = keys or list(rows[0])
    cells = [[_fmt(r.get(k)) for k in keys] for r in rows]
    w = [max(len(k), *(len(c[i]) for c in cells)) for i, k in enumerate(keys)]
    out = [title, "  ".join(k.rjust(w[i]) for i, k in enumerate(keys))]
    out += ["  ".join(c[i].rjust(w[i]) for i in range(len(keys))) for c in cells]
    return "\n".join(out)


def _shape_summary(rows: list[dict]) -> list[dict]:
    """Per design: the first disk whose difference exceeds 10 % / 50 % of the tip's."""
    tip = rows[-1]["diff_mm"]
    first = {f: next((r["disk"] for r in rows if r["diff_mm"] >= f * tip), None) for f in (0.1, 0.5)}
    return [
        {
            "design": rows[0]["design"],
            "case": rows[0]["case"],
            "disks": len(rows),
            "tip_diff_mm": tip,
            "tip_diff_rigid_mm": rows[-1]["diff_rigid_mm"],
            "first_disk_10pct": first[0.1],
            "first_disk_50pct": first[0.5],
            "diff_mm_by_disk": " ".join(f"{r['diff_mm']:.3f}" for r in rows),
        }
    ]


def main(classes=("A", "B", "C"), picks: dict | None = None, ns=(1, 2, 4, 8), n_cause: int = 4) -> None:
    """Print every table for the picked (design, case) pairs of each class."""
    picks = picks or CLASS_PICKS
    for c in classes:
        for design_id, case in picks[c]:
            head = f"[class {c}] {design_id} {case}"
            rows = ladder_rows(design_id, case, ns)
            rows += ladder_rows(design_id, case, ns, variants=("coupled-free",), torsion=None)  # the default
            print(_table(f"\n{head}: VP ladder (err vs free / tied reference)", rows))
            print(_table(f"{head}: reference variants", reference_rows(design_id, case)))
            print(_table(f"{head}: causes at n = {n_cause}", cause_rows(design_id, case, n_cause)))
            print(_table(f"{head}: shape at n = {n_cause}", _shape_summary(shape_rows(design_id, case, n_cause))))
            print(_table(f"{head}: forces at n = {n_cause}", force_rows(design_id, case, n_cause)))


if __name__ == "__main__":
    main()
