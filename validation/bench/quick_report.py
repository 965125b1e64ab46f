"""Whole-process time of ``vpfea validate --quick`` (a benchmark, not a test).

``python -m validation.bench quick_report [--runs N] [--tree DIR ...] [--json FILE]``

Each run is a fresh ``python -m validation.cli validate --quick`` process (warm numba kernels:
run it once before), timed from outside, in three scenarios, alternating the variants within
each repeat so that they meet the same machine load:

* ``cold``: an empty grid cache (a new ``--cache`` directory: no grid point, no figure cached);
* ``cached, redraw``: every grid point cached, every figure drawn (``VPFEA_FIGURE_CACHE=0``: the
  previous path);
* ``cached``: every grid point and every figure cached (:mod:`validation.execution.figure_cache`).

``--tree DIR`` (repeatable) runs the command from each of several checkouts (e.g. an older
revision's, ``git archive REV | tar -x -C DIR``) beside one another; their numba caches are
their own, so run each once first.  The target (issue 25): under 10 s on the 2-core machine.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TARGET_S = 10.0


def run_once(tree: Path, cache: Path, out: Path, figure_cache: bool) -> tuple[float, float]:
    """(wall time of the process, the report's own wall_time_s) of one quick report."""
    env = {**os.environ, "VPFEA_FIGURE_CACHE": "1" if figure_cache else "0"}
    args = ["validate", "--quick", "--out", str(out), "--cache", str(cache), "--force", "--json"]
    t0 = time.perf_counter()
    p = subprocess.run(
        [sys.executable, "-m", "validation.cli", *args], cwd=tree, env=env, capture_output=True, text=True
    )
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        raise RuntimeError(f"vpfea validate --quick failed in {tree}: {p.stderr.strip()[-400:]}")
    return wall, float(json.loads(p.stdout)["wall_time_s"])


def measure(trees: list[Path], runs: int, work: Path) -> list[dict]:
    rows = []
    variants = [(t, fc) for t in trees for fc in (False, True)]
    times: dict[tuple, list] = {(sc, str(t), fc): [] for sc in ("cold", "cached") for t, fc in variants}
    primed = {}
    for i in range(runs):
        for k, (t, fc) in enumerate(variants):  # cold: a new grid cache each run
            c = work / f"cold-{i}-{k}"
            times[("cold", str(t), fc)].append(run_once(t, c, work / "out", fc))
            primed.setdefault(str(t), c)  # that run's cache, primed for the cached runs
        for t, fc in variants:
            times[("cached", str(t), fc)].append(run_once(t, primed[str(t)], work / "out", fc))
    for (sc, t, fc), ts in times.items():
        if sc == "cached" and fc:
            ts = ts[1:] or ts  # the first cached run with figures on stores them
        rows.append(
            {
                "scenario": sc if sc == "cold" else ("cached" if fc else "cached, redraw"),
                "tree": t,
                "figure_cache": fc,
                "median_wall_s": statistics.median(w for w, _ in ts),
                "walls_s": [round(w, 2) for w, _ in ts],
                "report_wall_s": [round(r, 2) for _, r in ts],
            }
        )
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m validation.bench quick_report", description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=2, help="repeats of each scenario and variant (default 2)")
    ap.add_argument("--tree", action="append", type=Path, help="a checkout to run from (repeatable; default: this one)")
    ap.add_argument("--json", metavar="FILE", help="also write the rows as JSON")
    a = ap.parse_args(argv)
    trees = a.tree or [Path(__file__).resolve().parents[2]]
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    with tempfile.TemporaryDirectory(prefix="vpfea-bench-quick-") as work:
        rows = measure(trees, a.runs, Path(work))
    print(f"vpfea validate --quick, {os.cpu_count()} cores, 1-min load at start {load:.1f} (target {TARGET_S:g} s)")
    for r in rows:
        print(f"  {r['scenario']:15s} {r['tree']}: median {r['median_wall_s']:6.1f} s  runs {r['walls_s']}")
    if a.json:
        Path(a.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
