"""Whole-process time of the ``vpfea`` command line (a benchmark, not a test).

``python -m validation.bench cli [--runs N] [--json FILE]``

Each command runs as a fresh ``python -m validation.cli ...`` process, ``--runs`` times,
and the median wall time is shown: "warm" with the bytecode cache in place, "cold" with
``PYTHONPYCACHEPREFIX`` pointing at a fresh empty folder (every module compiled again, as
after an install or an edit).  The import profile (``-X importtime``) of the first command
lists what the start-up pays for, by top-level package (cumulative microseconds of the
first import of each).  The target: ``vpfea static --case zero-actuation``
under 0.4 s as a whole process.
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

COMMANDS = [
    ("static zero-actuation", ["static", "--case", "zero-actuation", "--json"]),
    ("static --help", ["static", "--help"]),
]
TARGET_S = 0.4


def _run(args: list[str], env: dict | None = None) -> float:
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "validation.cli", *args], capture_output=True, text=True, env=env)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"vpfea {' '.join(args)} failed: {proc.stderr.strip()[-300:]}")
    return wall


def import_profile(args: list[str], top: int = 12) -> list[tuple[str, float]]:
    """(top-level package, cumulative import ms) of ``vpfea ARGS``, largest first."""
    proc = subprocess.run(
        [sys.executable, "-X", "importtime", "-m", "validation.cli", *args], capture_output=True, text=True
    )
    best: dict[str, float] = {}
    for line in proc.stderr.splitlines():
        if not line.startswith("import time:") or "|" not in line:
            continue
        _, cum, name = line[len("import time:") :].split("|")
        try:
            us = float(cum)
        except ValueError:
            continue
        pkg = name.strip().split(".")[0]
        best[pkg] = max(best.get(pkg, 0.0), us)
    return sorted(((k, v / 1e3) for k, v in best.items()), key=lambda kv: -kv[1])[:top]


def measure(runs: int = 7) -> dict:
    out: dict = {"runs": runs, "python": sys.version.split()[0], "commands": []}
    for label, args in COMMANDS:
        _run(args)  # fill the bytecode cache
        warm, cold = [], []
        for _ in range(runs):  # alternated: the same load on both
            warm.append(_run(args))
            with tempfile.TemporaryDirectory(prefix="vpfea-pyc-") as pyc:
                cold.append(_run(args, dict(os.environ, PYTHONPYCACHEPREFIX=pyc)))
        out["commands"].append(
            {
                "command": "vpfea " + " ".join(args),
                "label": label,
                "warm_median_s": statistics.median(warm),
                "cold_median_s": statistics.median(cold),
                "warm_s": warm,
                "cold_s": cold,
            }
        )
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", "pass"], check=True)
    out["bare_python_s"] = time.perf_counter() - t0
    out["import_profile_ms"] = import_profile(COMMANDS[0][1])
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m validation.bench cli", description=__doc__)
    ap.add_argument("--runs", type=int, default=7, help="runs per command and cache state (median)")
    ap.add_argument("--json", metavar="FILE", help="write the numbers as JSON")
    args = ap.parse_args(argv)
    res = measure(args.runs)
    print(f"{'command':<44} {'warm s':>7} {'cold s':>7}   target", file=sys.stderr)
    for c in res["commands"]:
        tgt = f"< {TARGET_S} s: {'met' if c['warm_median_s'] < TARGET_S else 'missed'}" if "zero" in c["label"] else ""
        print(f"{c['command']:<44} {c['warm_median_s']:7.3f} {c['cold_median_s']:7.3f}   {tgt}", file=sys.stderr)
    print(f"(bare 'python -c pass': {res['bare_python_s']:.3f} s; medians of {args.runs} runs)", file=sys.stderr)
    print("import profile of vpfea static (cumulative ms by top-level package):", file=sys.stderr)
    for pkg, ms in res["import_profile_ms"]:
        print(f"  {pkg:<24} {ms:8.1f}", file=sys.stderr)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(res, fh, indent=1)
    print(json.dumps(res))
    return 0


if __name__ == "__main__":
    sys.exit(main())
