"""Generalised symmetric eigenproblems K x = lambda M x for the FE models.

Mode labels, shape normalisation and the alignment of degenerate pairs live beside
:class:`~vp_model.results.ModalResult` in :mod:`vp_model.results` (one rule for every
model); ``classify_mode``, ``normalise_shape`` and ``align_degenerate_modes`` are
re-exported here for existing imports (``classify_mode`` is
:func:`vp_model.results.label_mode`).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from vp_model.results import InputError, align_degenerate_modes, normalise_shape
from vp_model.results import label_mode as classify_mode

__all__ = [
    "lowest_modes_shift_invert",
    "lowest_modes_factorised",
    "shifted_factor",
    "factor_matrix",
    "shifted_matrix",
    "cholmod_factor",
    "cholmod_available",
    "FACTORS",
    "NotPositiveDefinite",
    "lowest_modes_lobpcg",
    "rigid_body_modes",
    "classify_mode",
    "normalise_shape",
    "align_degenerate_modes",
]


def lowest_modes_shift_invert(
    K, M, n_modes: int, sigma: float | None = None, tol: float = 1e-10
) -> tuple[np.ndarray, np.ndarray]:
    """The ``n_modes`` lowest eigenpairs of K x = lambda M x by shift-invert Lanczos.

    ``sigma`` (rad^2/s^2) is the explicit shift; ``None`` chooses a small negative
    shift ``-1e-6 * |diag K| / |diag M|`` scaled to the problem so that
    K - sigma M is positive definite (the factorisation never hits a zero pivot, and the
    eigenvalues nearest sigma are the lowest).  Returns ``(frequencies_hz, vectors)``
    ascending, vectors M-orthonormal, shape (n_dofs, n_modes).
    """
    if sigma is None:
        dk = np.abs(sp.csc_matrix(K).diagonal()).mean()
        dm = np.abs(sp.csc_matrix(M).diagonal()).mean() or 1.0
        sigma = -1e-6 * dk / dm
    freqs, vecs, _ = lowest_modes_factorised(K, M, n_modes, sigma, permc_spec="COLAMD", tol=tol)
    return freqs, vecs


def rigid_body_modes(points: np.ndarray) -> np.ndarray:
    """The six rigid-body displacement fields of 3D elasticity at ``points`` (3, n).

    Returned as (3 n, 6) with the DOFs interleaved per point (x0 y0 z0 x1 ...): three
    translations and three rotations about the centroid.  pyamg's smoothed aggregation
    uses them as the near-null space of elasticity.
    """
    p = np.asarray(points, dtype=float)
    n = p.shape[1]
    c = p - p.mean(axis=1, keepdims=True)
    B = np.zeros((3 * n, 6))
    for k in range(3):
        B[k::3, k] = 1.0
    x, y, z = c
    B[0::3, 3], B[1::3, 3] = -y, x  # about z
    B[1::3, 4], B[2::3, 4] = -z, y  # about x
    B[0::3, 5], B[2::3, 5] = z, -x  # about y
    return B


def lowest_modes_lobpcg(
    K,
    M,
    n_modes: int,
    near_null: np.ndarray | None = None,
    tol: float = 1e-8,
    maxiter: int = 400,
    extra: int = 4,
    seed: int = 0,
) -> tuple[np.ndarray, np.ndarray, dict]:
    """The ``n_modes`` lowest eigenpairs of K x = lambda M x by LOBPCG with an AMG preconditioner.

    For problems too large to factorise: pyamg's smoothed-aggregation hierarchy of K
    (``near_null`` = rigid-body modes, shape (n, k), improves it a lot for elasticity)
    preconditions scipy's LOBPCG on a block of ``n_modes + extra`` vectors.  Returns
    ``(frequencies_hz, vectors, info)`` ascending, vectors M-orthonormal; ``info`` has
    the iteration count and the relative residual norms.  Raises ``RuntimeError`` if the
    wanted pairs do not meet ``tol`` within ``maxiter`` iterations.
    """
    import pyamg

    if n_modes < 1:
        raise InputError(f"n_modes must be >= 1, got {n_modes}", field="n_modes")
    K = sp.csr_matrix(K)
    M = sp.csr_matrix(M)
    n = K.shape[0]
    k = n_modes + max(extra, 0)
    if 5 * k >= n:
        raise InputError(f"LOBPCG needs dofs >> modes: dofs = {n}, block = {k}; use shift-invert", field="eigensolver")
    ml = pyamg.smoothed_aggregation_solver(K, B=near_null, max_coarse=2000)
    prec = ml.aspreconditioner(cycle="V")
    rng = np.random.default_rng(seed)
    X = rng.standard_normal((n, k))
    vals, vecs, hist = spla.lobpcg(
        K, X, B=M, M=prec, tol=tol, maxiter=maxiter, largest=False, retResidualNormsHistory=True
    )
    order = np.argsort(vals)
    vals, vecs = vals[order], vecs[:, order]
    vals, vecs = vals[:n_modes], vecs[:, :n_modes]
    res = np.linalg.norm(K @ vecs - (M @ vecs) * vals, axis=0) / np.maximum(np.linalg.norm(K @ vecs, axis=0), 1e-300)
    info = {"iterations": len(hist), "relative_residuals": res.tolist(), "amg_levels": len(ml.levels)}
    if np.any(res > 100 * tol):
        raise RuntimeError(f"LOBPCG did not converge in {maxiter} iterations: relative residuals {res}")
    freqs = np.sqrt(np.clip(vals, 0.0, None)) / (2 * math.pi)
    return freqs, vecs, info


#: Direct factorisations of K - sigma M for shift-invert: "auto" = sparse Cholesky
#: (CHOLMOD) when it is importable and the matrix is SPD, else SuperLU.
FACTORS = ("auto", "cholmod", "superlu")


def cholmod_available() -> bool:
    """Whether the CHOLMOD sparse Cholesky (from the ``kvxopt`` wheel) can be imported."""
    try:
        from kvxopt import cholmod  # noqa: F401
    except ImportError:
        return False
    return True


class NotPositiveDefinite(ArithmeticError):
    """The shifted matrix K - sigma M has a non-positive pivot (sigma above the lowest eigenvalue)."""


def cholmod_factor(A) -> tuple:
    """Supernodal sparse Cholesky P A P^T = L L^T of the SPD matrix ``A`` by CHOLMOD.

    CHOLMOD comes with the ``kvxopt`` wheel (SuiteSparse with OpenBLAS, AMD fill
    ordering); only the lower triangle of ``A`` is passed.  Returns ``(solve, info)``:
    ``solve(b)`` for a 1-D ``b`` and a dict naming the solver.  Raises ``ImportError``
    if kvxopt is missing and :class:`NotPositiveDefinite` if ``A`` is not SPD.
    """
    from kvxopt import cholmod, matrix, spmatrix

    n = A.shape[0]
    low = sp.tril(A, format="coo")
    kv = spmatrix(
        matrix(np.ascontiguousarray(low.data, dtype=float)),
        matrix(np.ascontiguousarray(low.row, dtype=np.int64)),
        matrix(np.ascontiguousarray(low.col, dtype=np.int64)),
        (n, n),
    )
    del low
    old = dict(cholmod.options)
    cholmod.options["supernodal"] = 2
    try:
        F = cholmod.symbolic(kv, uplo="L")
        try:
            cholmod.numeric(kv, F)
            # a supernodal factorisation that met a non-positive pivot stops there and is
            # only refused at the first solve: probe it now
            probe = matrix(np.ones(n))
            cholmod.solve(F, probe)
        except ArithmeticError as exc:
            raise NotPositiveDefinite(f"CHOLMOD: K - sigma M is not positive definite ({exc})") from None
        if not np.all(np.isfinite(np.array(probe))):
            raise NotPositiveDefinite("CHOLMOD: K - sigma M is not positive definite (non-finite solve)")
    finally:
        cholmod.options.clear()
        cholmod.options.update(old)
    del kv

    def solve(b: np.ndarray) -> np.ndarray:
        X = matrix(np.array(b, dtype=float).reshape(-1))
        cholmod.solve(F, X)
        return np.array(X).reshape(-1)

    return solve, {
        "factor": "cholmod",
        "factor_library": "CHOLMOD (SuiteSparse, kvxopt wheel), supernodal LL^T",
        "ordering": "AMD",
    }


def shifted_matrix(K, M, sigma: float):
    """K - sigma M (CSC), exactly as :func:`shifted_factor` forms it: the same operations give
    the same floating-point entries, so ``K - shifted_matrix(K, M, sigma)`` is the shift that
    the factor holds (sigma M less what rounding lost against K's stiff entries), exactly."""
    return (sp.csc_matrix(K) - sigma * sp.csc_matrix(M)).tocsc()


def factor_matrix(A, factor: str = "auto", permc_spec: str = "MMD_AT_PLUS_A") -> tuple:
    """``(solve, info)``: a direct factorisation of the sparse matrix ``A`` (``factor`` one of
    :data:`FACTORS`: CHOLMOD when importable and ``A`` is SPD, else SuperLU with ``permc_spec``).
    ``solve(b)`` for a 1-D ``b``; ``info`` names the factorisation (``factor``), why CHOLMOD was
    not used (``factor_fallback``) and its time (``factor_time_s``)."""
    import time

    if factor not in FACTORS:
        raise InputError(f"factor must be one of {', '.join(FACTORS)}, got {factor!r}", field="factor")
    A = sp.csc_matrix(A)
    t0 = time.perf_counter()
    info: dict = {}
    solve = None
    if factor in ("auto", "cholmod"):
        try:
            solve, info = cholmod_factor(A)
        except ImportError as exc:
            info = {"factor_fallback": f"CHOLMOD not importable ({exc}); install kvxopt"}
        except NotPositiveDefinite as exc:
            info = {"factor_fallback": str(exc)}
    if solve is None:
        lu = spla.splu(A, permc_spec=permc_spec)
        solve = lu.solve
        info.update(
            {
                "factor": "superlu",
                "factor_library": "SuperLU (scipy.sparse.linalg.splu)",
                "permc_spec": permc_spec,
                "lu_nnz": int(lu.L.nnz + lu.U.nnz),
            }
        )
    info["factor_time_s"] = time.perf_counter() - t0
    return solve, info


def shifted_factor(K, M, sigma: float, factor: str = "auto", permc_spec: str = "MMD_AT_PLUS_A") -> tuple:
    """``(solve, info)`` of :func:`factor_matrix` for K - sigma M (``sigma`` rad^2/s^2, formed by
    :func:`shifted_matrix`), as :func:`lowest_modes_factorised` makes it."""
    if factor not in FACTORS:
        raise InputError(f"factor must be one of {', '.join(FACTORS)}, got {factor!r}", field="factor")
    return factor_matrix(shifted_matrix(K, M, sigma), factor, permc_spec)


def lowest_modes_factorised(
    K,
    M,
    n_modes: int,
    sigma: float,
    permc_spec: str = "MMD_AT_PLUS_A",
    tol: float = 1e-10,
    factor: str = "superlu",
    factored: tuple | None = None,
) -> tuple[np.ndarray, np.ndarray, dict]:
    """Shift-invert Lanczos like :func:`lowest_modes_shift_invert`, with a chosen factorisation.

    ``factor`` is one of :data:`FACTORS`.  "superlu" is SciPy's SuperLU LU with the fill
    ordering ``permc_spec``: its default column ordering (COLAMD) ignores the symmetry
    of K - sigma M, and minimum degree on A^T + A (``"MMD_AT_PLUS_A"``) halves the fill
    and the time for the 3D solid model.  "cholmod" / "auto": with ``sigma`` below the
    lowest eigenvalue K - sigma M is symmetric positive definite, and a sparse Cholesky
    (:func:`cholmod_factor`) stores one triangle and needs no pivoting; it falls back
    to SuperLU when kvxopt is not importable or the matrix is not SPD, and
    ``info["factor"]`` says which ran (``info["factor_fallback"]`` why).  ``sigma``
    (rad^2/s^2) is explicit.  ``factored``: a ``(solve, info)`` of K - sigma M made
    already by :func:`shifted_factor` (the caller reuses it, e.g. for the static solve),
    in place of factorising here.  Returns ``(frequencies_hz, vectors, info)`` with the
    factorisation time in ``info`` (and the LU fill ``lu_nnz`` for SuperLU).  The
    Lanczos start vector is fixed (seeded), so repeated runs give identical frequencies.
    """
    import time

    if n_modes < 1:
        raise InputError(f"n_modes must be >= 1, got {n_modes}", field="n_modes")
    if factor not in FACTORS:
        raise InputError(f"factor must be one of {', '.join(FACTORS)}, got {factor!r}", field="factor")
    n = K.shape[0]
    if n_modes >= n - 1:
        raise InputError(f"n_modes = {n_modes} must be < dofs - 1 = {n - 1}", field="n_modes")
    K = sp.csc_matrix(K)
    M = sp.csc_matrix(M)
    solve, info = factored if factored is not None else shifted_factor(K, M, sigma, factor, permc_spec)
    info = dict(info)
    op = spla.LinearOperator((n, n), matvec=solve, dtype=float)
    # a fixed start vector: ARPACK's default is random, which makes two runs differ at 1e-10
    v0 = np.random.default_rng(12345).standard_normal(n)
    t1 = time.perf_counter()
    vals, vecs = spla.eigsh(K, k=n_modes, M=M, sigma=sigma, which="LM", OPinv=op, tol=tol, v0=v0)
    info["lanczos_time_s"] = time.perf_counter() - t1
    order = np.argsort(vals)
    vals, vecs = vals[order], vecs[:, order]
    if np.any(vals < -1e-8 * abs(vals).max()):
        raise RuntimeError(f"negative eigenvalues {vals[vals < 0]}: the model is not restrained")
    freqs = np.sqrt(np.clip(vals, 0.0, None)) / (2 * math.pi)
    return freqs, vecs, info
