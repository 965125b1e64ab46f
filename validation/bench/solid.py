"""Speed and size of the 3D solid model (a benchmark, not a test).

``python -m validation.bench solid [--quick] [--json FILE] [--rods smeared|bonded]``
``python -m validation.bench solid --cholesky [--repeats R] [--quick]``

``--cholesky`` measures the shift-invert modal solve (factorisation of K - sigma M plus
the Lanczos iteration) with SuperLU against the sparse Cholesky (CHOLMOD) on the
convergence study's meshes (h = 6, 3, 1.5 mm with N = 6, 12, 24): the matrices are
assembled once per mesh and saved, then every solve runs in its own child process that
loads them, so its peak RSS (getrusage) is the solve's own plus the loaded matrices
(reported separately); the two solvers alternate, repeated, and the medians are shown.

Each configuration runs in its own child process (so its peak memory is its own) and
reports DOFs, elements, mesh / assembly / eigen-solve times, peak RSS and f1..f6 of the
prototype.  The converged f1 is estimated from three separable refinement series
(element length along the wires, elements around them, disk size), each extrapolated
(Richardson with the fitted order; see the comment in ``main`` on why the h and N limits
are averaged, not added); the target is f1 within 0.5 % of that value in under
60 s and 4 GiB.  One COMSOL-like configuration (free P2 tetrahedra, about 7000 elements,
like the paper's "Fine" mesh with 6964) is measured against it.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import time

from validation.bench.solid_cholesky import (
    CHOL_HEADER,
    CHOLESKY_MESHES,
    cholesky_main,
    cholesky_table,
    eigen_child,
    save_system,
)

__all__ = [
    "CANDIDATE",
    "CHOLESKY_MESHES",
    "CHOL_HEADER",
    "COMSOL_LIKE",
    "D_SERIES",
    "H_SERIES",
    "N_SERIES",
    "SENSITIVITY",
    "SENSITIVITY_MESH",
    "cholesky_table",
    "main",
    "richardson",
    "run_config",
    "varied_prototype",
]

#: (label, MeshParams keyword arguments)
H_SERIES = [
    ("h=4mm", dict(circumferential=8, element_length_m=4e-3, disk_size_m=6e-3)),
    ("h=2mm", dict(circumferential=8, element_length_m=2e-3, disk_size_m=6e-3)),
    ("h=1mm", dict(circumferential=8, element_length_m=1e-3, disk_size_m=6e-3)),
]
N_SERIES = [
    ("N=8", dict(circumferential=8, element_length_m=2e-3, disk_size_m=6e-3)),
    ("N=16", dict(circumferential=16, element_length_m=2e-3, disk_size_m=6e-3)),
    ("N=32", dict(circumferential=32, element_length_m=2e-3, disk_size_m=6e-3)),
]
D_SERIES = [
    ("disk=6mm", dict(circumferential=8, element_length_m=2e-3, disk_size_m=6e-3)),
    ("disk=3mm", dict(circumferential=8, element_length_m=2e-3, disk_size_m=3e-3)),
    ("disk=1.5mm", dict(circumferential=8, element_length_m=2e-3, disk_size_m=1.5e-3)),
]
CANDIDATE = ("target: N=12 h=1mm disk=4mm", dict(circumferential=12, element_length_m=1e-3, disk_size_m=4e-3))
COMSOL_LIKE = ("COMSOL-like free P2", dict(route="free", circumferential=4, element_length_m=3e-3, disk_size_m=6e-3))


def _child(kw: dict, n_modes: int, change: dict | None = None) -> dict:
    """Run one configuration (in this process) and return its numbers."""
    from fea_reference.solid import SolidOptions, solve_modes, solve_static
    from meshes.params import MeshParams

    t0 = time.perf_counter()
    d = varied_prototype(change or {})
    p = MeshParams(**kw)
    r = solve_modes(d, None, n_modes, SolidOptions(mesh=p, use_cache=False))
    s = solve_static(d, None, SolidOptions(mesh=p, use_cache=False))
    return {
        "params": p.to_dict(),
        "dofs": r.dofs,
        "elements": r.details["elements"],
        "mesh_time_s": r.details["mesh_time_s"],
        "assembly_time_s": r.details["assembly_time_s"],
        "eigen_time_s": r.details["solve_time_s"],
        "modes_wall_time_s": r.wall_time_s,
        "static_wall_time_s": s.wall_time_s,
        "peak_memory_mb": r.details["peak_memory_mb"],
        "frequencies_hz": list(map(float, r.frequencies_hz)),
        "labels": list(r.labels),
        "tip_sag_m": s.details["tip_sag_m"],
        "total_wall_s": time.perf_counter() - t0,
        "mesh_info": {k: v for k, v in r.details.items() if k in ("route",)},
    }


#: Material variants for the sensitivity study: (label, {"abs": {...}, "steel": {...}}).
SENSITIVITY = [
    ("ABS E 2.0 GPa", {"abs": {"youngs_modulus_pa": 2.0e9}}),
    ("ABS E 2.4 GPa", {"abs": {"youngs_modulus_pa": 2.4e9}}),
    ("ABS E x 1/2", {"abs": {"youngs_modulus_pa": 1.1e9}}),
    ("ABS rho 1040", {"abs": {"density_kg_m3": 1040.0}}),
    ("ABS rho 1060", {"abs": {"density_kg_m3": 1060.0}}),
    ("ABS nu 0.30", {"abs": {"poisson_ratio": 0.30}}),
    ("ABS nu 0.40", {"abs": {"poisson_ratio": 0.40}}),
    ("steel nu 0.27", {"steel": {"poisson_ratio": 0.27}}),
    ("steel nu 0.33", {"steel": {"poisson_ratio": 0.33}}),
    ("steel rho 7800", {"steel": {"density_kg_m3": 7800.0}}),
]
SENSITIVITY_MESH = dict(circumferential=8, element_length_m=2e-3, disk_size_m=6e-3)


def varied_prototype(change: dict):
    """The prototype with its ABS and/or steel properties replaced (``change`` as SENSITIVITY)."""
    import dataclasses

    from vp_model.design import prototype

    d = prototype()
    segs = []
    for seg in d.segments:
        core, rod, disk = seg.core, seg.rod, seg.disk
        if "steel" in change:
            core = dataclasses.replace(core, material=dataclasses.replace(core.material, **change["steel"]))
            rod = dataclasses.replace(rod, material=dataclasses.replace(rod.material, **change["steel"]))
        if "abs" in change and disk is not None:
            disk = dataclasses.replace(disk, material=dataclasses.replace(disk.material, **change["abs"]))
        segs.append(dataclasses.replace(seg, core=core, rod=rod, disk=disk))
    return d.replace(segments=tuple(segs))


def run_config(label: str, kw: dict, n_modes: int = 6, timeout_s: float = 1800, change: dict | None = None) -> dict:
    cmd = [sys.executable, "-m", "validation.bench.solid", "--child", json.dumps(kw), "--n-modes", str(n_modes)]
    if change:
        cmd += ["--change", json.dumps(change)]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s)
    except subprocess.TimeoutExpired:
        return {"label": label, "error": f"timed out after {timeout_s} s"}
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    if proc.returncode != 0 or not lines:
        return {"label": label, "error": proc.stderr.strip()[-500:]}
    out = json.loads(lines[-1])
    out["label"] = label
    return out


def richardson(values: list[float], ratios: list[float] | None = None) -> tuple[float, float]:
    """Limit and order from three values on a geometric refinement (ratio 2 by default)."""
    f0, f1, f2 = values
    r = 2.0 if ratios is None else ratios[0]
    if (f0 - f1) * (f1 - f2) <= 0:
        return f2, float("nan")
    p = math.log(abs((f0 - f1) / (f1 - f2))) / math.log(r)
    return f2 - (f1 - f2) / (r**p - 1), p


def _row(res: dict, ref: float | None) -> str:
    if "error" in res:
        return f"{res['label']:<32} ERROR {res['error'][:80]}"
    f1 = res["frequencies_hz"][0]
    dev = f"{100 * (f1 / ref - 1):+7.3f}%" if ref else "        "
    return (
        f"{res['label']:<32} {res['dofs']:>8d} {res['elements']:>7d} {res['mesh_time_s']:6.1f} "
        f"{res['assembly_time_s']:6.1f} {res['eigen_time_s']:7.1f} {res['total_wall_s']:7.1f} "
        f"{res['peak_memory_mb']:7.0f} {f1:9.5f} {dev} {1e3 * res['tip_sag_m']:8.5f}"
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m validation.bench solid", description=__doc__)
    ap.add_argument("--child", help=argparse.SUPPRESS)
    ap.add_argument("--n-modes", type=int, default=6)
    ap.add_argument("--quick", action="store_true", help="only the h-series and the COMSOL-like mesh")
    ap.add_argument("--json", metavar="FILE", help="write all numbers as JSON")
    ap.add_argument("--change", help=argparse.SUPPRESS)
    ap.add_argument(
        "--sensitivity",
        action="store_true",
        help="only the material sensitivity study (assumed ABS and Poisson values)",
    )
    ap.add_argument("--rods", choices=["smeared", "bonded"], default="smeared")
    ap.add_argument(
        "--cholesky",
        action="store_true",
        help="only the modal solve: SuperLU against the sparse Cholesky (time, peak memory)",
    )
    ap.add_argument("--repeats", type=int, default=3, help="repeats per solver for --cholesky (medians)")
    ap.add_argument("--save-system", nargs=2, metavar=("MESH_JSON", "FILE"), help=argparse.SUPPRESS)
    ap.add_argument("--eigen-child", nargs=2, metavar=("FILE", "FACTOR"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.save_system:
        print(json.dumps(save_system(json.loads(args.save_system[0]), args.save_system[1])))
        return 0
    if args.eigen_child:
        print(json.dumps(eigen_child(args.eigen_child[0], args.eigen_child[1], args.n_modes)))
        return 0
    if args.cholesky:
        return cholesky_main(args)
    if args.child:
        print(
            json.dumps(_child(json.loads(args.child), args.n_modes, json.loads(args.change) if args.change else None))
        )
        return 0
    if args.sensitivity:
        return _sensitivity(args)
    series = {"h": H_SERIES} if args.quick else {"h": H_SERIES, "N": N_SERIES, "disk": D_SERIES}
    results: dict = {}
    header = (
        f"{'configuration':<32} {'dofs':>8} {'elems':>7} {'mesh':>6} {'asm':>6} {'eigen':>7} "
        f"{'total':>7} {'MB':>7} {'f1 Hz':>9} {'vs conv':>8} {'sag mm':>8}"
    )
    print(header, file=sys.stderr)
    for name, configs in series.items():
        results[name] = []
        for label, kw in configs:
            res = run_config(label, dict(kw, rods=args.rods), args.n_modes)
            results[name].append(res)
            print(_row(res, None), file=sys.stderr, flush=True)
    # separable extrapolation: finest value of each series' own limit, corrections added
    est: dict = {}
    for name, rs in results.items():
        if any("error" in r for r in rs):
            continue
        f = [r["frequencies_hz"][0] for r in rs]
        sag = [r["tip_sag_m"] for r in rs]
        fl, p = richardson(f)
        sl, ps = richardson(sag)
        est[name] = {"f1_limit": fl, "order": p, "f1_values": f, "sag_limit": sl, "sag_order": ps}
    conv = None
    if "h" in est and "N" in est:
        # The discretisation error is not separable: it is dominated by a product term
        # (P2 tetrahedra of split prisms miss u_z ~ x z^2 inside an element, an error that
        # shrinks with BOTH the element length h and the section element size ~ 1/N;
        # checked on the bare wire, where the h-limit at N = 8 is Euler-Bernoulli).  So the
        # limit of each series estimates the converged value by itself; their spread is
        # the uncertainty.  The disk-size series moves f1 by < 1e-5 and is only reported.
        fl = [est["h"]["f1_limit"], est["N"]["f1_limit"]]
        sl = [est["h"]["sag_limit"], est["N"]["sag_limit"]]
        conv = {
            "f1_hz": sum(fl) / 2,
            "f1_spread_hz": abs(fl[0] - fl[1]),
            "tip_sag_m": sum(sl) / 2,
            "tip_sag_spread_m": abs(sl[0] - sl[1]),
        }
    print("", file=sys.stderr)
    for name, e in est.items():
        print(
            f"series {name:<5}: f1 {[f'{x:.5f}' for x in e['f1_values']]} -> limit {e['f1_limit']:.5f} Hz, "
            f"fitted order {e['order']:.2f}; sag limit {1e3 * e['sag_limit']:.5f} mm (order {e['sag_order']:.2f})",
            file=sys.stderr,
        )
    if conv:
        print(
            f"converged estimate: f1 = {conv['f1_hz']:.4f} +- {conv['f1_spread_hz']:.4f} Hz, "
            f"tip sag = {1e3 * conv['tip_sag_m']:.4f} +- {1e3 * conv['tip_sag_spread_m']:.4f} mm",
            file=sys.stderr,
        )
    print("\n" + header, file=sys.stderr)
    extra = [CANDIDATE, COMSOL_LIKE]
    results["extra"] = []
    for label, kw in extra:
        res = run_config(label, dict(kw, rods=args.rods), args.n_modes)
        results["extra"].append(res)
        print(_row(res, conv["f1_hz"] if conv else None), file=sys.stderr, flush=True)
    if conv:
        for res in results["extra"]:
            if "error" in res:
                continue
            f1 = res["frequencies_hz"][0]
            ok = abs(f1 / conv["f1_hz"] - 1) < 5e-3 and res["total_wall_s"] < 60 and res["peak_memory_mb"] < 4096
            print(
                f"{res['label']}: f1 {f1:.4f} Hz ({100 * (f1 / conv['f1_hz'] - 1):+.3f} % vs converged), "
                f"{res['total_wall_s']:.1f} s, {res['peak_memory_mb']:.0f} MB -> "
                f"{'meets' if ok else 'misses'} the target (0.5 %, 60 s, 4 GiB)",
                file=sys.stderr,
            )
    summary = {"results": results, "extrapolation": est, "converged": conv}
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(summary, fh, indent=1)
    print(json.dumps({"converged": conv, "extrapolation": est}))
    return 0


def _sensitivity(args) -> int:
    kw = dict(SENSITIVITY_MESH, rods=args.rods)
    base = run_config("assumed values (design)", kw, args.n_modes)
    if "error" in base:
        print(base["error"], file=sys.stderr)
        return 1
    f0, s0 = base["frequencies_hz"][0], base["tip_sag_m"]
    print(f"{'variant':<24} {'f1 Hz':>9} {'df1':>8} {'sag mm':>9} {'dsag':>8}", file=sys.stderr)
    print(f"{'assumed values (design)':<24} {f0:9.5f} {'':>8} {1e3 * s0:9.5f}", file=sys.stderr)
    rows = []
    for label, change in SENSITIVITY:
        r = run_config(label, kw, args.n_modes, change=change)
        if "error" in r:
            print(f"{label:<24} ERROR {r['error'][:80]}", file=sys.stderr)
            continue
        f1, sg = r["frequencies_hz"][0], r["tip_sag_m"]
        rows.append(
            {
                "variant": label,
                "f1_hz": f1,
                "df1_pct": 100 * (f1 / f0 - 1),
                "tip_sag_m": sg,
                "dsag_pct": 100 * (sg / s0 - 1),
            }
        )
        print(
            f"{label:<24} {f1:9.5f} {100 * (f1 / f0 - 1):+7.3f}% {1e3 * sg:9.5f} {100 * (sg / s0 - 1):+7.3f}%",
            file=sys.stderr,
            flush=True,
        )
    out = {"mesh": kw, "base": {"f1_hz": f0, "tip_sag_m": s0}, "variants": rows}
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1)
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
