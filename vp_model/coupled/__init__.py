"""The coupled contact model of the VP: rod elasticity inside the rod equilibrium.

The paper (Sec. 4.4) computes contact forces from each rod's force and moment balance with
the rod's geometry prescribed by the core (a least squares with a null space); it names the
alternative -- rod curvatures as coordinates too, compatibility between rods and disks,
coupled solution of rod forces and displacements -- and calls it intractable (Sec. 7: future
work).  This package builds it (``VPOptions(contact="coupled", holes="tied"|"free")``):

* :mod:`.chain`: arc chains with variable arc lengths (the rods slide);
* :mod:`.system`: unknowns, KKT residual and exact Jacobian;
* :mod:`.statics`: Newton, start, continuation, friction, result.

Contact forces are the Lagrange multipliers of the compatibility constraints: no least
squares, no null space, no regularisation.
"""

from .statics import coupled_system, solve_static_coupled
from .system import CoupledSystem

__all__ = ["CoupledSystem", "coupled_system", "solve_static_coupled"]
