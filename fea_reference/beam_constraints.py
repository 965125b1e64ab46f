"""Exact multi-point constraints by master-slave elimination.

Every full degree of freedom is either a *master* (kept), *fixed* (zero) or a *slave*
(a linear combination of masters).  The sparse transformation ``T`` (n_full x n_master)
maps reduced to full vectors, ``u = T q``; the reduced operators are ``T^T K T`` and
``T^T M T`` and the reduced load ``T^T f``.  Constraints are satisfied to round-off, with
no penalty parameter (and no conditioning penalty).

The rigid-offset tie of a rod node at offset ``r`` from a disk centre (a frame node with
the disk's rigid-body motion) is ``u_rod = u_disk + theta_disk x r``, ``theta_rod =
theta_disk``, component by component (:func:`rigid_offset_rows`).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

__all__ = ["ConstraintSet", "rigid_offset_rows"]


def rigid_offset_rows(offset_m) -> np.ndarray:
    """6 x 6 matrix C with ``q_slave = C q_master`` for a rigid offset ``r = offset_m``.

    Rows/columns are (u_x, u_y, u_z, th_x, th_y, th_z); ``theta x r`` gives
    u_x += -th_z r_y + th_y r_z, u_y += th_z r_x - th_x r_z, u_z += th_x r_y - th_y r_x.
    """
    rx, ry, rz = (float(c) for c in offset_m)
    C = np.eye(6)
    C[0, 4], C[0, 5] = rz, -ry
    C[1, 3], C[1, 5] = -rz, rx
    C[2, 3], C[2, 4] = ry, -rx
    return C


class ConstraintSet:
    """Fixed and slave dofs of an ``n_full``-dof system; builds ``T``."""

    def __init__(self, n_full: int):
        self.n_full = int(n_full)
        self._fixed: set[int] = set()
        self._slaves: dict[int, dict[int, float]] = {}

    def fix(self, dofs) -> None:
        for d in np.atleast_1d(dofs):
            d = int(d)
            if d in self._slaves:
                raise ValueError(f"dof {d} is already a slave; cannot also be fixed")
            self._fixed.add(d)

    def tie(self, slave: int, masters: dict[int, float]) -> None:
        """Make ``slave = sum(c * q[m] for m, c in masters.items())``."""
        slave = int(slave)
        if slave in self._fixed or slave in self._slaves:
            raise ValueError(f"dof {slave} is already constrained")
        self._slaves[slave] = {int(m): float(c) for m, c in masters.items() if c != 0.0}

    def tie_rigid(self, slave_node: int, master_node: int, offset_m, components) -> None:
        """Tie the listed components (0..5) of ``slave_node`` to ``master_node``'s rigid motion."""
        C = rigid_offset_rows(offset_m)
        for c in components:
            self.tie(6 * slave_node + c, {6 * master_node + k: C[c, k] for k in range(6)})

    @property
    def n_fixed(self) -> int:
        return len(self._fixed)

    @property
    def n_slaves(self) -> int:
        return len(self._slaves)

    def transformation(self) -> tuple[sp.csr_matrix, np.ndarray]:
        """``(T, masters)``: T of shape (n_full, n_masters) and the master dof indices."""
        constrained = self._fixed | set(self._slaves)
        masters = np.array([d for d in range(self.n_full) if d not in constrained], dtype=int)
        col = -np.ones(self.n_full, dtype=int)
        col[masters] = np.arange(masters.size)
        rows, cols, vals = list(masters), list(range(masters.size)), [1.0] * masters.size
        for s, comb in self._slaves.items():
            for m, c in comb.items():
                if col[m] < 0:
                    raise ValueError(
                        f"slave dof {s} refers to dof {m}, which is not a master "
                        "(chained constraints are not supported)"
                    )
                rows.append(s)
                cols.append(col[m])
                vals.append(c)
        T = sp.coo_matrix((vals, (rows, cols)), shape=(self.n_full, masters.size)).tocsr()
        return T, masters
