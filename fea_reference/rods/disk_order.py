"""The Newton Jacobian of the fast path in disk order, for a cheap sparse LU.

The unknowns of :mod:`.unknowns` come backbone by backbone (the core's spans, then each rod's)
and the residuals equation type by equation type, so SuperLU's COLAMD ordering meets a
matrix whose couplings (a disk's jump and balance conditions tie the core and every rod at
that disk, and a span ties its start to its end) sit far from the diagonal.  Ordered by disk
instead -- every unknown by the disk its span or contact belongs to, every residual by the
mean disk of the unknowns it involves -- the multiple-shooting Jacobian is block banded, and
on large designs SuperLU in that natural order fills less and factors faster than COLAMD
(85 -> 19 ms on a 33-disk, 9-rod sweep design; on the prototype COLAMD is as fast or faster:
see :data:`NATURAL_FROM`).  The CSC arrays are built straight in that order from the cached
pattern.  :func:`probed_pattern` uses the same disk structure to find the pattern itself.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

__all__ = ["DiskOrderedJacobian", "column_disks", "disk_order", "probed_pattern"]

_CACHE: dict = {}
#: From this many unknowns on the Jacobian is stored and factored in disk order (natural
#: columns); below, in the original order with COLAMD (measured, CPU ms per factorisation:
#: prototype spatial tied n = 630 COLAMD 1.5 vs disk order 2.1, planar n = 237 0.50 vs
#: 0.49; 33-disk 9-rod design n = 3270 85 vs 19)
NATURAL_FROM = 1500


def column_disks(prob) -> np.ndarray:
    """(n,): the disk index (0-based span index) of every unknown."""
    unk = prob.unk
    disk = np.zeros(unk.n + 1, dtype=int)
    for k in range(prob.lay.n_disks):
        for idx in (unk.core_state[k], unk.rod_state[:, k], unk.ell[:, k], unk.force[:, k], unk.couple[:, k]):
            disk[np.asarray(idx)] = k
    return disk[: unk.n]


def probed_pattern(prob, x: np.ndarray):
    """The structural pattern (rows, n) from 2 x (most unknowns of one disk) + n_disks lanes
    instead of n: without friction a residual involves the unknowns of at most two
    neighbouring disks, so one lane can probe the same slot of every other disk.  Pass 1
    (one lane per disk, all its unknowns with generic weights) finds the disks each row
    involves; pass 2 (one lane per parity and slot) the columns.  None where a row involves
    disks further apart (friction couples the span lengths of a whole rod): use the dense
    Jacobian then."""
    from .flow_jacobian import directional_derivatives

    disk = column_disks(prob)
    n, nd = disk.size, prob.lay.n_disks
    w = 1.0 + np.random.default_rng(2).random(n)
    touched = directional_derivatives(prob, x, np.where(disk[None, :] == np.arange(nd)[:, None], w, 0.0)) != 0.0
    ks = np.arange(nd)[:, None]
    lo = np.where(touched, ks, nd).min(axis=0)
    hi = np.where(touched, ks, -1).max(axis=0)
    if np.any(hi - lo > 1):
        return None
    slot = np.zeros(n, dtype=int)
    for k in range(nd):
        cols = np.flatnonzero(disk == k)
        slot[cols] = np.arange(cols.size)
    ns = int(slot.max()) + 1
    lane = (disk % 2) * ns + slot
    seeds = np.zeros((2 * ns, n))
    seeds[lane, np.arange(n)] = 1.0
    D = directional_derivatives(prob, x, seeds)  # (lanes, rows)
    return (touched[disk] & (D[lane] != 0.0)).T


def disk_order(prob, pattern):
    """(row order, column order, csc entry order (rows, cols of the pattern), row indices
    and column pointers of the reordered CSC) for ``pattern``, cached per pattern."""
    hit = _CACHE.get(id(pattern))
    if hit is not None and hit[0] is pattern:
        return hit[1]
    n = prob.unk.n
    disk = column_disks(prob).astype(float)
    rows, cols = np.nonzero(pattern)
    cnt = np.bincount(rows, minlength=pattern.shape[0])
    rowdisk = np.bincount(rows, weights=disk[cols], minlength=pattern.shape[0]) / np.maximum(cnt, 1)
    if n >= NATURAL_FROM:
        rowp, colp = np.argsort(rowdisk, kind="stable"), np.argsort(disk, kind="stable")
    else:  # small: COLAMD on the original order
        rowp, colp = np.arange(pattern.shape[0]), np.arange(n)
    rpos, cpos = np.empty_like(rowp), np.empty_like(colp)
    rpos[rowp], cpos[colp] = np.arange(rowp.size), np.arange(colp.size)
    order = np.lexsort((rpos[rows], cpos[cols]))  # column-major in the new order
    indptr = np.searchsorted(cpos[cols][order], np.arange(n + 1))
    out = (rowp, colp, rows[order], cols[order], rpos[rows][order].astype(np.int32), indptr.astype(np.int32))
    _CACHE[id(pattern)] = (pattern, out, {})
    return out


def _extra(pattern) -> dict:
    """Per-pattern memo beside :func:`disk_order`'s tables (lane gather index, column order)."""
    return _CACHE[id(pattern)][2]


def _fixed_columns(pattern, Jp, lu):
    """COLAMD's column order of this pattern (structural: the same at every Newton iterate),
    remembered from the first factorisation as (gather index of the column-permuted CSC data,
    its row indices and column pointers, the permutation)."""
    q = np.argsort(lu.perm_c)
    pos = sp.csc_matrix((np.arange(1.0, Jp.nnz + 1), Jp.indices, Jp.indptr), shape=Jp.shape)[:, q]
    if pos.nnz != Jp.nnz:
        return
    _extra(pattern)["columns"] = (pos.data.astype(np.int64) - 1, pos.indices, pos.indptr, q)


class _Factors:
    """SuperLU factors of the reordered matrix; ``solve(b)`` in the original order (``check``:
    LinAlgError where the solution is not finite)."""

    def __init__(self, lu, rowp, colp, check=False):
        self.lu, self.rowp, self.colp, self.check = lu, rowp, colp, check

    def solve(self, b):
        y = self.lu.solve(np.asarray(b)[self.rowp])
        if self.check and not np.all(np.isfinite(y)):
            raise np.linalg.LinAlgError("singular Jacobian")
        x = np.empty_like(y)
        x[self.colp] = y
        return x


class DiskOrderedJacobian:
    """J (rows, n) stored as the disk-ordered CSC ``Jp`` = J[rowp][:, colp]."""

    #: reuse the first factorisation's COLAMD column order for a pattern, and check J and the
    #: solution for finite values instead of copying U out of SuperLU (False: COLAMD at every
    #: factorisation and the U check, the previous path)
    fixed_order = True

    def __init__(self, Jp, rowp, colp, pattern=None):
        self.Jp, self.rowp, self.colp, self.pattern = Jp, rowp, colp, pattern
        self.shape = Jp.shape

    @classmethod
    def from_values(cls, prob, pattern, values_of):
        """``values_of(rows, cols)``: the entries J[rows, cols] on the pattern."""
        rowp, colp, rows, cols, ri, indptr = disk_order(prob, pattern)
        Jp = sp.csc_matrix((values_of(rows, cols), ri, indptr), shape=pattern.shape)
        return cls(Jp, rowp, colp, pattern)

    @classmethod
    def from_lanes(cls, prob, pattern, colors, D):
        """J[i, j] = D[colors[j], i] (D (colours, rows): the coloured lanes' derivatives), gathered
        straight into the CSC data array by an index cached with the pattern."""
        rowp, colp, rows, cols, ri, indptr = disk_order(prob, pattern)
        ex = _extra(pattern)
        if ex.get("lanes") is None or ex["lanes"][0] != D.shape:
            ex["lanes"] = (D.shape, colors[cols].astype(np.int64) * D.shape[1] + rows)
        Jp = sp.csc_matrix((np.take(D, ex["lanes"][1]), ri, indptr), shape=pattern.shape)
        return cls(Jp, rowp, colp, pattern)

    def toarray(self) -> np.ndarray:
        J = np.empty(self.shape)
        J[np.ix_(self.rowp, self.colp)] = self.Jp.toarray()
        return J

    def factor(self) -> _Factors:
        """SuperLU: in the disk order with natural columns from :data:`NATURAL_FROM` unknowns on,
        COLAMD on the original order below; LinAlgError when singular."""
        natural = self.shape[1] >= NATURAL_FROM
        if self.fixed_order and not np.all(np.isfinite(self.Jp.data)):
            raise np.linalg.LinAlgError("singular Jacobian")
        fixed = None
        if not natural and self.fixed_order and self.pattern is not None:
            fixed = _extra(self.pattern).get("columns")
            if fixed is None:  # the pattern's first factorisation: COLAMD's order, then the same
                # path as every later one, so a solve does not depend on what was solved before
                _fixed_columns(self.pattern, self.Jp, spla.splu(self.Jp, permc_spec="COLAMD"))
                fixed = _extra(self.pattern).get("columns")
        if fixed is not None:  # COLAMD's order, applied here once and for all
            gather, ri, indptr, q = fixed
            Jq = sp.csc_matrix((self.Jp.data[gather], ri, indptr), shape=self.shape)
            lu, colp = spla.splu(Jq, permc_spec="NATURAL"), self.colp[q]
        else:
            lu, colp = spla.splu(self.Jp, permc_spec="NATURAL" if natural else "COLAMD"), self.colp
        if self.fixed_order:  # a zero pivot raised in splu; a finite J here, a finite solution there
            return _Factors(lu, self.rowp, colp, check=True)
        if not np.all(np.isfinite(lu.U.data)) or np.min(np.abs(lu.U.diagonal())) == 0.0:
            raise np.linalg.LinAlgError("singular Jacobian")
        return _Factors(lu, self.rowp, colp)
