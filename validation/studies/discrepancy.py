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
from validation.metrics import fft_bin_frequency, fft_bin_width, fft_peak

from . import Context, StudyResult
from .data import DiscrepancyData

NAME = "discrepancy"
TITLE = "The 7.81 Hz vs 9.76 Hz discrepancy budget"


#: a COMSOL-like mesh: free P2 tetrahedra at coarse settings (validation.bench.solid's COMSOL_LIKE)
COMSOL_LIKE_MESH = {"route": "free", "order": 2, "circumferential": 4, "element_length_m": 3e-3, "disk_size_m": 6e-3}


def _vp_f1(design, mass: str, inertia: str, wire: str, n: int = 1) -> dict:
    from vp_model.lumping import Lumping

    from validation.registry import get_model

    from .convergence import bending_x

    m = get_model("vp").solve_modes(
        design, None, 8, contact="paper", subsegments=n, lumping=Lumping(mass, inertia, wire)
    )
    return {"f1_hz": bending_x(m, 1)[0], "dofs": m.dofs}


def _vp_fft(design) -> dict:
    from vp_model.loadcase import LoadCase
    from vp_model.lumping import Lumping

    from validation.registry import get_model

    rec = get_model("vp").simulate(
        design,
        LoadCase(),
        PAPER_FFT_RECORD_S + 0.01,
        start="straight",
        lumping=Lumping("table1", "table1", "paper"),
        method="RK45",
        contact="paper",
    )
    t = rec.t
    keep = t < PAPER_FFT_RECORD_S - 1e-9
    f, df = fft_peak(t[keep], rec.disk_positions_m[keep, -1, 0])
    return {
        "f1_hz": f,
        "bin_hz": df,
        "record_s": float(np.sum(keep) * np.mean(np.diff(t))),
        "wall_time_s": rec.wall_time_s,
        "success": rec.success,
    }


def _beam_f1(design, **opt) -> dict:
    from validation.registry import get_model

    from .convergence import bending_x

    m = get_model("beam").solve_modes(design, None, 10, **opt)
    return {"f1_hz": bending_x(m, 1)[0], "dofs": m.dofs}


def _solid_f1(design, **mesh) -> dict:
    from meshes.params import MeshParams

    from validation.registry import get_model

    from .convergence import bending_x

    m = get_model("solid").solve_modes(design, None, 4, mesh=MeshParams(**mesh))
    return {"f1_hz": bending_x(m, 1)[0], "dofs": m.dofs, "elements": m.details.get("elements")}


def _point(p: dict, design) -> dict:
    k = p["kind"]
    if k == "vp":
        return _vp_f1(design, p["mass"], p["inertia"], p["wire"], p.get("n", 1))
    if k == "vp-fft":
        return _vp_fft(design)
    if k == "beam":
        return _beam_f1(design, rods=p["rods"], beam=p["beam"], elements_per_spacing=4)
    if k == "beam-norods":
        return _beam_f1(design.with_segments(n_rods=0), rods="sliding", beam="euler", elements_per_spacing=4)
    if k == "solid":
        return _solid_f1(design, **p["mesh"])
    raise KeyError(k)


def run(ctx: Context) -> StudyResult:
    from validation.registry import availability

    res = StudyResult(NAME, TITLE)
    av = availability()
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
        pts.append({"kind": "vp-fft"})
    if use_solid:
        # COMSOL-like: free P2 tetrahedra at coarse settings (~9k elements; the paper's "Fine"
        # mesh had 6964), as validation.bench.solid's COMSOL_LIKE
        pts.append({"kind": "solid", "mesh": COMSOL_LIKE_MESH})
    rows = ctx.grid(NAME, pts, functools.partial(_point, design=ctx.design), desc="discrepancy")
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
    if use_dyn and "f1_hz" in get.get(json_key({"kind": "vp-fft"}), {}):
        r = get[json_key({"kind": "vp-fft"})]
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
    res.data = DiscrepancyData(gap_hz=gap, published_vp_hz=f_vp_pub, published_fea_hz=f_fea_pub, remaining_hz=rem)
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
