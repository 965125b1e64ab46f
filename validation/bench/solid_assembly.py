"""The solid model's K, M assembly: the batched path beside the previous one (a benchmark, not a test).

``python -m validation.bench solid_assembly [--repeats R] [--quick] [--order 1|2]``

Times :func:`fea_reference.solid_elements.elasticity_matrices` (one batched matmul per chunk,
3x3 node-pair blocks summed into a precomputed pattern) against
:func:`~fea_reference.solid_elements.elasticity_matrices_reference` (three einsums, COO->CSR of
every element's entries) on the prototype's smeared mesh of the profile (h = 6 mm, N = 8,
disks 8 mm: 12.9k P2 tetrahedra, 79k DOFs; ``--quick``: h = 20 mm, N = 4), alternately in
this process, ``--repeats`` times each after one untimed call of each (which builds the mesh's
edges and the like, shared by both).  Before every timed call the mesh mapping's Jacobian
cache (scikit-fem keeps one per chunk) is dropped, so each call pays for its Jacobians as a
first assembly would.  Prints the medians of CPU (user + system, and each) and wall seconds
and the ratios (the system time, mostly page faults of fresh large arrays, varies a lot on a
virtual machine and is where the previous path loses most), then
the relative max differences of K and M and their stored entries, and the machine
(platform, cores, load average).  OpenBLAS runs on one thread (see
:mod:`validation.bench.__main__`).
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

import numpy as np

__all__ = ["PROFILE_MESH", "QUICK_MESH", "main", "time_assembly"]

#: MeshParams keyword arguments of the profiled mesh (12.9k P2 elements, 79k DOFs)
PROFILE_MESH = dict(rods="smeared", circumferential=8, element_length_m=6e-3, disk_size_m=8e-3)
#: a coarse mesh for a quick look (7.5k P2 elements)
QUICK_MESH = dict(rods="smeared", circumferential=4, element_length_m=2e-2, disk_size_m=2e-2)


def _drop_jacobian_cache(mesh) -> None:
    """Forget the Jacobians scikit-fem's isoparametric mapping memoises (none for affine P1)."""
    mesh.mapping().__dict__.pop("_cache", None)


def time_assembly(mesh, order: int, lam, mu, rho, repeats: int) -> dict:
    """Medians of CPU and wall seconds of both paths (alternating), and the differences."""
    from fea_reference.solid_elements import elasticity_matrices, elasticity_matrices_reference

    paths = {"reference": elasticity_matrices_reference, "batched": elasticity_matrices}
    out = {name: fn(mesh, order, lam, mu, rho) for name, fn in paths.items()}  # untimed warm-up
    times: dict[str, list[tuple[float, float, float]]] = {name: [] for name in paths}
    for _ in range(repeats):
        for name, fn in paths.items():
            _drop_jacobian_cache(mesh)
            c0, w0 = os.times(), time.perf_counter()
            out[name] = fn(mesh, order, lam, mu, rho)
            c1 = os.times()
            times[name].append((c1.user - c0.user, c1.system - c0.system, time.perf_counter() - w0))
    (K0, M0), (K, M) = out["reference"], out["batched"]
    res = {
        name: {
            "cpu_s": statistics.median(u + s for u, s, _ in t),
            "user_s": statistics.median(u for u, _, _ in t),
            "sys_s": statistics.median(s for _, s, _ in t),
            "wall_s": statistics.median(w for _, _, w in t),
            "cpu_all_s": [u + s for u, s, _ in t],
            "wall_all_s": [w for _, _, w in t],
        }
        for name, t in times.items()
    }
    res["K_rel_diff"] = float(abs(K - K0).max() / abs(K0).max())
    res["M_rel_diff"] = float(abs(M - M0).max() / abs(M0).max())
    res["K_asymmetry"] = {"reference": float(abs(K0 - K0.T).max()), "batched": float(abs(K - K.T).max())}
    res["nnz"] = {"reference": (int(K0.nnz), int(M0.nnz)), "batched": (int(K.nnz), int(M.nnz))}
    ones = [A.copy() for A in (K0, K)]
    for A in ones:
        A.data[:] = 1.0
    only = abs(ones[1] - ones[0])  # 1 where an entry is stored in one matrix only
    res["K_pattern_only"] = int(only.nnz)
    res["K_pattern_only_rel"] = float(max(abs(A).multiply(only).max() for A in (K0, K)) / abs(K0).max())
    return res


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m validation.bench solid_assembly", description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5, help="timed calls of each path (default 5)")
    ap.add_argument("--quick", action="store_true", help="a coarse mesh (h = 20 mm, N = 4)")
    ap.add_argument("--order", type=int, choices=(1, 2), default=2, help="element order (default 2)")
    a = ap.parse_args(argv)
    if a.repeats < 1:
        ap.error("--repeats must be >= 1")

    from fea_reference.solid_assembly import element_materials
    from meshes.params import MeshParams
    from meshes.structured import build_structured
    from vp_model.design import prototype

    d = prototype()
    kw = dict(QUICK_MESH if a.quick else PROFILE_MESH)
    sm = build_structured(d, MeshParams(order=a.order, **kw))
    mats = element_materials(sm, d, kw["rods"])
    E, nu, rho = mats["E"], mats["nu"], mats["rho"]
    lam = E * nu / ((1 + nu) * (1 - 2 * nu))
    mu = E / (2 * (1 + nu))
    n_nodes = sm.mesh.doflocs.shape[1] if a.order == 2 else sm.mesh.nvertices
    load0 = os.getloadavg()[0]
    r = time_assembly(sm.mesh, a.order, lam, mu, rho, a.repeats)
    load1 = os.getloadavg()[0]
    print(
        f"solid K, M assembly: prototype, {kw}, P{a.order}: {sm.n_elements} elements, {3 * n_nodes} DOFs; "
        f"medians of {a.repeats} alternating calls after one warm-up each"
    )
    print(
        f"machine: {platform.platform()}, {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"load average {load0:.1f} -> {load1:.1f}; numpy {np.__version__}"
    )
    print(f"{'path':<34}{'CPU s':>9}{'user s':>9}{'sys s':>9}{'wall s':>9}   all CPU s")
    rows = (("reference (einsum + COO->CSR)", "reference"), ("batched (matmul + block pattern)", "batched"))
    for label, key in rows:
        t = r[key]
        cols = f"{t['cpu_s']:>9.3f}{t['user_s']:>9.3f}{t['sys_s']:>9.3f}{t['wall_s']:>9.3f}"
        print(f"{label:<34}{cols}   {', '.join(f'{c:.2f}' for c in t['cpu_all_s'])}")
    ref, new = r["reference"], r["batched"]
    label = "speed-up (reference / batched)"
    ratios = [ref[k] / new[k] if new[k] > 0 else float("inf") for k in ("cpu_s", "user_s", "sys_s", "wall_s")]
    print(f"{label:<34}" + "".join(f"{x:>8.1f}x" for x in ratios))
    print(
        f"K relative max difference {r['K_rel_diff']:.1e}, M {r['M_rel_diff']:.1e}; "
        f"max |K - K^T|: reference {r['K_asymmetry']['reference']:.1e}, batched {r['K_asymmetry']['batched']:.1e}; "
        f"stored entries K, M: reference {r['nnz']['reference']}, batched {r['nnz']['batched']}; "
        f"{r['K_pattern_only']} entries of K stored in one only, largest {r['K_pattern_only_rel']:.1e} of max |K|"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
