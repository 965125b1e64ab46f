"""Charts of the studies (matplotlib, Agg backend; never ``plt.show``).

Every function takes the study's tables (or a :class:`~validation.studies.StudyResult`)
and ``ax=None``; it returns ``(fig, ax)``, creating the figure when ``ax`` is None.

The charts live in themed modules; this module is their one face (``plots.<name>``):
:mod:`validation.plots_stability` (friction, stability), :mod:`validation.plots_convergence`
(convergence, speed, discrepancy), :mod:`validation.plots_shapes` (shapes, actuated errors),
:mod:`validation.plots_dynamics` (actuated dynamics: frequencies, step responses, dynamic Pareto) and
their shared helpers :mod:`validation.plot_helpers`; the style is :mod:`validation.figstyle`.
"""

from __future__ import annotations

from .plot_helpers import save
from .plots_convergence import convergence, pareto, shared_reference, waterfall
from .plots_dynamics import dynamics_frequencies, dynamics_frequency_errors, dynamics_pareto, dynamics_steps
from .plots_dynamics import study_figures as dynamics_study_figures
from .plots_shapes import actuated_errors, actuated_shapes, curvatures, static_shapes
from .plots_stability import friction_contraction, friction_table2, regularization, straight_starts, tension_sweep

__all__ = [
    "friction_table2",
    "convergence",
    "pareto",
    "shared_reference",
    "tension_sweep",
    "friction_contraction",
    "regularization",
    "straight_starts",
    "waterfall",
    "static_shapes",
    "curvatures",
    "save",
    "actuated_errors",
    "actuated_shapes",
    "dynamics_frequencies",
    "dynamics_frequency_errors",
    "dynamics_steps",
    "dynamics_pareto",
    "dynamics_study_figures",
]
