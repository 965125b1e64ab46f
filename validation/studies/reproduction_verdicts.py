"""The reproduction table's rows: each published number beside this suite's answer, with its verdict.

:func:`published_rows` walks :data:`validation.cases.PUBLISHED` and, per record, finds what
this suite computed for it (a design value, a row of another study's table, a grid point of
the reproduction study), the difference, and the verdict with its reason (``reproduced``,
``differs``, ``input``, ``not available``, ``not reproducible``: see
:mod:`validation.studies.reproduction`, which runs the grids and hands their records here).
Comparison only: nothing here solves a model.
"""

from __future__ import annotations

import math

import numpy as np

from validation.cases import PUBLISHED, TABLE3, PublishedNumber
from validation.metrics import paper_percent, percent_to_mm


def _row(p: PublishedNumber, ours, verdict: str, reason: str, scale: float = 1.0, unit: str | None = None) -> dict:
    pv = p.value * scale
    ov = None if ours is None or (isinstance(ours, float) and not math.isfinite(ours)) else float(ours) * scale
    diff = None if ov is None else ov - pv
    rel = None if ov is None or pv == 0 else diff / abs(pv) * 100
    return {
        "key": p.key,
        "quantity": p.quantity,
        "source": p.source,
        "unit": unit or p.unit,
        "paper": pv,
        "ours": ov,
        "difference": diff,
        "difference_pct": rel,
        "verdict": verdict,
        "reason": reason,
    }


def vp_vs_exact_pct(act, case: str, disk: int | None, mu: float) -> tuple[float | None, str]:
    """The paper's VP (its default contact: regularization 1e-3, 1 subsegment) against the exact
    rods reference (free holes) at ``disk``, in the paper's measure |p - p_ref| / |p_ref| x 100
    (at mu if the reference ran with friction, else frictionless), and what was compared."""
    from vp_model import Friction

    from .actuated import VP_DEFAULT, variant_label

    if not case or disk is None or act is None or act.data is None or not act.data.scenes:
        return None, "ours: no actuated cross-validation data"
    lab = variant_label({**VP_DEFAULT, "contact_regularization": Friction().contact_regularization})
    for m in (mu, 0.0):
        ref = act.data.reference.get(f"{case}|9.81|{m}|free") or {}
        vp = act.data.vp.get(f"{case}|9.81|{m}|{lab}") or {}
        if ref.get("converged") and vp.get("converged"):
            p_ref = np.asarray(ref["disk_positions_m"])[disk - 1]
            pct = float(paper_percent(np.asarray(vp["disk_positions_m"])[disk - 1], p_ref)[0])
            why = (
                f"ours = the paper's VP ({lab}) against the exact rods reference (free holes, mu = {m:g}) "
                f"at disk {disk} in the paper's % measure: the model error alone, beside the paper's "
                "model-vs-experiment figure"
            )
            cp = act.data.vp.get(f"{case}|9.81|{m}|VP coupled, free holes, n=1") or {}
            if cp.get("converged"):
                c = float(paper_percent(np.asarray(cp["disk_positions_m"])[disk - 1], p_ref)[0])
                why += f"; the coupled VP (free holes, n = 1): {c:.2f} %"
            return pct, why
    return None, f"ours: case {case} not in the actuated grid of this run (quick grids hold fewer cases)"


def design_inputs(d) -> tuple[dict, dict]:
    """(Table 1 / Sec. 6.6 inputs the design holds, by published key; the disks' radial
    inertias from the geometry, beside the published ones the design holds as an alternative)."""
    from vp_model.contact import Friction
    from vp_model.lumping import Lumping, build_frames

    geo = build_frames(d, 1, Lumping("table1", "geometry", "paper"))
    seg = d.segments
    wire = seg[0].core
    inputs = {
        "table1-mass-P": seg[0].published_disk_mass_kg,
        "table1-mass-D": seg[1].published_disk_mass_kg,
        "table1-J": wire.second_moment_m4,
        "table1-E": wire.material.youngs_modulus_pa,
        "table1-rh": seg[0].hole_radius_m,
        "table1-Ixx-P": seg[0].published_radial_inertia_kg_m2,
        "table1-Ixx-D": seg[1].published_radial_inertia_kg_m2,
        "sec66-L0": seg[0].disk_spacing_m,
        "sec66-d": wire.diameter_m,
        "sec66-length": d.length_m,
        "sec66-disk-d": seg[0].disk.diameter_m,
        "sec66-disk-t": seg[0].disk.thickness_m,
        "sec66-hole-d": seg[0].disk.hole_diameter_m,
    }
    inputs["table1-dsat"] = Friction().d_sat_m_s
    ixx_geo = {
        "table1-Ixx-P": geo.inertia_kg_m2[geo.disk_frames[0], 0],
        "table1-Ixx-D": geo.inertia_kg_m2[geo.disk_frames[-1], 0],
    }
    return inputs, ixx_geo


def published_rows(
    design, *, fric, conv, disc, stab, act, statics: dict, dyn: dict, statics_c: dict, dyn_c: dict, dyn_reason: str
) -> list[dict]:
    """One row per :data:`~validation.cases.PUBLISHED` record: the studies' results (friction,
    convergence, discrepancy, stability, actuated) and the reproduction grids' records by case
    (``statics``/``dyn``: the paper contact; ``statics_c``/``dyn_c``: the coupled contact, tied
    holes; ``dyn_reason``: why the dynamic runs are missing, if they are)."""
    from .speed import reference

    mu = fric.data.mu
    mu_suite = fric.data.mu_suite
    inputs, ixx_geo = design_inputs(design)
    table2 = {row["iteration"]: row for row in fric.tables["table2"]}
    fits = {r["fitted_to"]: r for r in fric.tables["mu_fit"]}
    wf = disc.tables["waterfall"]
    lim = conv.data.limits
    ref_name, ref_vals = reference(conv)
    fe_name = ref_name if ref_name.startswith("solid") else "beam, rods sliding (converged)"
    fe_f1 = ref_vals["f1_hz"]
    tension_ok = [r for r in stab.tables["tension_sweep"] if r["converged"]]
    rows = []
    for p in PUBLISHED:
        k = p.key
        if p.kind == "input" and k in inputs:
            ours = inputs[k]
            if k in ixx_geo:
                rows.append(
                    _row(
                        p,
                        ours,
                        "input",
                        f"held by the design as a named alternative; the geometry gives "
                        f"{ixx_geo[k]:.3e} kg m^2 ({p.value / ixx_geo[k]:.0f}x smaller), the default",
                    )
                )
            else:
                ok = abs(ours - p.value) <= 1e-3 * abs(p.value)
                rows.append(
                    _row(
                        p,
                        ours,
                        "input" if ok else "differs",
                        "design value" + ("" if ok else " differs from the paper"),
                    )
                )
        elif k == "sec62-max-tension":
            tmax = max((r["tension_n"] for r in tension_ok), default=math.nan)
            rows.append(
                _row(
                    p,
                    30.0,
                    "input",
                    f"tension range of the cases; the static solve converges up to {tmax:g} N in the stability sweep",
                )
            )
        elif k.startswith("table2-"):
            col, it = k.split("-")[1], p.index
            other = "T22" if col == "T11" else "T11"
            ours = table2[it][f"fitted_{col}_pct"]
            pred = table2[it][f"predicted_{col}_pct"]
            ratio = ours / p.value if ours and p.value else math.nan
            ok = np.isfinite(ratio) and 0.5 <= ratio <= 2.0
            rows.append(
                _row(
                    p,
                    ours,
                    "reproduced" if ok else "differs",
                    f"mu = {mu[col]:.3g} fitted to this column (x{ratio:.2g}); with mu fitted to {other} "
                    f"({mu[other]:.3g}) the prediction is {pred:.3g} %",
                )
            )
        elif k == "sec62-iterations":
            n = fits["T11"]["iterations_below_1pct_T11"]
            rows.append(
                _row(
                    p,
                    n,
                    "reproduced" if n <= 6 else "differs",
                    f"first iteration below 1 % for T_1-1 at the fitted mu {mu['T11']:.3g}; six iterations "
                    "are enough here too",
                )
            )
        elif k == "sec61-beta0":
            allok = all(r["converged"] and r["tip_change_mm"] < 1e-6 for r in stab.tables["straight_starts"])
            rows.append(
                _row(
                    p,
                    0.0,
                    "reproduced" if allok else "differs",
                    "not needed: the kinematics are exact at k = 0; starts at 0, 1e-12, 1e-6 and -0.001 1/m "
                    + ("all reach the same equilibrium" if allok else "do NOT all agree (stability study)"),
                )
            )
        elif p.kind == "oscillation":
            z = statics["zero-actuation"]
            tip_x = float(np.asarray(z["disk_positions_m"])[-1, 0])
            if "zero-actuation" in dyn and "tip_x_p2p_m" in dyn["zero-actuation"]:
                r = dyn["zero-actuation"]
                ours = r["tip_x_p2p_m"] if k == "fig8-tip-p2p" else r["tip_x_mean_m"]
                src = "VP dynamics, 2.56 s from straight, frictionless"
            else:
                ours = 2 * abs(tip_x) if k == "fig8-tip-p2p" else tip_x
                src = (
                    "linear estimate from the static sag (released from straight, undamped: peak to peak = "
                    f"2 x sag, centre = static tip); VP dynamics: {dyn_reason}"
                )
            rel = abs(ours - p.value) / abs(p.value) * 100
            zc = dyn_c.get("zero-actuation") or {}
            if "tip_x_p2p_m" in zc:  # the coupled contact (tied holes): the rods elastic, no tension
                oc = zc["tip_x_p2p_m"] if k == "fig8-tip-p2p" else zc["tip_x_mean_m"]
                src += f"; the coupled contact (tied holes): {oc * 1e3:.3f} mm"
            rows.append(
                _row(p, ours, "reproduced" if rel <= 5 else "differs", f"{src}; {rel:.1f} % off", scale=1e3, unit="mm")
            )
        elif p.kind == "dynamic-vs-static":
            case = p.case
            st = np.asarray(statics[case]["disk_positions_m"])
            if k == "table3-mm":
                mm = percent_to_mm(TABLE3[-1], float(np.linalg.norm(st[-1])))
                rows.append(
                    _row(
                        p,
                        mm / 1e3,
                        "reproduced" if abs(mm - 5.3) < 0.15 else "differs",
                        f"2.2165 % of our disk 8's distance from the base ({np.linalg.norm(st[-1]) * 1e3:.1f} mm)"
                        " in the paper's measure",
                        scale=1e3,
                        unit="mm",
                    )
                )
                continue
            if case in dyn and "steady_m" in dyn[case]:
                err = paper_percent(np.asarray(dyn[case]["steady_m"]), st)
                ours = float(err[p.index - 1]) if p.key.startswith("table3") else float(np.max(err))
                why = (
                    "mean of the last half of a 2.56 s VP dynamic run vs the static equilibrium "
                    "(the dynamic model's friction vanishes at rest, so it settles where friction "
                    "does not hold it)"
                )
                dc, sc = dyn_c.get(case) or {}, statics_c.get(case) or {}
                if "steady_m" in dc and sc.get("disk_positions_m") is not None:
                    errc = paper_percent(np.asarray(dc["steady_m"]), np.asarray(sc["disk_positions_m"]))
                    oc = float(errc[p.index - 1]) if p.key.startswith("table3") else float(np.max(errc))
                    why += f"; the coupled contact (tied holes, same friction and run): {oc:.4f} %"
                rows.append(
                    _row(p, ours, "reproduced" if abs(ours - p.value) <= max(0.5 * p.value, 0.05) else "differs", why)
                )
            else:
                rows.append(_row(p, None, "not available", f"needs VP dynamics: {dyn_reason}"))
        elif k == "sec65-vp-vs-fea":
            vp = np.asarray(statics["zero-actuation"]["disk_positions_m"])
            fe_pts = [
                r
                for r in conv.data.raw
                if r.get("family") == ("solid" if fe_name.startswith("solid") else "beam-sliding")
            ]
            fe = np.asarray(sorted(fe_pts, key=lambda r: r["h_m"])[0]["disk_positions_m"])
            err = paper_percent(vp, fe)
            defl = np.linalg.norm(fe[-1, :2])
            rows.append(
                _row(
                    p,
                    float(np.max(err)),
                    "reproduced" if abs(np.max(err) - p.value) <= 0.15 else "differs",
                    f"VP as built vs {fe_name}: max {np.max(err):.3f} % = "
                    f"{np.max(np.linalg.norm(vp - fe, axis=1)) * 1e3:.3f} mm = "
                    f"{np.linalg.norm(vp[-1] - fe[-1]) / defl * 100:.1f} % of the tip deflection",
                )
            )
        elif k == "sec65-f1-vp":
            ours = wf[1]["f1_hz"]
            rows.append(
                _row(
                    p,
                    ours,
                    "reproduced" if abs(ours - p.value) <= 0.2 else "differs",
                    f"{wf[1]['assumption']} ({wf[1]['note']}); eigenvalue {wf[2]['f1_hz']:.3f} Hz; "
                    "see the discrepancy budget",
                )
            )
        elif k == "sec65-f1-fea":
            extra = ""
            if "solid" in lim and not fe_name.startswith("solid"):
                from .convergence import trusted

                extra = f"; solid: {trusted(conv, 'solid', 'f1_hz')[1]}"
            rows.append(
                _row(
                    p,
                    fe_f1,
                    "reproduced" if abs(fe_f1 - p.value) <= 0.2 else "differs",
                    f"{fe_name} eigenvalue; the published value is an FFT answer (+-0.2 Hz); see the "
                    "discrepancy budget" + extra,
                )
            )
        elif k == "sec65-fea-elements":
            el = [r for r in wf if "COMSOL-like" in r["assumption"]]
            rows.append(
                _row(
                    p,
                    None,
                    "not available" if not el else "input",
                    "COMSOL mesh size; our COMSOL-like mesh: "
                    + (el[0]["assumption"] if el else "needs the solid model (skipped)"),
                )
            )
        elif k in ("sec44-coords", "sec65-states"):
            n1 = [r for r in conv.data.raw if r.get("family") == "vp" and r["level"] == 1][0]["dofs_modes"]
            ours = n1 if k == "sec44-coords" else 2 * n1
            rows.append(
                _row(
                    p,
                    ours,
                    "reproduced" if ours == p.value else "differs",
                    "2 curvatures per subsegment x 8 subsegments"
                    + ("" if k == "sec44-coords" else ", doubled for the rates"),
                )
            )
        elif p.kind == "experiment":
            extra = ""
            if p.case in statics:
                tip = np.asarray(statics[p.case]["disk_positions_m"])[-1] * 1e3
                extra = f"; our VP static tip for the case: x = {tip[0]:.1f} mm, z = {tip[2]:.1f} mm"
            ours, why = vp_vs_exact_pct(act, p.case, p.index, mu_suite)
            rows.append(
                _row(p, ours, "not reproducible", "measured shapes were only in the lost figures; " + why + extra)
            )
        else:
            rows.append(_row(p, None, "not available", "no comparison implemented"))
    return rows
