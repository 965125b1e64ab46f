"""The design sweep: where the VP model can be trusted, over designs around the prototype.

Issue 14, part 2.  Parametrised designs around the paper's prototype are sampled by a
scrambled Sobol sequence (:class:`scipy.stats.qmc.Sobol`, fixed seed: deterministic), each
mapped to a :class:`~vp_model.design.RobotDesign` and validated *before* any grid point is
submitted.  Every design runs the paper's kind of load cases against the best available
reference of each output (VP tip sag, f1 and actuated tip against the rods and beam FE
references; a tributary-lumping VP grid; the solid model on a small subset), and the rows of
errors become a trust map: readable rules fitted on a training split and checked on held-out
designs, a map file that ``vpfea select`` reads, and charts.  ``vpfea sweep``
(:mod:`validation.cli.sweep`) runs it all.

Modules, in the order the sweep uses them:

=====================================  ===============================================================
module                                 what it holds
=====================================  ===============================================================
:mod:`validation.sweep.space`          the design space (:data:`SPACE`), building a design from its
                                       parameters, refusing impossible ones, dimensionless groups
:mod:`validation.sweep.sampling`       Sobol sampling (:func:`sample_designs`), :class:`SweepPlan`,
                                       explicit plans, the train / held-out split
:mod:`validation.sweep.protocol`       the load cases, the subsegment ladders, the tolerance and the
                                       tip-error measure
:mod:`validation.sweep.points`         the grid point functions (:func:`design_point`, tributary, solid)
:mod:`validation.sweep.tables`         a design's records to its row of errors, levels and times
:mod:`validation.sweep.run`            :func:`run_sweep`: plan, grids (through
                                       :class:`~validation.execution.runner.GridRunner`), rows
:mod:`validation.sweep.trust_rules`    rules: boxes of threshold conditions, fitted and held out
:mod:`validation.sweep.targets`        the claims, their rules (:func:`fit_rules`), the rules table
:mod:`validation.sweep.summary`        the headline numbers (:func:`summarize`) and their summary text
:mod:`validation.sweep.sweep_map`      the map file and its prediction (re-exports the two above)
:mod:`validation.sweep.sweep_plots`    the map's charts (matplotlib)
=====================================  ===============================================================

The names below are the sweep's public face (the first six modules'; the map, the rules and the
charts are imported from their modules).  The sweep is not a study of the report
(:data:`validation.studies.STUDIES`): it has its own command and outputs.
"""

from __future__ import annotations

from .points import PAPER_REGULARIZATION, POINT_VERSION, TRIBUTARY_VERSION, design_point, solid_point, tributary_point
from .protocol import ACTUATED_CASES, LADDER, QUICK_LADDER, REFINE_GAIN, TOL_PCT, distal_rod, load_cases, tip_error_pct
from .run import DEFAULT_DESIGNS, DEFAULT_SOLID, NAME, TITLE, SweepResult, default_design_count, run_sweep
from .sampling import QUICK_MAX_DISKS, SEED, SweepPlan, plan_sweep, sample_designs, split, unit_to_params
from .space import (
    DISK_MARGIN_M,
    DISK_THICKNESS_M,
    GROUPS,
    HOLE_CLEARANCE_M,
    MAX_BEND_RAD,
    MAX_DISKS,
    MAX_SAG_RATIO,
    PARAMS,
    PROVENANCE_PREFIX,
    SPACE,
    bend_estimate_rad,
    build_design,
    design_from_params,
    euler_load_n,
    groups,
    out_of_range,
    params_of_design,
    prototype_params,
    sag_ratio_estimate,
)

__all__ = [
    "ACTUATED_CASES",
    "DEFAULT_DESIGNS",
    "DEFAULT_SOLID",
    "DISK_MARGIN_M",
    "DISK_THICKNESS_M",
    "GROUPS",
    "HOLE_CLEARANCE_M",
    "LADDER",
    "MAX_BEND_RAD",
    "MAX_DISKS",
    "MAX_SAG_RATIO",
    "NAME",
    "PAPER_REGULARIZATION",
    "PARAMS",
    "POINT_VERSION",
    "PROVENANCE_PREFIX",
    "QUICK_LADDER",
    "QUICK_MAX_DISKS",
    "REFINE_GAIN",
    "SEED",
    "SPACE",
    "SweepPlan",
    "SweepResult",
    "TITLE",
    "TOL_PCT",
    "TRIBUTARY_VERSION",
    "bend_estimate_rad",
    "build_design",
    "default_design_count",
    "design_from_params",
    "design_point",
    "distal_rod",
    "euler_load_n",
    "groups",
    "load_cases",
    "out_of_range",
    "params_of_design",
    "plan_sweep",
    "prototype_params",
    "run_sweep",
    "sag_ratio_estimate",
    "sample_designs",
    "solid_point",
    "split",
    "tip_error_pct",
    "tributary_point",
    "unit_to_params",
]
