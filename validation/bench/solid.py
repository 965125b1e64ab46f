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

#: (label, MeshParams keyword arguments)
H_SERIES = [("h=4mm", dict(circumferential=8, element_length_m=4e-3, disk_size_m=6e-3)),
            ("h=2mm", dict(circumferential=8, element_length_m=2e-3, disk_size_m=6e-3)),
            ("h=1mm", dict(circumferential=8, element_length_m=1e-3, disk_size_m=6e-3))]
N_SERIES = [("N=8", dict(circumferential=8, element_length_m=2e-3, disk_size_m=6e-3)),
            ("N=16", dict(circumferential=16, element_length_m=2e-3, disk_size_m=6e-3)),
            ("N=32", dict(circumferential=32, element_length_m=2e-3, disk_size_m=6e-3))]
D_SERIES = [("disk=6mm", dict(circumferential=8, element_length_m=2e-3, disk_size_m=6e-3)),
            ("disk=3mm", dict(circumferential=8, element_length_m=2e-3, disk_size_m=3e-3)),
            ("disk=1.5mm", dict(circumferential=8, element_length_m=2e-3, disk_size_m=1.5e-3))]
CANDIDATE = ("target: N=12 h=1mm disk=4mm", dict(circumferential=12, element_length_m=1e-3, disk_size_m=4e-3))
COMSOL_LIKE = ("COMSOL-like free P2", dict(route="free", circumferential=4, element_length_m=3e-3,
                                            disk_size_m=6e-3))


def _child(kw: dict, n_modes: int, change: dict | None = None) -> dict:
    """Run one configuration (in this process) and return its numbers."""
    from fea_reference.solid import SolidOptions, solve_modes, solve_static
    from meshes.params import MeshParams

    t0 = time.perf_counter()
    d = varied_prototype(change or {})
    p = MeshParams(**kw)
    r = solve_modes(d, None, n_modes, SolidOptions(mesh=p, use_cache=False))
    s = solve_static(d, None, SolidOptions(mesh=p, use_cache=False))
    return {"params": p.to_dict(), "dofs": r.dofs, "elements": r.details["elements"],
            "mesh_time_s": r.details["mesh_time_s"], "assembly_time_s": r.details["assembly_time_s"],
            "eigen_time_s": r.details["solve_time_s"], "modes_wall_time_s": r.wall_time_s,
            "static_wall_time_s": s.wall_time_s, "peak_memory_mb": r.details["peak_memory_mb"],
            "frequencies_hz": list(map(float, r.frequencies_hz)), "labels": list(r.labels),
            "tip_sag_m": s.details["tip_sag_m"], "total_wall_s": time.perf_counter() - t0,
            "mesh_info": {k: v for k, v in r.details.items() if k in ("route",)}}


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


#: the convergence study's solid meshes (h, N): element length along the wire, elements around it
CHOLESKY_MESHES = [(6e-3, 6), (3e-3, 12), (1.5e-3, 24)]


def _save_system(kw: dict, path: str) -> dict:
    """Assemble the prototype on mesh ``kw`` and save the free K and M to ``path`` (npz)."""
    import numpy as np
    import scipy.sparse as sp

    from fea_reference.solid import _get_mesh, assemble
    from meshes.params import MeshParams
    from vp_model.design import prototype

    d = prototype()
    p = MeshParams(**kw)
    sm, _ = _get_mesh(d, p, None, True, None, False)
    system = assemble(sm, d, p.rods)
    K = system.K[system.free][:, system.free].tocsc()
    M = system.M[system.free][:, system.free].tocsc()
    np.savez(path, K_data=K.data, K_indices=K.indices, K_indptr=K.indptr, M_data=M.data, M_indices=M.indices,
             M_indptr=M.indptr, n=K.shape[0])
    return {"dofs": int(system.dofs), "all_dofs": int(system.K.shape[0]), "elements": int(sm.n_elements),
            "nnz": int(K.nnz)}


def _eigen_child(path: str, factor: str, n_modes: int) -> dict:
    """One shift-invert modal solve of the saved system (in this process) with ``factor``."""
    import resource

    import numpy as np
    import scipy.sparse as sp

    from fea_reference.eigen import lowest_modes_factorised
    from fea_reference.solid import DEFAULT_SIGMA

    z = np.load(path)
    n = int(z["n"])
    K = sp.csc_matrix((z["K_data"], z["K_indices"], z["K_indptr"]), shape=(n, n))
    M = sp.csc_matrix((z["M_data"], z["M_indices"], z["M_indptr"]), shape=(n, n))
    base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    t0 = time.perf_counter()
    f, _, info = lowest_modes_factorised(K, M, n_modes, sigma=DEFAULT_SIGMA, factor=factor)
    wall = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return {"factor": info["factor"], "fallback": info.get("factor_fallback"), "time_s": wall,
            "factor_time_s": info["factor_time_s"], "lanczos_time_s": info["lanczos_time_s"],
            "peak_rss_mb": peak, "matrices_rss_mb": base, "frequencies_hz": list(map(float, f))}


def cholesky_table(repeats: int = 3, quick: bool = False, n_modes: int = 6, timeout_s: float = 3600) -> list[dict]:
    """SuperLU against CHOLMOD on the convergence meshes: medians of ``repeats`` child runs each."""
    import statistics
    import tempfile

    meshes = CHOLESKY_MESHES[:1] if quick else CHOLESKY_MESHES
    rows = []
    with tempfile.TemporaryDirectory(prefix="vpfea-chol-") as tmp:
        for h, N in meshes:
            kw = dict(element_length_m=h, circumferential=N, disk_size_m=4e-3, order=2)
            path = f"{tmp}/system_{h}_{N}.npz"
            proc = subprocess.run([sys.executable, "-m", "validation.bench.solid", "--save-system", json.dumps(kw),
                                   path], capture_output=True, text=True, timeout=timeout_s)
            if proc.returncode != 0:
                rows.append({"h_mm": 1e3 * h, "N": N, "error": proc.stderr.strip()[-300:]})
                continue
            sysinfo = json.loads(proc.stdout.strip().splitlines()[-1])
            runs: dict[str, list[dict]] = {"superlu": [], "cholmod": []}
            for _ in range(repeats):
                for factor in ("superlu", "cholmod"):       # alternated: same load on both
                    cmd = [sys.executable, "-m", "validation.bench.solid", "--eigen-child", path, factor,
                           "--n-modes", str(n_modes)]
                    pr = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s)
                    if pr.returncode == 0:
                        runs[factor].append(json.loads(pr.stdout.strip().splitlines()[-1]))
                    else:
                        runs[factor].append({"error": pr.stderr.strip()[-300:]})
            row = {"h_mm": 1e3 * h, "N": N, **sysinfo, "repeats": repeats}
            for factor, rs in runs.items():
                ok = [r for r in rs if "error" not in r]
                if not ok:
                    row[factor] = {"error": rs[-1]["error"] if rs else "not run"}
                    continue
                med = {k: statistics.median(r[k] for r in ok)
                       for k in ("time_s", "factor_time_s", "lanczos_time_s", "peak_rss_mb", "matrices_rss_mb")}
                med["ran"] = ok[0]["factor"]
                med["fallback"] = ok[0]["fallback"]
                med["frequencies_hz"] = ok[0]["frequencies_hz"]
                med["solve_rss_mb"] = med["peak_rss_mb"] - med["matrices_rss_mb"]
                med["times_s"] = [r["time_s"] for r in ok]
                row[factor] = med
            a, b = row.get("superlu", {}), row.get("cholmod", {})
            if "time_s" in a and "time_s" in b:
                fa, fb = a["frequencies_hz"], b["frequencies_hz"]
                row["speedup"] = a["time_s"] / b["time_s"]
                row["factor_speedup"] = a["factor_time_s"] / b["factor_time_s"]
                row["memory_ratio"] = b["peak_rss_mb"] / a["peak_rss_mb"]
                row["solve_memory_ratio"] = b["solve_rss_mb"] / a["solve_rss_mb"]
                row["max_rel_freq_diff"] = max(abs(x / y - 1) for x, y in zip(fb, fa))
            rows.append(row)
            print(_chol_row(row), file=sys.stderr, flush=True)
    return rows


CHOL_HEADER = (f"{'mesh':<14} {'dofs':>7} {'solver':<8} {'time s':>7} {'factor':>7} {'lanczos':>7} "
               f"{'peak MB':>8} {'solve MB':>8}   ratios (SuperLU / Cholesky)")


def _chol_row(row: dict) -> str:
    label = f"h={row['h_mm']:g}mm N={row['N']}"
    if "error" in row:
        return f"{label:<14} ERROR {row['error'][:100]}"
    lines = []
    for factor in ("superlu", "cholmod"):
        r = row.get(factor, {})
        if "error" in r:
            lines.append(f"{label:<14} {row['dofs']:>7d} {factor:<8} ERROR {r['error'][:80]}")
            continue
        ran = "" if r["ran"] == factor else f" (ran {r['ran']})"
        lines.append(f"{label:<14} {row['dofs']:>7d} {factor:<8} {r['time_s']:7.2f} {r['factor_time_s']:7.2f} "
                     f"{r['lanczos_time_s']:7.2f} {r['peak_rss_mb']:8.0f} {r['solve_rss_mb']:8.0f}{ran}")
        label = ""
    if "speedup" in row:
        lines[-1] += (f"   time x{row['speedup']:.2f} (factor x{row['factor_speedup']:.2f}), "
                      f"peak memory x{1 / row['memory_ratio']:.2f} (solve x{1 / row['solve_memory_ratio']:.2f}), "
                      f"max |df/f| {row['max_rel_freq_diff']:.1e}")
    return "\n".join(lines)


def _cholesky_main(args) -> int:
    print(CHOL_HEADER, file=sys.stderr)
    rows = cholesky_table(args.repeats, args.quick, args.n_modes)
    print(f"medians of {args.repeats} alternated child runs; 'peak MB' = child peak RSS, 'solve MB' = peak minus "
          f"the loaded K, M; time = factorisation + Lanczos (eigsh, 6 modes, tol 1e-10, fixed v0)", file=sys.stderr)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1)
    print(json.dumps(rows))
    return 0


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
    return (f"{res['label']:<32} {res['dofs']:>8d} {res['elements']:>7d} {res['mesh_time_s']:6.1f} "
            f"{res['assembly_time_s']:6.1f} {res['eigen_time_s']:7.1f} {res['total_wall_s']:7.1f} "
            f"{res['peak_memory_mb']:7.0f} {f1:9.5f} {dev} {1e3 * res['tip_sag_m']:8.5f}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m validation.bench solid", description=__doc__)
    ap.add_argument("--child", help=argparse.SUPPRESS)
    ap.add_argument("--n-modes", type=int, default=6)
    ap.add_argument("--quick", action="store_true", help="only the h-series and the COMSOL-like mesh")
    ap.add_argument("--json", metavar="FILE", help="write all numbers as JSON")
    ap.add_argument("--change", help=argparse.SUPPRESS)
    ap.add_argument("--sensitivity", action="store_true",
                    help="only the material sensitivity study (assumed ABS and Poisson values)")
    ap.add_argument("--rods", choices=["smeared", "bonded"], default="smeared")
    ap.add_argument("--cholesky", action="store_true",
                    help="only the modal solve: SuperLU against the sparse Cholesky (time, peak memory)")
    ap.add_argument("--repeats", type=int, default=3, help="repeats per solver for --cholesky (medians)")
    ap.add_argument("--save-system", nargs=2, metavar=("MESH_JSON", "FILE"), help=argparse.SUPPRESS)
    ap.add_argument("--eigen-child", nargs=2, metavar=("FILE", "FACTOR"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.save_system:
        print(json.dumps(_save_system(json.loads(args.save_system[0]), args.save_system[1])))
        return 0
    if args.eigen_child:
        print(json.dumps(_eigen_child(args.eigen_child[0], args.eigen_child[1], args.n_modes)))
        return 0
    if args.cholesky:
        return _cholesky_main(args)
    if args.child:
        print(json.dumps(_child(json.loads(args.child), args.n_modes,
                                json.loads(args.change) if args.change else None)))
        return 0
    if args.sensitivity:
        return _sensitivity(args)
    series = {"h": H_SERIES} if args.quick else {"h": H_SERIES, "N": N_SERIES, "disk": D_SERIES}
    results: dict = {}
    header = (f"{'configuration':<32} {'dofs':>8} {'elems':>7} {'mesh':>6} {'asm':>6} {'eigen':>7} "
              f"{'total':>7} {'MB':>7} {'f1 Hz':>9} {'vs conv':>8} {'sag mm':>8}")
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
        conv = {"f1_hz": sum(fl) / 2, "f1_spread_hz": abs(fl[0] - fl[1]),
                "tip_sag_m": sum(sl) / 2, "tip_sag_spread_m": abs(sl[0] - sl[1])}
    print("", file=sys.stderr)
    for name, e in est.items():
        print(f"series {name:<5}: f1 {['%.5f' % x for x in e['f1_values']]} -> limit {e['f1_limit']:.5f} Hz, "
              f"fitted order {e['order']:.2f}; sag limit {1e3 * e['sag_limit']:.5f} mm (order {e['sag_order']:.2f})",
              file=sys.stderr)
    if conv:
        print(f"converged estimate: f1 = {conv['f1_hz']:.4f} +- {conv['f1_spread_hz']:.4f} Hz, "
              f"tip sag = {1e3 * conv['tip_sag_m']:.4f} +- {1e3 * conv['tip_sag_spread_m']:.4f} mm", file=sys.stderr)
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
            ok = (abs(f1 / conv["f1_hz"] - 1) < 5e-3 and res["total_wall_s"] < 60
                  and res["peak_memory_mb"] < 4096)
            print(f"{res['label']}: f1 {f1:.4f} Hz ({100 * (f1 / conv['f1_hz'] - 1):+.3f} % vs converged), "
                  f"{res['total_wall_s']:.1f} s, {res['peak_memory_mb']:.0f} MB -> "
                  f"{'meets' if ok else 'misses'} the target (0.5 %, 60 s, 4 GiB)", file=sys.stderr)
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
        rows.append({"variant": label, "f1_hz": f1, "df1_pct": 100 * (f1 / f0 - 1), "tip_sag_m": sg,
                     "dsag_pct": 100 * (sg / s0 - 1)})
        print(f"{label:<24} {f1:9.5f} {100 * (f1 / f0 - 1):+7.3f}% {1e3 * sg:9.5f} {100 * (sg / s0 - 1):+7.3f}%",
              file=sys.stderr, flush=True)
    out = {"mesh": kw, "base": {"f1_hz": f0, "tip_sag_m": s0}, "variants": rows}
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1)
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
