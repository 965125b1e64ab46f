"""Study 5: the 7.81 Hz (VP) vs 9.76 Hz (COMSOL) discrepancy budget.

Start from the VP model as the paper built it and switch one assumption at a time
toward the converged 3D reference, recording f1 (the first bending mode in the gravity
plane) after each switch.  Each step's f1 is measured (a solve of its own); its change is
its f1 minus the previous measured f1, its share of the published 1.95 Hz.  What is left
between the last measured step and 9.76 Hz is the last row, ``kind = "unexplained"``,
``explained = False``: a remainder, never counted among the explained steps (the notes give
the explained sum and the remainder separately).  The chain:

1. VP as built: one arc per spacing, Table 1 masses, Table 1's printed radial inertia,
   wire lumped at the disks (``Lumping("table1", "table1", "paper")``), answered as the
   paper did -- FFT of disk 8's x motion over a 2.56 s free response from straight
   (when VP dynamics exists; otherwise the linearised f1 placed on the 2.56 s FFT grid);
2. eigenvalue instead of the FFT (no bin quantisation);
3. geometric disk inertia instead of Table 1's printed values;
4. masses from geometry and the wire's mass tributary to the frames (none dropped);
5. subsegment refinement (Richardson limit of the VP refinement);
6. the FE beam with the VP's rod assumption (``sliding``), converged;
7. rods ``smeared`` into the core (the solid model's rod representation);
8. shear and rotary inertia (Timoshenko);
9. 3D effects: the solid model, converged (when present);
10. a COMSOL-like coarse mesh (free P2 tetrahedra, when present).

Side branches (not cumulative) show what the FE model's rod coupling alone does
(``bonded``, ``free``, no rods at all).
"""

from __future__ import annotations

import functools
import math

import numpy as np

from validation.cases import PAPER_FFT_RECORD_S, published
from validation.metrics import fft_bin_frequency, fft_bin_width

from . import Context, StudyResult
from .data import DiscrepancyData
from .discrepancy_choices import MESH_LABELS
from .discrepancy_points import point as _point

NAME = "discrepancy"
TITLE = "The 7.81 Hz vs 9.76 Hz discrepancy budget"


VP_FFT = {"kind": "vp-fft", "v": 2}
#: a COMSOL-like mesh: free P2 tetrahedra at coarse settings (validation.bench.solid's COMSOL_LIKE)
COMSOL_LIKE_MESH = {"route": "free", "order": 2, "circumferential": 4, "element_length_m": 3e-3, "disk_size_m": 6e-3}


def run(ctx: Context) -> StudyResult:
    from validation.studies import model_availability

    res = StudyResult(NAME, TITLE)
    av = model_availability("vp", "solid")
    f_vp_pub = published("sec65-f1-vp").value
    f_fea_pub = published("sec65-f1-fea").value
    gap = f_fea_pub - f_vp_pub
    use_dyn = (not ctx.quick) and av["vp"].startswith("available")
    use_solid = (not ctx.quick) and av["solid"].startswith("available")
    pts = [
        {"kind": "vp", "mass": "table1", "inertia": "table1", "wire": "paper"},
        {"kind": "vp", "mass": "table1", "inertia": "geometry", "wire": "paper"},
        {"kind": "vp", "mass": "geometry", "inertia": "geometry", "wire": "tributary"},
        {"kind": "beam", "rods": "sliding", "beam": "euler"},
        {"kind": "beam", "rods": "smeared", "beam": "euler"},
        {"kind": "beam", "rods": "smeared", "beam": "timoshenko"},
        {"kind": "beam", "rods": "bonded", "beam": "euler"},
        {"kind": "beam", "rods": "free", "beam": "euler"},
        {"kind": "beam-norods"},
    ]
    if use_dyn:
        pts.append({"kind": "vp-fft", "v": 2})
    if use_solid:
        # COMSOL-like: free P2 tetrahedra at coarse settings (~9k elements; the paper's "Fine"
        # mesh had 6964), as validation.bench.solid's COMSOL_LIKE
        pts.append({"kind": "solid", "mesh": COMSOL_LIKE_MESH})
    from .discrepancy_budget import budget_table, pair_points, single_points
    from .discrepancy_transient import release_points, transient_table

    pts.append({"kind": "vp-static"})
    if use_solid:
        pts += [{"kind": "mesh-stats", "v": 2, "mesh": m} for m in MESH_LABELS]
    pts += release_points(quick=not use_solid)
    pts += single_points(solid=use_solid)
    point = functools.partial(_point, design=ctx.design)
    rows = ctx.grid(NAME, pts, point, desc="discrepancy", memory_gb=3.0 if use_solid else None)
    singles = [r for r in rows if r["params"].get("kind") == "budget"]
    pairs = pair_points(singles, solid=use_solid)
    rows += (
        ctx.grid(NAME, pairs, point, desc="discrepancy pairs", memory_gb=3.0 if use_solid else None) if pairs else []
    )
    get = {json_key(r["params"]): r for r in rows}

    def f(params) -> float:
        r = get.get(json_key(params), {})
        return r.get("f1_hz", math.nan)

    conv = ctx.need("convergence")
    lim = conv.data.limits
    steps = []
    built = {"kind": "vp", "mass": "table1", "inertia": "table1", "wire": "paper"}
    f_built = f(built)
    df = fft_bin_width(PAPER_FFT_RECORD_S)
    if use_dyn and "f1_hz" in get.get(json_key(VP_FFT), {}):
        r = get[json_key(VP_FFT)]
        steps.append(
            (
                "VP as the paper built it, FFT of a 2.56 s free response (disk 8 x)",
                r["f1_hz"],
                f"VP dynamics, bin {r['bin_hz']:.4f} Hz",
            )
        )
    else:
        steps.append(
            (
                "VP as the paper built it, linearised f1 on the 2.56 s FFT grid",
                fft_bin_frequency(f_built, PAPER_FFT_RECORD_S),
                f"nearest bin of {df:.4f} Hz" + ("" if ctx.quick else f"; VP dynamics: {av['vp dynamics']}"),
            )
        )
    steps.append(("eigenvalue instead of the 2.56 s FFT", f_built, "no bin quantisation"))
    steps.append(
        (
            "disk radial inertia from geometry, not Table 1's printed value",
            f({"kind": "vp", "mass": "table1", "inertia": "geometry", "wire": "paper"}),
            "",
        )
    )
    steps.append(
        (
            "masses from geometry, wire mass tributary to the frames",
            f({"kind": "vp", "mass": "geometry", "inertia": "geometry", "wire": "tributary"}),
            "",
        )
    )
    steps.append(
        ("subsegment refinement (VP Richardson limit)", lim.get("vp", {}).get("f1_hz", math.nan), "order-2 convergence")
    )
    steps.append(
        (
            "FE beam, rods sliding in the holes (the VP's assumption)",
            f({"kind": "beam", "rods": "sliding", "beam": "euler"}),
            "converged Hermite beams",
        )
    )
    steps.append(
        (
            "rods smeared into the core (the solid model's representation)",
            f({"kind": "beam", "rods": "smeared", "beam": "euler"}),
            "",
        )
    )
    steps.append(
        ("shear and rotary inertia (Timoshenko)", f({"kind": "beam", "rods": "smeared", "beam": "timoshenko"}), "")
    )
    if use_solid and np.isfinite(lim.get("solid", {}).get("f1_hz", math.nan)):
        from .convergence import trusted

        v, lab = trusted(conv, "solid", "f1_hz")
        steps.append(("3D effects: solid model, smeared rods, structured P2", v, lab))
        r = get.get(json_key({"kind": "solid", "mesh": COMSOL_LIKE_MESH}), {})
        if "f1_hz" in r:
            steps.append((f"COMSOL-like mesh: free P2 tetrahedra ({r.get('elements')} elements)", r["f1_hz"], ""))
        else:
            res.skipped.append(f"COMSOL-like mesh: {r.get('error', 'not computed')}")
    else:
        why = (
            "skipped in --quick"
            if ctx.quick
            else av["solid"]
            if not av["solid"].startswith("available")
            else "solid refinement did not give a limit"
        )
        res.skipped.append(f"3D effects and COMSOL-like mesh steps: {why}")
    # the paper's FEA procedure (Sec. 6.5): release under gravity, FFT of the disks' x motion
    tr_rows = [r for r in rows if r["params"].get("kind") == "release"]
    res.tables["transient"] = transient_table(tr_rows, ctx.design.n_disks)
    proc = {"kind": "release", "model": "solid", "mesh": "comsol-like", "method": "modal"}
    if not use_solid:
        proc = {"kind": "release", "model": "beam", "method": "modal"}
    r = get.get(json_key(proc), {})
    tip = next((x for x in r.get("rows", []) if x["disk"] == ctx.design.n_disks), None)
    if tip is not None:
        what = "the COMSOL-like solid" if use_solid else "the FE beam (rods sliding)"
        steps.append(
            (
                f"the paper's FEA procedure: FFT of {what}'s 2.56 s release under gravity (disk 8 x)",
                tip["fft_peak_hz"],
                f"transient: peak bin {tip['fft_bin_index']}, refined {tip['fft_refined_hz']:.3f} Hz "
                f"(eigenvalue {r['f1_eigen_hz']:.3f} Hz)",
            )
        )
    else:
        res.skipped.append(f"transient procedure step: {r.get('error', 'not computed')}")
    # the inverse budget: every enumerated choice alone and in pairs
    b_rows = [r for r in rows if r["params"].get("kind") == "budget"]
    vp_rec = get.get(json_key({"kind": "vp-static"}), {})
    vp_pos = np.asarray(vp_rec["disk_positions_m"]) if "disk_positions_m" in vp_rec else None
    target_pct = published("sec65-vp-vs-fea").value
    static_tol = (
        abs(vp_pos[-1, 0] - published("fig8-tip-mean").value) / float(np.linalg.norm(vp_pos[-1])) * 100
        if vp_pos is not None
        else math.nan
    )
    budget = budget_table(b_rows, vp_pos, target_pct, static_tol)
    res.tables["inverse_budget"] = budget
    meshes = [
        {"mesh": m, "description": MESH_LABELS[m], **{k: v for k, v in r.items() if k not in ("params", "mesh_params")}}
        for m in MESH_LABELS
        for r in [get.get(json_key({"kind": "mesh-stats", "v": 2, "mesh": m}))]
        if r is not None
    ]
    if meshes:
        res.tables["meshes"] = meshes
    ranked = sorted((b for b in budget if b["plausibility_rank"]), key=lambda b: b["plausibility_rank"])
    consistent = [
        {
            "rank": b["plausibility_rank"],
            "model": b["model"],
            "mesh": b["mesh"],
            "choice": b["choice"],
            "f1_hz": b["f1_hz"],
            "fft_bin_hz": b["fft_bin_hz"],
            "fft_refined_hz": b["fft_refined_hz"],
            "static_error_pct": b["static_error_pct"],
            "reproduces_static": b["reproduces_static"],
            "prior": b["prior"],
            "why_plausible": b["prior_reason"],
            "ranked_by": "reproduces the static 0.2958 %, then prior (1 likely .. 3 unlikely), singles before pairs, "
            "then |f1 - 9.7656 Hz|",
        }
        for b in ranked
    ]
    if consistent:  # an empty table is no table (the quick run's beam rows never land in the bin)
        res.tables["consistent_choices"] = consistent
    best = ranked[0] if ranked else None
    target_f = 25 / PAPER_FFT_RECORD_S
    if best is not None:
        bp = next(r["params"] for r in b_rows if "+".join(r["params"]["choices"]) == best["keys"])
        rel_p = {
            "kind": "release",
            "model": bp["model"],
            "method": "modal",
            "choices": list(bp["choices"]),
            "changes": bp.get("changes", {}),
            **({"mesh": bp["mesh"]} if bp["model"] == "solid" else {}),
        }
        rb = ctx.grid(NAME, [rel_p], point, desc="discrepancy best choice")[0]
        tip_b = next((x for x in rb.get("rows", []) if x["disk"] == ctx.design.n_disks), None)
        lost = (
            " (its prestress is not in the transient: the release runs the unstressed model)"
            if "prestress" in best["keys"]
            else ""
        )
        if tip_b is not None:
            steps.append(
                (
                    f"the most plausible enumerated choice in the published bin: {best['model']}, {best['choice']}; "
                    "FFT of its release",
                    tip_b["fft_peak_hz"],
                    f"eigenvalue {best['f1_hz']:.3f} Hz, transient peak bin {tip_b['fft_bin_index']}, refined "
                    f"{tip_b['fft_refined_hz']:.3f} Hz{lost}",
                )
            )
            tr_rows.append(rb)
            res.tables["transient"] = transient_table(tr_rows, ctx.design.n_disks)
        else:
            res.skipped.append(f"release of the most plausible choice: {rb.get('error', 'not computed')}")
    finite = [b for b in budget if np.isfinite(b["f1_hz"])]
    nearest = min(finite, key=lambda b: abs(b["f1_hz"] - target_f), default=None)
    table = [
        {
            "step": 0,
            "assumption": "published VP answer (Sec. 6.5, FFT)",
            "f1_hz": f_vp_pub,
            "change_hz": 0.0,
            "share_of_gap_pct": 0.0,
            "cumulative_hz": f_vp_pub,
            "kind": "published",
            "explained": False,
            "note": "20 bins of 1/2.56 s",
        }
    ]
    prev = f_vp_pub
    for i, (name, val, note) in enumerate(steps, start=1):
        # each step is its own measurement: its change is its f1 minus the previous measured f1
        d = val - prev if np.isfinite(val) else math.nan
        table.append(
            {
                "step": i,
                "assumption": name,
                "f1_hz": val,
                "change_hz": d,
                "share_of_gap_pct": d / gap * 100 if np.isfinite(d) else math.nan,
                "cumulative_hz": val,
                "kind": "measured" if np.isfinite(val) else "not computed",
                "explained": bool(np.isfinite(val)),
                "note": note,
            }
        )
        if np.isfinite(val):
            prev = val
    explained = sum(r["change_hz"] for r in table if r["explained"])
    rem = f_fea_pub - prev
    table.append(
        {
            "step": len(steps) + 1,
            "assumption": "unexplained: remainder to the published COMSOL 9.76 Hz",
            "f1_hz": f_fea_pub,
            "change_hz": rem,
            "share_of_gap_pct": rem / gap * 100,
            "cumulative_hz": f_fea_pub,
            "kind": "unexplained",
            "explained": False,
            "note": "no step measures it (not a modelling assumption); the published FEA is itself an FFT "
            "answer: +-0.2 Hz (25 bins of 1/2.56 s)",
        }
    )
    if not table[1]["assumption"].startswith("VP as the paper built it, FFT"):  # no dynamics: not a measurement
        table[1]["kind"] = "derived: step 2's eigenvalue placed on the 2.56 s FFT grid"
    res.tables["waterfall"] = table
    side = []
    for label, params in (
        ("rods sliding", {"kind": "beam", "rods": "sliding", "beam": "euler"}),
        ("rods smeared", {"kind": "beam", "rods": "smeared", "beam": "euler"}),
        ("rods bonded to every disk", {"kind": "beam", "rods": "bonded", "beam": "euler"}),
        ("rods free between base and end disk", {"kind": "beam", "rods": "free", "beam": "euler"}),
        ("no rods (core and disks only)", {"kind": "beam-norods"}),
    ):
        side.append({"fe_rod_coupling": label, "f1_hz": f(params), "vs_published_fea_hz": f(params) - f_fea_pub})
    res.tables["rod_coupling_alternatives"] = side
    spectra = {}
    vpf = get.get(json_key(VP_FFT), {})
    if "spectra" in vpf:
        spectra["VP as the paper built it"] = vpf["spectra"]
    short = {
        "converged": "converged",
        "comsol-like": "P2, 8767 el.",
        "fine-p2": "P2, 7439 el.",
        "fine-p1": "P1, 7439 el.",
    }
    for tr in tr_rows:
        tp = tr["params"]
        if "spectra" not in tr or tp.get("method") != "modal" or tp.get("rayleigh") or tp.get("mesh") == "fine-p2":
            continue
        lab = f"solid, {short.get(tp.get('mesh'), tp.get('mesh'))}" if tp["model"] == "solid" else "beam, rods sliding"
        if tp.get("choices"):
            lab += " + " + " + ".join(c for c in tp["choices"] if not c.startswith("mesh-"))
        spectra[lab] = tr["spectra"]
    if best is not None:
        verdict = (
            f"{len(ranked)} of {len(budget)} measured variants land in the published bin; the most plausible: "
            f"{best['model']}, {best['choice']} (f1 {best['f1_hz']:.3f} Hz"
            + (
                ", reproduces the static 0.2958 %"
                if best["reproduces_static"]
                else f", static {best['static_error_pct']:.3f} % vs 0.2958 %"
            )
            + ")"
        )
    elif nearest is not None:
        verdict = (
            f"none of the {len(budget)} measured variants lands in the published bin 9.57-9.96 Hz; nearest: "
            f"{nearest['model']}, {nearest['choice']} at {nearest['f1_hz']:.3f} Hz"
        )
    else:
        verdict = "the inverse budget was not computed"
    static_hits = [b for b in budget if b["reproduces_static"]]
    res.notes.append("Verdict (the published 9.76 Hz): " + verdict + ".")
    res.notes.append(
        f"Static comparison (Sec. 6.5, VP vs static FEA {target_pct} % max disk error): the VP as built against each "
        f"variant; {len(static_hits)} of {len(budget)} reproduce it within {static_tol:.3f} % (our VP rebuild's own "
        "distance from the paper's 4.74 mm tip centre)"
        + (
            ": " + "; ".join(f"{b['model']}, {b['choice']} ({b['static_error_pct']:.3f} %)" for b in static_hits[:6])
            if static_hits
            else ""
        )
        + "."
    )
    res.data = DiscrepancyData(
        gap_hz=gap,
        published_vp_hz=f_vp_pub,
        published_fea_hz=f_fea_pub,
        remaining_hz=rem,
        spectra=spectra,
        verdict=verdict,
    )
    first = table[1]["f1_hz"]
    res.notes.append(
        f"Our VP model as the paper built it gives {first:.3f} Hz where the paper printed 7.81 Hz: "
        f"{first - f_vp_pub:+.3f} Hz of the budget is a difference between our rebuild and the paper's own VP "
        "run (about one 0.39 Hz FFT bin), not a modelling assumption."
    )
    res.notes.append(
        f"Explained by the {sum(r['explained'] for r in table)} steps computed here: {explained:+.3f} Hz "
        f"({explained / gap * 100:.0f} % of the {gap:.2f} Hz gap, their rebuild step included); left "
        f"unexplained: {rem:+.3f} Hz ({rem / gap * 100:.0f} %), reported as a remainder, not as a step; "
        "the published FEA answer carries +-0.2 Hz of FFT resolution itself."
    )
    return res


def json_key(p: dict) -> str:
    import json

    return json.dumps(p, sort_keys=True)
