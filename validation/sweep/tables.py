"""From a design's point records to its row of the trust map: errors, levels, times.

:func:`design_row` turns the records of :func:`~validation.sweep.points.design_point` (and of
the tributary and solid grids, when run) into one flat row: the design's parameters and
dimensionless groups, the error (%) of every VP variant against its reference, the smallest
subsegment count meeting the tolerance, the wall times and the speed ratios (reference time /
VP time).  A failed solve leaves its error columns empty (None); nothing is dropped.
"""

from __future__ import annotations

import math

import numpy as np

from .adaptive import adaptive_columns
from .protocol import ACTUATED_CASES, TOL_PCT, _ok, tip_error_pct
from .space import PARAMS, groups

__all__ = ["design_row"]


def design_row(
    p: dict,
    rec: dict,
    solid: dict | None = None,
    tol: float = TOL_PCT,
    trib: dict | None = None,
    adapt: dict | None = None,
) -> dict:
    """One design's row of the map: groups, errors (%) of every variant, min subsegments, times."""
    L = p["n_segments"] * p["disks_per_segment"] * p["spacing_m"]
    row = {"id": p["id"], **{k: p[k] for k in PARAMS}, **groups(p)}
    if "error" in rec and "beam_static" not in rec:  # the point function itself failed
        row["point_error"] = rec["error"]
        return row
    ladder = p["ladder"]
    bs, bm = rec.get("beam_static"), rec.get("beam_modes")
    zr = rec.get("zero|rods")
    # the tip sag's best reference: the exact rods model under gravity (nonlinear), else the beam FE
    sref = zr if _ok(zr) else bs
    row["sag_reference"] = "rods" if _ok(zr) else ("beam" if _ok(bs) else None)
    row["ref_sag_mm"] = (float(np.linalg.norm(np.asarray(sref["tip_m"]) - [0, 0, L])) * 1e3) if _ok(sref) else None
    row["beam_sag_mm"] = (float(np.linalg.norm(np.asarray(bs["tip_m"]) - [0, 0, L])) * 1e3) if _ok(bs) else None
    row["beam_vs_rods_sag_pct"] = tip_error_pct(L, bs, zr)
    row["ref_f1_hz"] = bm.get("f1_hz") if _ok(bm) else None
    for n in ladder["sag"]:
        row[f"sag_n{n}_pct"] = tip_error_pct(L, rec.get(f"vp_static_n{n}"), sref)
        row[f"sag_beam_n{n}_pct"] = tip_error_pct(L, rec.get(f"vp_static_n{n}"), bs)
        row[f"sag_n{n}_ok"] = _ok(rec.get(f"vp_static_n{n}"))
    for n in ladder["f1"]:
        m = rec.get(f"vp_modes_n{n}")
        row[f"f1_n{n}_pct"] = (abs(m["f1_hz"] - bm["f1_hz"]) / bm["f1_hz"] * 100.0) if _ok(m) and _ok(bm) else None
        row[f"f1_n{n}_ok"] = _ok(m)
    variants = ["paper_n1"] + [f"coupled_n{n}" for n in ladder["coupled"]]
    ref_ok = all(_ok(rec.get(f"{c}|rods")) for c in ACTUATED_CASES)
    row["rods_converged"] = ref_ok
    row["rods_failed_cases"] = ",".join(c for c in ACTUATED_CASES if not _ok(rec.get(f"{c}|rods")))
    for c in ACTUATED_CASES:
        ref = rec.get(f"{c}|rods")
        row[f"{c}_ref_deflection_mm"] = (
            float(np.linalg.norm(np.asarray(ref["tip_m"]) - [0, 0, L])) * 1e3 if _ok(ref) else None
        )
        for v in variants:
            row[f"{c}|{v}_pct"] = tip_error_pct(L, rec.get(f"{c}|{v}"), ref)
    for v in variants:
        errs = [row[f"{c}|{v}_pct"] for c in ACTUATED_CASES]
        conv = [_ok(rec.get(f"{c}|{v}")) for c in ACTUATED_CASES if f"{c}|{v}" in rec]
        row[f"act_{v}_converged"] = all(conv) if conv else None
        # worst over the three actuated cases; None when any case lacks a number
        row[f"act_{v}_pct"] = max(errs) if ref_ok and all(e is not None for e in errs) else None
    # smallest coupled subsegment count meeting tol on every actuated case (per case the
    # smallest level of the ladder that meets it; the design needs the largest of those)
    row["min_n_coupled"] = None
    row["coupled_failed"] = any(f"{c}|coupled_n1" in rec and not _ok(rec[f"{c}|coupled_n1"]) for c in ACTUATED_CASES)
    row["paper_failed"] = any(f"{c}|paper_n1" in rec and not _ok(rec[f"{c}|paper_n1"]) for c in ACTUATED_CASES)
    if ref_ok:
        need: list = []
        for c in ACTUATED_CASES:
            ok_n = [
                n
                for n in ladder["coupled"]
                if row.get(f"{c}|coupled_n{n}_pct") is not None and row[f"{c}|coupled_n{n}_pct"] <= tol
            ]
            need.append(min(ok_n) if ok_n else None)
            row[f"{c}_min_n_coupled"] = need[-1]
        row["min_n_coupled"] = None if any(x is None for x in need) else max(need)
        row["coupled_stalled"] = ",".join(c for c in ACTUATED_CASES if f"{c}|coupled_stalled" in rec)
        # the finest level computed in every case: its worst error (the best the ladder did)
        row["act_coupled_best_pct"] = max(
            (
                min(
                    (
                        row[f"{c}|coupled_n{n}_pct"]
                        for n in ladder["coupled"]
                        if row.get(f"{c}|coupled_n{n}_pct") is not None
                    ),
                    default=math.inf,
                )
                for c in ACTUATED_CASES
            ),
            default=None,
        )
    row["min_n_sag"] = next(
        (n for n in ladder["sag"] if row[f"sag_n{n}_pct"] is not None and row[f"sag_n{n}_pct"] <= tol), None
    )
    # times (s) and speed ratios (reference / VP at n = 1)
    t_rods = sum(rec[f"{c}|rods"]["wall_time_s"] for c in ACTUATED_CASES if f"{c}|rods" in rec)
    t_cpl = sum(rec[f"{c}|coupled_n1"]["wall_time_s"] for c in ACTUATED_CASES if f"{c}|coupled_n1" in rec)
    t_pap = sum(rec[f"{c}|paper_n1"]["wall_time_s"] for c in ACTUATED_CASES if f"{c}|paper_n1" in rec)
    row.update(
        {
            "time_rods_s": t_rods,
            "time_coupled_n1_s": t_cpl,
            "time_paper_n1_s": t_pap,
            "time_beam_static_s": (bs or {}).get("wall_time_s"),
            "time_beam_modes_s": (bm or {}).get("wall_time_s"),
            "time_vp_static_n1_s": (rec.get("vp_static_n1") or {}).get("wall_time_s"),
            "time_vp_modes_n1_s": (rec.get("vp_modes_n1") or {}).get("wall_time_s"),
            "time_point_s": rec.get("point_wall_time_s"),
        }
    )
    row["speed_ratio_actuated"] = t_rods / t_cpl if t_cpl > 0 else None
    row["speed_ratio_paper"] = t_rods / t_pap if t_pap > 0 else None
    vs, vm = row["time_vp_static_n1_s"], row["time_vp_modes_n1_s"]
    row["time_rods_zero_s"] = (zr or {}).get("wall_time_s")
    row["speed_ratio_sag"] = row["time_beam_static_s"] / vs if vs and row["time_beam_static_s"] else None
    row["speed_ratio_sag_rods"] = row["time_rods_zero_s"] / vs if vs and row["time_rods_zero_s"] else None
    row["speed_ratio_f1"] = row["time_beam_modes_s"] / vm if vm and row["time_beam_modes_s"] else None
    if trib and "error" not in trib:
        for n in (1, 4):
            row[f"trib_sag_n{n}_pct"] = tip_error_pct(L, trib.get(f"vp_static_n{n}"), sref)
        tm = trib.get("vp_modes_n1")
        row["trib_f1_n1_pct"] = (abs(tm["f1_hz"] - bm["f1_hz"]) / bm["f1_hz"] * 100.0) if _ok(tm) and _ok(bm) else None
        errs = [tip_error_pct(L, trib.get(f"{c}|coupled_n1"), rec.get(f"{c}|rods")) for c in ACTUATED_CASES]
        for c, e in zip(ACTUATED_CASES, errs):
            row[f"{c}|trib_coupled_n1_pct"] = e
        need = []
        for c in ACTUATED_CASES:
            ok_n = [
                n
                for n in ladder["coupled"]
                if (e := tip_error_pct(L, trib.get(f"{c}|coupled_n{n}"), rec.get(f"{c}|rods"))) is not None and e <= tol
            ]
            need.append(min(ok_n) if ok_n else None)
        row["min_n_trib"] = None if (not ref_ok or any(x is None for x in need)) else max(need)
        row["trib_coupled_failed"] = any(not _ok(trib.get(f"{c}|coupled_n1")) for c in ACTUATED_CASES)
        row["act_trib_coupled_n1_pct"] = max(errs) if ref_ok and all(e is not None for e in errs) else None
        t_tr = sum((trib.get(f"{c}|coupled_n1") or {}).get("wall_time_s") or 0 for c in ACTUATED_CASES)
        row["time_trib_coupled_n1_s"] = t_tr
        row["speed_ratio_trib"] = t_rods / t_tr if t_tr > 0 else None
    if solid:
        ss, sm = solid.get("solid_static"), solid.get("solid_modes")
        row["solid_sag_mm"] = (float(np.linalg.norm(np.asarray(ss["tip_m"]) - [0, 0, L])) * 1e3) if _ok(ss) else None
        row["solid_f1_hz"] = sm.get("f1_hz") if _ok(sm) else None
        row["beam_vs_solid_sag_pct"] = tip_error_pct(L, bs, ss)
        row["beam_vs_solid_f1_pct"] = (
            abs(bm["f1_hz"] - sm["f1_hz"]) / sm["f1_hz"] * 100 if _ok(bm) and _ok(sm) else None
        )
        row["vp_vs_solid_sag_pct"] = tip_error_pct(L, rec.get("vp_static_n1"), ss)
        row["vp_vs_solid_f1_pct"] = (
            abs(rec["vp_modes_n1"]["f1_hz"] - sm["f1_hz"]) / sm["f1_hz"] * 100
            if _ok(rec.get("vp_modes_n1")) and _ok(sm)
            else None
        )
        row["time_solid_s"] = ((ss or {}).get("wall_time_s") or 0) + ((sm or {}).get("wall_time_s") or 0)
    if adapt:
        row.update(adaptive_columns(p, rec, adapt, tol))
    return row
