"""Equality-constrained stationary points by Newton on the KKT system, assembled from local terms.

A problem is a list of :class:`Term` s: each maps the values of its local unknowns
``v[idx]`` (``idx`` shape (nt, nl): nt instances of nl local unknowns) to its contributions
to the same rows: the gradient of its share of the Lagrangian Pi + lambda . g with respect
to its primal unknowns, and its constraint values g in its multiplier rows.  The residual is
the sum of all contributions; the Jacobian is assembled from element-level complex steps
(exact to round-off, the term functions being analytic), so it is the Hessian of the
Lagrangian bordered by the constraint Jacobian: the KKT matrix.  Used by the planar
energy method (:mod:`.energy_planar`) and the director model (:mod:`.director`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

__all__ = ["KKTSystem", "Term"]

_H = 1e-30


@dataclass
class Term:
    """One kind of local contribution: ``fun(vals)`` (..., nt, nl) -> row contributions (..., nt, nl)
    to the global rows ``idx`` (nt, nl) from the local unknowns v[idx]."""

    name: str
    idx: np.ndarray
    fun: object


class KKTSystem:
    """Residual, sparse Jacobian, damped Newton and load continuation over ``self.terms``.

    A subclass sets ``terms``, ``n`` (unknowns), ``row_scale`` (per row: the factor that turns
    the residual into an equivalent length, m) and ``initial_guess()``; ``_lam_scale`` (the load
    factor of the continuation) is read by its load terms.
    """

    terms: list
    n: int
    row_scale: np.ndarray
    _lam_scale: float = 1.0

    def residual(self, v: np.ndarray) -> np.ndarray:
        F = np.zeros(self.n)
        for t in self.terms:
            F += np.bincount(t.idx.ravel(), weights=np.real(t.fun(v[t.idx])).ravel(), minlength=self.n)
        return F

    def residuals(self, X: np.ndarray) -> np.ndarray:
        """:meth:`residual` of several states at once: ``X`` (b, n) -> (b, n)."""
        X = np.asarray(X, dtype=float)
        b, n = X.shape
        F = np.zeros(b * n)
        off = (n * np.arange(b))[:, None, None]
        for t in self.terms:
            vals = np.real(t.fun(X[:, t.idx]))
            F += np.bincount((t.idx[None] + off).ravel(), weights=vals.ravel(), minlength=b * n)
        return F.reshape(b, n)

    def jacobian(self, v: np.ndarray) -> sp.csc_matrix:
        data, rows, cols = [], [], []
        for t in self.terms:
            V = v[t.idx].astype(complex)
            nl = t.idx.shape[1]
            lanes = np.repeat(V[None], nl, axis=0)
            lanes[np.arange(nl), :, np.arange(nl)] += 1j * _H
            D = np.imag(t.fun(lanes)) / _H  # (col, nt, row)
            data.append(D.ravel())
            rows.append(np.broadcast_to(t.idx[None, :, :], D.shape).ravel())
            cols.append(np.broadcast_to(t.idx.T[:, :, None], D.shape).ravel())
        J = sp.coo_matrix((np.concatenate(data), (np.concatenate(rows), np.concatenate(cols))), shape=(self.n, self.n))
        return J.tocsc()

    def newton(self, v0: np.ndarray, *, tol: float, max_iterations: int, max_halvings: int = 12):
        v = np.array(v0, dtype=float)

        def norm(F):
            return float(np.max(np.abs(F * self.row_scale))) if np.all(np.isfinite(F)) else np.inf

        F = self.residual(v)
        res = norm(F)
        for it in range(max_iterations + 1):
            if res <= tol:
                return v, True, it, res, "converged"
            if it == max_iterations:
                break
            J = self.jacobian(v)
            try:
                dv = spla.splu(J).solve(-F)
            except RuntimeError:
                return v, False, it, res, f"singular KKT matrix at iteration {it}"
            t = 1.0
            for _ in range(max_halvings):
                vt = v + t * dv
                Ft = self.residual(vt)
                rt = norm(Ft)
                if rt < res:
                    break
                t *= 0.5
            else:
                ok = res <= 100 * tol
                return v, ok, it, res, "converged (round-off floor)" if ok else "no residual decrease"
            v, F, res = vt, Ft, rt
        return v, False, max_iterations, res, f"not converged in {max_iterations} iterations"

    def solve(self, tol: float, max_iterations: int, ramps=(1, 4, 16), v0=None, ramp: str = "load"):
        """Newton with the tensions (``ramp="load"``) or the friction (``"friction"``) ramped in
        1, then 4, 16 ... steps; (v, converged, iterations, residual, message, attempts)."""
        attr = "_lam_scale" if ramp == "load" else "_fr_scale"
        attempts, total = [], 0
        start = self.initial_guess() if v0 is None else v0
        last = None
        for nsteps in ramps:
            v = start.copy()
            ok = True
            steps = []
            for i in range(1, nsteps + 1):
                setattr(self, attr, i / nsteps)
                v2, ok, it, res, msg = self.newton(v, tol=tol, max_iterations=max_iterations)
                total += it
                last = (v2, res, msg)
                steps.append(
                    {"load_factor": i / nsteps, "iterations": it, "residual": res, "converged": ok, "message": msg}
                )
                if not ok:
                    break
                v = v2
            attempts.append({"ramp_steps": nsteps, "converged": ok, "steps": steps})
            if ok:
                setattr(self, attr, 1.0)
                return v, True, total, last[1], f"converged ({nsteps} {ramp} step(s))", attempts
        setattr(self, attr, 1.0)
        return (
            last[0],
            False,
            total,
            last[1],
            (
                f"not converged: {total} Newton iterations in {len(attempts)} attempt(s), "
                f"last residual {last[1]:.3e} m ({last[2]})"
            ),
            attempts,
        )
