"""The reproduction table's rows: each published number beside this suite's answer, with its verdict.

:func:`published_rows` walks :data:`validation.cases.PUBLISHED` and, per record, finds what
this suite computed for it (a design value, a row of another study's table, a grid point of
the reproduction study), the difference, and the verdict with its reason (see
:mod:`validation.studies.reproduction`, which runs the grids and hands their records here).
Comparison only: nothing here solves a model, and no "ours" is computed from a published number
(``tests/test_rel24_reproduction.py`` changes every published value and checks that no "ours" moves).

Every compared row states its ``tolerance`` (the published precision: half a unit in the last
printed digit, :attr:`~validation.cases.PublishedNumber.resolution`; for an FFT answer half a bin
of the 2.56 s record plus the printed digit) and its ``uncertainty`` (how far our own number is
known: for a dynamic steady state, how far it moves between the whole record and its second half),
and :func:`judge` gives the verdict from the two intervals paper +- tolerance and ours +- uncertainty:
``reproduced`` (ours inside the paper's), ``differs`` (disjoint) or ``inconclusive`` (overlapping:
our own number is not known well enough to decide).
"""

from __future__ import annotations

import math

import numpy as np

from validation.cases import PAPER_FFT_RECORD_S, PUBLISHED, STATIC_CASES, PublishedNumber
from validation.metrics import paper_percent

from .actuated import LUMPING as ACTUATED_LUMPING

#: every verdict a row can carry
VERDICTS = ("reproduced", "differs", "inconclusive", "input", "not available", "not reproducible")
PRECISION = "published precision (half a unit in the last printed digit)"
#: the VP as the paper built it (the reproduction grids' and the discrepancy budget's first step):
#: Lumping(mass, inertia, wire) of Table 1's masses and printed radial inertia, the paper's wire
VP_AS_BUILT = ("table1", "table1", "paper")


def _label(lumping) -> str:
    """A row's ``lumping`` text: the preset's name or mass/inertia/wire, of a Lumping, its three fields
    or a preset's name."""
    from vp_model.lumping import Lumping

    if isinstance(lumping, str):
        return Lumping.named(lumping).label
    return (lumping if isinstance(lumping, Lumping) else Lumping(*lumping)).label


def judge(ours: float, paper: float, tolerance: float, uncertainty: float = 0.0) -> str:
    """``reproduced`` if |ours - paper| + uncertainty <= tolerance (ours +- uncertainty inside
    paper +- tolerance), ``differs`` if |ours - paper| > tolerance + uncertainty (disjoint), else
    ``inconclusive``."""
    d = abs(float(ours) - float(paper))
    if d + uncertainty <= tolerance:
        return "reproduced"
    return "differs" if d > tolerance + uncertainty else "inconclusive"


def _row(
    p: PublishedNumber,
    ours,
    verdict: str,
    reason: str,
    scale=1.0,
    unit=None,
    tol=None,
    unc=None,
    basis="",
    lumping=None,
):
    """A row; ``lumping``: the VP lumping of ours (see :func:`_label`), None if ours is no VP number."""
    pv = p.value * scale
    ov = None if ours is None or (isinstance(ours, float) and not math.isfinite(ours)) else float(ours) * scale
    diff = None if ov is None else ov - pv
    return {
        "key": p.key,
        "quantity": p.quantity,
        "source": p.source,
        "unit": unit or p.unit,
        "paper": pv,
        "ours": ov,
        "difference": diff,
        "difference_pct": None if ov is None or pv == 0 else diff / abs(pv) * 100,
        "tolerance": None if tol is None else tol * scale,
        "uncertainty": None if unc is None else unc * scale,
        "tolerance_basis": basis,
        "lumping": None if lumping is None else _label(lumping),
        "verdict": verdict,
        "reason": reason,
    }


def _compared(p, ours, reason, tol, basis, unc=0.0, scale=1.0, unit=None, lumping=None) -> dict:
    """A row whose verdict is :func:`judge`'s, the numbers it used in its reason."""
    if ours is None or not math.isfinite(float(ours)):
        why = f"{reason}; ours is not a finite number"
        return _row(p, None, "not available", why, scale, unit, tol, None, basis, lumping)
    v = judge(ours, p.value, tol, unc)
    u = "" if (unit or p.unit) == "-" else (unit or p.unit)
    why = f"{reason}; |ours - paper| = {abs(ours - p.value) * scale:.3g} {u} against +-{tol * scale:.3g} {u}"
    why += f" and our uncertainty +-{unc * scale:.3g} {u}" if unc else ""
    return _row(p, ours, v, why, scale, unit, tol, unc, basis, lumping)


def _converged_positions(rec) -> tuple[np.ndarray | None, str]:
    """(disk positions (m) of a converged static grid point, or None with why not)."""
    if not rec:
        return None, "no static solve in this run"
    if "error" in rec or not rec.get("converged") or rec.get("disk_positions_m") is None:
        return (
            None,
            f"the static solve did not converge ({rec.get('error') or rec.get('message') or 'converged = False'})",
        )
    return np.asarray(rec["disk_positions_m"], dtype=float), ""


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
                f"ours = the paper's VP contact ({lab}, lumping {ACTUATED_LUMPING}) against the exact rods reference "
                f"(free holes, mu = {m:g}) "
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
        # the largest tension of the paper's cases this suite runs (N)
        "sec62-max-tension": max(max(c.load.tensions_n.values(), default=0.0) for c in STATIC_CASES.values()),
    }
    inputs["table1-dsat"] = Friction().d_sat_m_s
    ixx_geo = {
        "table1-Ixx-P": geo.inertia_kg_m2[geo.disk_frames[0], 0],
        "table1-Ixx-D": geo.inertia_kg_m2[geo.disk_frames[-1], 0],
    }
    return inputs, ixx_geo


def _dynamic_row(p, statics, dyn, statics_c, dyn_c, dyn_reason, mu) -> dict:
    """Sec. 6.4 / Table 3: the VP dynamic run's steady state against the static equilibrium."""
    st, why_st = _converged_positions(statics.get(p.case))
    r = dyn.get(p.case) or {}
    if st is None:
        return _row(p, None, "not available", f"static equilibrium of {p.case}: {why_st}")
    if "steady_m" not in r:
        why = (
            f"the dynamic run failed: {r.get('error') or r.get('message')}" if r else f"needs VP dynamics: {dyn_reason}"
        )
        return _row(p, None, "not available", why)

    def measure(rec, ref):
        ss, unc_m = np.asarray(rec["steady_m"]), np.asarray(rec["steady_uncertainty_m"])
        err, dist = paper_percent(ss, ref), np.linalg.norm(ref, axis=1)
        i = int(np.argmax(err)) if p.key.startswith("sec64") else p.index - 1
        if p.key == "table3-mm":
            return float(np.linalg.norm(ss[i] - ref[i])), float(unc_m[i])
        return float(err[i]), float(unc_m[i] / dist[i] * 100)

    ours, unc = measure(r, st)
    mm = p.key == "table3-mm"
    why = (
        f"VP dynamic run ({p.case}, {r.get('steady_rule', 'steady state')}) against the static equilibrium "
        f"(paper contact, mu = {mu:.3g}; the dynamic friction vanishes at rest, so the run settles where "
        "friction does not hold it)"
    )
    if r.get("warnings"):
        why += "; the run's warnings: " + "; ".join(r["warnings"])
    if "steady_m" in (dyn_c.get(p.case) or {}):
        sc, _ = _converged_positions(statics_c.get(p.case))
        if sc is not None:
            oc, uc = measure(dyn_c[p.case], sc)
            f = 1e3 if mm else 1.0
            why += f"; the coupled contact (tied holes, same run): {oc * f:.4g} +- {uc * f:.2g}"
    return _compared(p, ours, why, p.resolution, PRECISION, unc, *((1e3, "mm") if mm else (1.0, None)), VP_AS_BUILT)


def _oscillation_row(p, statics, dyn, dyn_c, dyn_reason) -> dict:
    """Fig. 8: the zero-actuation tip oscillation (released from straight, undamped)."""
    r = dyn.get("zero-actuation") or {}
    p2p = p.key == "fig8-tip-p2p"
    if "tip_x_p2p_m" not in r:
        z, _ = _converged_positions(statics.get("zero-actuation"))
        est = "" if z is None else f" (a linear estimate from the static sag, 2 x sag = {2e3 * abs(z[-1, 0]):.3f} mm "
        est += "" if z is None else f"about x = {z[-1, 0] * 1e3:.3f} mm, is not a measurement of the oscillation)"
        why = "the run failed" if r else dyn_reason
        return _row(p, None, "not available", f"needs VP dynamics: {why}{est}", 1e3, "mm")
    ours = r["tip_x_p2p_m"] if p2p else r["tip_x_centre_m"]
    unc = r["tip_x_p2p_sampling_m"] if p2p else r["tip_x_centre_uncertainty_m"]
    src = "VP dynamics, 2.56 s from straight, frictionless: " + (
        "max - min of the tip's x (uncertainty: what sampling misses of the extremes)"
        if p2p
        else "centre of the oscillation of the tip's x (validation.step_response)"
    )
    zc = dyn_c.get("zero-actuation") or {}
    if "tip_x_p2p_m" in zc:
        oc = zc["tip_x_p2p_m"] if p2p else zc["tip_x_centre_m"]
        src += f"; the coupled contact (tied holes): {oc * 1e3:.3f} mm"
    return _compared(p, ours, src, p.resolution, PRECISION, unc, 1e3, "mm", VP_AS_BUILT)


def _fe_rows(p, statics, conv, wf) -> dict:
    """Sec. 6.5: VP vs static FEA, and the two published frequencies (FFT answers)."""
    from .speed import reference

    ref_name, ref_vals = reference(conv)
    fam = "solid" if ref_name.startswith("solid") else "beam-sliding"
    fe_name = ref_name if fam == "solid" else "beam, rods sliding (converged)"
    bin_hz = 1.0 / PAPER_FFT_RECORD_S
    fft_tol, fft_basis = (
        bin_hz / 2 + 2 * p.resolution,
        (
            f"half an FFT bin of the paper's {PAPER_FFT_RECORD_S} s record ({bin_hz / 2:.4f} Hz) + one unit of "
            "the printed 0.01 Hz (9.765625 Hz is printed 9.76)"
        ),
    )
    if p.key == "sec65-vp-vs-fea":
        vp, why = _converged_positions(statics.get("zero-actuation"))
        fe_pts = sorted((r for r in conv.data.raw if r.get("family") == fam), key=lambda r: r["h_m"])
        if vp is None or not fe_pts:
            return _row(p, None, "not available", f"VP zero actuation: {why or 'ok'}; FE points: {len(fe_pts)}")
        errs = [paper_percent(vp, np.asarray(r["disk_positions_m"])) for r in fe_pts[:2]]
        fe = np.asarray(fe_pts[0]["disk_positions_m"])
        unc = abs(float(np.max(errs[0]) - np.max(errs[1]))) if len(errs) > 1 else 0.0
        why = (
            f"VP as built vs {fe_name}, finest mesh: max {np.max(errs[0]):.3f} % = "
            f"{np.max(np.linalg.norm(vp - fe, axis=1)) * 1e3:.3f} mm = "
            f"{np.linalg.norm(vp[-1] - fe[-1]) / np.linalg.norm(fe[-1, :2]) * 100:.1f} % of the tip deflection "
            "(uncertainty: the change from the next coarser FE mesh)"
        )
        return _compared(p, float(np.max(errs[0])), why, p.resolution, PRECISION, unc, lumping=VP_AS_BUILT)
    if p.key == "sec65-f1-vp":
        eig = next((r for r in wf if r["assumption"].startswith("eigenvalue")), None)
        if eig is None or not np.isfinite(eig["f1_hz"]):
            return _row(p, None, "not available", "no VP eigenvalue in the discrepancy budget")
        why = (
            f"eigenvalue of the VP as the paper built it (no bin quantisation); answered the paper's way: "
            f"{wf[1]['f1_hz']:.4f} Hz ({wf[1]['assumption']}, {wf[1]['note']}); see the discrepancy budget"
        )
        return _compared(p, eig["f1_hz"], why, fft_tol, fft_basis, lumping=VP_AS_BUILT)
    fits = {(f["family"], f["quantity"]): f for f in conv.tables.get("fits", [])}
    fit = fits.get((fam, "f1_hz")) or {}
    unc = abs(fit["finest"] - fit["limit"]) if {"finest", "limit"} <= set(fit) else 0.0
    extra = ""
    if "solid" in conv.data.limits and fam != "solid":
        from .convergence import trusted

        extra = f"; solid: {trusted(conv, 'solid', 'f1_hz')[1]}"
    why = (
        f"{fe_name} eigenvalue (uncertainty: its finest mesh against the Richardson limit); see the discrepancy budget"
    )
    return _compared(p, ref_vals["f1_hz"], why + extra, fft_tol, fft_basis, unc)


def published_rows(
    design, *, fric, conv, disc, stab, act, statics: dict, dyn: dict, statics_c: dict, dyn_c: dict, dyn_reason: str
) -> list[dict]:
    """One row per :data:`~validation.cases.PUBLISHED` record: the studies' results (friction,
    convergence, discrepancy, stability, actuated) and the reproduction grids' records by case
    (``statics``/``dyn``: the paper contact; ``statics_c``/``dyn_c``: the coupled contact, tied
    holes; ``dyn_reason``: why the dynamic runs are missing, if they are)."""
    mu = fric.data.mu
    mu_suite = fric.data.mu_suite
    inputs, ixx_geo = design_inputs(design)
    table2 = {row["iteration"]: row for row in fric.tables["table2"]}
    fits = {r["fitted_to"]: r for r in fric.tables["mu_fit"]}
    wf = disc.tables["waterfall"]
    tension_ok = [r for r in stab.tables["tension_sweep"] if r["converged"]]
    rows = []
    for p in PUBLISHED:
        k = p.key
        if p.kind == "input" or k == "sec62-max-tension":
            ours = inputs.get(k)
            if ours is None:
                rows.append(_row(p, None, "not available", "not held by the design"))
                continue
            ok = abs(ours - p.value) <= p.resolution
            why = "design value" + ("" if ok else " differs from the paper beyond its printed precision")
            if k in ixx_geo:
                why = (
                    f"held by the design as a named alternative; the geometry gives {ixx_geo[k]:.3e} kg m^2 "
                    f"({p.value / ixx_geo[k]:.0f}x smaller), the default"
                )
            elif k == "sec62-max-tension":
                tmax = max((r["tension_n"] for r in tension_ok), default=math.nan)
                why = f"largest tension of the paper's cases; the static solve converges up to {tmax:g} N (stability)"
            rows.append(_row(p, ours, "input" if ok else "differs", why, tol=p.resolution, unc=0.0, basis=PRECISION))
        elif k.startswith("table2-"):
            col, it = k.split("-")[1], p.index
            other = "T22" if col == "T11" else "T11"
            pred, fitted = table2[it][f"predicted_{col}_pct"], table2[it][f"fitted_{col}_pct"]
            why = (
                f"mu (lost from Table 1) fitted to the other column, {other} (mu = {mu[other]:.3g}): a prediction "
                f"(x{pred / p.value:.2g}); with mu fitted to this column itself ({mu[col]:.3g}, a fit, not a "
                f"reproduction) {fitted:.3g} % (x{fitted / p.value:.2g}); no single mu fits both columns"
            )
            # the friction study runs the paper's lumping (Lumping.paper())
            rows.append(_compared(p, pred, why, p.resolution, PRECISION + ": three digits", lumping="paper"))
        elif k == "sec62-iterations":
            n = max(int(fits[c][f"iterations_below_1pct_{col}"]) for c in fits for col in ("T11", "T22"))
            at = ", ".join(f"{c}: {fits[c]['mu']:.3g}" for c in fits)
            rows.append(
                _row(
                    p,
                    n,
                    "reproduced" if n <= p.value else "differs",
                    f"the most iterations to reach < 1 % for either case at either fitted mu "
                    f"({at}): six are " + ("enough here too" if n <= p.value else "NOT enough here"),
                    basis="the claim is an upper bound: six iterations reach < 1 %",
                )
            )
        elif k == "sec61-beta0":
            starts = stab.tables["straight_starts"]
            good = [abs(r["beta0_per_m"]) for r in starts if r["converged"] and r["tip_change_mm"] < 1e-6]
            allok = len(good) == len(starts)
            why = (
                "the paper starts at -0.001 1/m to avoid k = 0; this suite's kinematics are exact at k = 0, so ours "
                "is the smallest start that reaches the common equilibrium; starts at 0, 1e-12, 1e-6 and -0.001 1/m "
                + (
                    "all reach it (tip within 1e-6 mm): the paper's offset is not needed"
                    if allok
                    else "do NOT all agree"
                )
            )
            ours = min(good) if good else None
            rows.append(
                _row(p, None, "not available", why)
                if ours is None
                else _compared(p, ours, why, p.resolution, PRECISION)
            )
        elif p.kind == "oscillation":
            rows.append(_oscillation_row(p, statics, dyn, dyn_c, dyn_reason))
        elif p.kind == "dynamic-vs-static":
            rows.append(_dynamic_row(p, statics, dyn, statics_c, dyn_c, dyn_reason, mu_suite))
        elif k in ("sec65-vp-vs-fea", "sec65-f1-vp", "sec65-f1-fea"):
            rows.append(_fe_rows(p, statics, conv, wf))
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
            why = "2 curvatures per subsegment x 8 subsegments" + (
                "" if k == "sec44-coords" else ", doubled for the rates"
            )
            rows.append(_compared(p, ours, why, 0.0, "a count: exact"))
        elif p.kind == "experiment":
            extra = ""
            st, _ = _converged_positions(statics.get(p.case))
            if st is not None:
                extra = f"; our VP static tip for the case: x = {st[-1, 0] * 1e3:.1f} mm, z = {st[-1, 2] * 1e3:.1f} mm"
            ours, why = vp_vs_exact_pct(act, p.case, p.index, mu_suite)
            why = "measured shapes were only in the lost figures; " + why + extra
            rows.append(_row(p, ours, "not reproducible", why, lumping=None if ours is None else ACTUATED_LUMPING))
        else:
            rows.append(_row(p, None, "not available", "no comparison implemented"))
    return rows
