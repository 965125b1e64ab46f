"""The block-arrow structure of the coupled KKT matrix: rod blocks, core couplings, Newton step.

The unknowns of :class:`vp_model.coupled.system.CoupledSystem` are the core's coordinates
and, per rod, its own block (curvatures, span lengths, multipliers): the rods do not see each
other, so J is a block arrow (core rows and columns dense, rod blocks on the diagonal).  This
mixin reads the blocks off J and solves J dx = -r by eliminating the rod blocks first (the
core's Schur complement); it needs the system's layout (``blk``, ``blk_pad``, ``core_rows``,
``n``, ``R``) and its ``kernel()``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["BlockArrow", "COMPILED_STEP_MAX_BLOCK"]

#: Largest rod block (unknowns) for the compiled step's own elimination; larger blocks go to
#: numpy's batched LAPACK solve, faster there (measured side by side, 1 BLAS thread: rod blocks of
#: 66-80 unknowns 1.2 ms compiled against 1.7 ms numpy per step; of 162, 32 ms against 27 ms).
COMPILED_STEP_MAX_BLOCK = 120


class BlockArrow:
    """Block-arrow reads and the Newton step of :class:`~vp_model.coupled.system.CoupledSystem`."""

    def rod_blocks(self, J):
        """K_yy (R, nb, nb): each rod's diagonal block of J (its primal unknowns and multipliers,
        :attr:`blk`), identity on the padding."""
        blk, pad = self.blk, self.blk_pad
        Kjj = J[blk[:, :, None], blk[:, None, :]]
        Kjj[pad[:, :, None] | pad[:, None, :]] = 0.0
        jj, ii = np.nonzero(pad)
        Kjj[jj, ii, ii] = 1.0
        return Kjj

    def core_couplings(self, J):
        """(K_yc (R, nb, n_core), K_cy (R, n_core, nb)): the rod blocks' columns and rows of the
        core in J, zero on the padding."""
        blk, pad, core = self.blk, self.blk_pad, self.core_rows
        Kjc = J[blk][:, :, core]
        Kjc[pad] = 0.0
        Kcj = np.where(pad[:, None, :], 0.0, np.swapaxes(J[core][:, blk], 0, 1))
        return Kjc, Kcj

    def newton_step(self, J, r):
        """dx with J dx = -r by the block-arrow structure (core + independent rod blocks): the rod
        blocks in one batched solve, then the core's Schur complement (no large dense LU).  With a
        compiled step (the spatial kernel, :func:`vp_model.kernels.coupled_spatial_step.block_step`)
        the same elimination compiled (rod blocks up to :data:`COMPILED_STEP_MAX_BLOCK` unknowns);
        :meth:`newton_step_numpy` is its twin."""
        k = self.kernel() if self.R and self.blk.shape[1] <= COMPILED_STEP_MAX_BLOCK else None
        if k is not None and hasattr(k, "newton_step"):
            return k.newton_step(J, r)
        return self.newton_step_numpy(J, r)

    def newton_step_numpy(self, J, r):
        """:meth:`newton_step` on the numpy path (batched ``numpy.linalg.solve`` of the rod blocks)."""
        core = self.core_rows
        if self.R == 0:  # the core alone
            return np.linalg.solve(J, -r)
        blk, pad = self.blk, self.blk_pad
        Kjj = self.rod_blocks(J)
        Kjc, Kcj = self.core_couplings(J)
        rj = np.where(pad, 0.0, r[blk])
        Z = np.linalg.solve(Kjj, np.concatenate([Kjc, rj[..., None]], -1))  # (R, nb, nk + 1)
        Sc = J[np.ix_(core, core)] - np.einsum("rkb,rbc->kc", Kcj, Z[..., :-1])
        rc = r[core] - np.einsum("rkb,rb->k", Kcj, Z[..., -1])
        du = np.linalg.solve(Sc, -rc)
        dy = -Z[..., -1] - Z[..., :-1] @ du  # (R, nb)
        dx = np.zeros(self.n)
        dx[core] = du
        dx[blk[~pad]] = dy[~pad]
        return dx
