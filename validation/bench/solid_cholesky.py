"""The solid benchmark's ``--cholesky`` table: the shift-invert modal solve with SuperLU against CHOLMOD.

``python -m validation.bench solid --cholesky [--repeats R] [--quick]`` (:mod:`validation.bench.solid`
parses the flags) measures the factorisation of K - sigma M plus the Lanczos iteration with
SuperLU against the sparse Cholesky (CHOLMOD) on the convergence study's meshes (h = 6, 3,
1.5 mm with N = 6, 12, 24): the matrices are assembled once per mesh and saved
(:func:`save_system`), then every solve runs in its own child process that loads them
(:func:`eigen_child`, both run as ``python -m validation.bench.solid --save-system`` /
``--eigen-child``), so its peak RSS (getrusage) is the solve's own plus the loaded matrices
(reported separately); the two solvers alternate, repeated, and the medians are shown.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time

__all__ = ["CHOLESKY_MESHES", "CHOL_HEADER", "cholesky_main", "cholesky_table", "eigen_child", "save_system"]

#: the convergence study's solid meshes (h, N): element length along the wire, elements around it
CHOLESKY_MESHES = [(6e-3, 6), (3e-3, 12), (1.5e-3, 24)]


def save_system(kw: dict, path: str) -> dict:
    """Assemble the prototype on mesh ``kw`` and save the free K and M to ``path`` (npz)."""
    import numpy as np

    from fea_reference.solid import _get_mesh, assemble
    from meshes.params import MeshParams
    from vp_model.design import prototype

    d = prototype()
    p = MeshParams(**kw)
    sm, _ = _get_mesh(d, p, None, True, None, False)
    system = assemble(sm, d, p.rods)
    K = system.K[system.free][:, system.free].tocsc()
    M = system.M[system.free][:, system.free].tocsc()
    np.savez(
        path,
        K_data=K.data,
        K_indices=K.indices,
        K_indptr=K.indptr,
        M_data=M.data,
        M_indices=M.indices,
        M_indptr=M.indptr,
        n=K.shape[0],
    )
    return {
        "dofs": int(system.dofs),
        "all_dofs": int(system.K.shape[0]),
        "elements": int(sm.n_elements),
        "nnz": int(K.nnz),
    }


def eigen_child(path: str, factor: str, n_modes: int) -> dict:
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
    return {
        "factor": info["factor"],
        "fallback": info.get("factor_fallback"),
        "time_s": wall,
        "factor_time_s": info["factor_time_s"],
        "lanczos_time_s": info["lanczos_time_s"],
        "peak_rss_mb": peak,
        "matrices_rss_mb": base,
        "frequencies_hz": list(map(float, f)),
    }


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
            proc = subprocess.run(
                [sys.executable, "-m", "validation.bench.solid", "--save-system", json.dumps(kw), path],
                capture_output=True,
                text=True,
                timeout=timeout_s,
            )
            if proc.returncode != 0:
                rows.append({"h_mm": 1e3 * h, "N": N, "error": proc.stderr.strip()[-300:]})
                continue
            sysinfo = json.loads(proc.stdout.strip().splitlines()[-1])
            runs: dict[str, list[dict]] = {"superlu": [], "cholmod": []}
            for _ in range(repeats):
                for factor in ("superlu", "cholmod"):  # alternated: same load on both
                    cmd = [
                        sys.executable,
                        "-m",
                        "validation.bench.solid",
                        "--eigen-child",
                        path,
                        factor,
                        "--n-modes",
                        str(n_modes),
                    ]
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
                med = {
                    k: statistics.median(r[k] for r in ok)
                    for k in ("time_s", "factor_time_s", "lanczos_time_s", "peak_rss_mb", "matrices_rss_mb")
                }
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


CHOL_HEADER = (
    f"{'mesh':<14} {'dofs':>7} {'solver':<8} {'time s':>7} {'factor':>7} {'lanczos':>7} "
    f"{'peak MB':>8} {'solve MB':>8}   ratios (SuperLU / Cholesky)"
)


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
        lines.append(
            f"{label:<14} {row['dofs']:>7d} {factor:<8} {r['time_s']:7.2f} {r['factor_time_s']:7.2f} "
            f"{r['lanczos_time_s']:7.2f} {r['peak_rss_mb']:8.0f} {r['solve_rss_mb']:8.0f}{ran}"
        )
        label = ""
    if "speedup" in row:
        lines[-1] += (
            f"   time x{row['speedup']:.2f} (factor x{row['factor_speedup']:.2f}), "
            f"peak memory x{1 / row['memory_ratio']:.2f} (solve x{1 / row['solve_memory_ratio']:.2f}), "
            f"max |df/f| {row['max_rel_freq_diff']:.1e}"
        )
    return "\n".join(lines)


def cholesky_main(args) -> int:
    print(CHOL_HEADER, file=sys.stderr)
    rows = cholesky_table(args.repeats, args.quick, args.n_modes)
    print(
        f"medians of {args.repeats} alternated child runs; 'peak MB' = child peak RSS, 'solve MB' = peak minus "
        f"the loaded K, M; time = factorisation + Lanczos (eigsh, 6 modes, tol 1e-10, fixed v0)",
        file=sys.stderr,
    )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1)
    print(json.dumps(rows))
    return 0
