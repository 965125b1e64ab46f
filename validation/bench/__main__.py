"""Run a benchmark: ``python -m validation.bench statics|dynamics|beam|solid|solid_assembly|...|dask [options]``.

Every benchmark runs OpenBLAS on one thread, as ``vpfea`` does, unless the user chose otherwise
(``VPFEA_BLAS_THREADS``, ``OPENBLAS_NUM_THREADS``, ``OMP_NUM_THREADS``;
:func:`vp_model.blas_threads.default_for_cli`)."""

from __future__ import annotations

import importlib
import sys

NAMES = (
    "statics",
    "dynamics",
    "beam",
    "solid",
    "solid_assembly",
    "rods",
    "rods_dynamics",
    "coupled",
    "coupled_spatial",
    "coupled_spatial_dynamics",
    "cli",
    "all",
    "dask",
    "vp_tendons",
    "refinement",
    "scaling",
    "quick_report",
)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] not in NAMES:
        print(f"usage: python -m validation.bench {{{'|'.join(NAMES)}}} [options]", file=sys.stderr)
        return 2
    from vp_model.blas_threads import default_for_cli
    from vp_model.results import InputError

    try:
        default_for_cli()
    except InputError as exc:  # a bad VPFEA_BLAS_THREADS: named, before any work
        print(f"python -m validation.bench: error: {exc}", file=sys.stderr)
        return 2
    mod = importlib.import_module(f"validation.bench.{argv[0]}")
    return int(mod.main(argv[1:]) or 0)


if __name__ == "__main__":
    sys.exit(main())
