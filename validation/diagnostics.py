"""Checks of a converged answer that may still be the wrong one: a converged Newton solve can sit
on a suspect branch.  Used by ``vpfea static`` (flags in the JSON and text) and the stability study.

* **sign-alternating contact forces**: the hole forces on one rod (each more than
  :data:`ALTERNATION_FRACTION` of its tension) change sign :data:`MIN_SIGN_CHANGES` or more
  times along the rod -- the signature of the paper contact's
  near-singular least squares (its rod 2-1 answer with gravity points the wrong way exactly so);
  a rod bent by its own tension presses its holes the same way, and the coupled contact's forces
  are smooth.
* **jumps along a tension sweep** (:func:`sweep_jumps`): a tip step much larger than its neighbours.

A curvature zig-zag rule was tried and dropped: with free holes the passive segment's curvature
legitimately changes sign and decays, so it flagged the better model.  Measured on the paper
contact: flagged are rod 1-1 30 N at regularization 1e-9 and rod 1-1 10 N at 0 (forces -11,
+6, -10 N), and rod 2-1 10 N / 20 N with gravity at the default 1e-3 (the case whose gravity
response points the wrong way); not flagged: rod 1-1 30 N, rod 2-2 10/30 N, the mixed cases and
rod 1-2 at the default.
"""

from __future__ import annotations

import numpy as np

__all__ = ["suspect_branch", "ALTERNATION_FRACTION"]

#: hole contact forces alternating in sign at every disk, each larger than this fraction of the
#: rod's tension, are flagged
ALTERNATION_FRACTION = 0.05
#: sign changes of the significant hole forces along one rod that are flagged
MIN_SIGN_CHANGES = 2


def sweep_jumps(tensions_n, tips_m, factor: float = 4.0, floor_m: float = 5e-3) -> list[int]:
    """Indices i of a tension sweep where the tip moved from point i-1 to i by more than ``factor``
    times the neighbouring steps (scaled by the tension steps) and more than ``floor_m``."""
    T = np.asarray(tensions_n, float)
    p = np.asarray(tips_m, float)
    if p.shape[0] < 3:
        return []
    step = np.linalg.norm(np.diff(p, axis=0), axis=1) / np.diff(T)
    out = []
    for i in range(step.size):
        nb = [step[j] for j in (i - 1, i + 1) if 0 <= j < step.size]
        if step[i] * (T[i + 1] - T[i]) > floor_m and step[i] > factor * max(nb):
            out.append(i + 1)
    return out


def suspect_branch(result, design, load=None, contact: str = "paper") -> list[str]:
    """Reasons to doubt a converged static answer (empty if none).  The contact-force rule is the
    paper contact's: its forces come from an under-determined least squares, and alternation is
    its null space at work.  The coupled contact's forces are Lagrange multipliers of an
    equilibrium with the rods' own elasticity: alternation there is physical (an S-shaped robot
    presses a passing rod both ways), so the rule is not applied to it."""
    out = []
    if contact != "paper":
        return out
    forces = getattr(result, "contact_forces_n", None) or {}
    tensions = dict(load.tensions_n) if load is not None else {}
    for rod, F in forces.items():
        F = np.asarray(F, float)[:-1]  # hole forces (the last row is the end-disk reaction)
        T = abs(tensions.get(rod, 0.0))
        if F.shape[0] < 3 or T == 0:
            continue
        # the hole forces' common direction (principal axis in the disk planes), signed per hole
        u, sv, vt = np.linalg.svd(F[:, :2], full_matrices=False)
        main = F[:, :2] @ vt[0]
        big = main[np.abs(main) > ALTERNATION_FRACTION * T]
        changes = int(np.sum(np.sign(big[:-1]) * np.sign(big[1:]) < 0))
        if changes >= MIN_SIGN_CHANGES:
            out.append(
                f"contact forces on rod {rod} change sign {changes} times along the rod "
                f"({', '.join(f'{x:+.2f}' for x in main)} N for T = {T:g} N): the signature of the paper "
                "contact's near-singular least squares; the answer may be on a wrong branch (compare "
                "--contact-model coupled)"
            )
    return out


def stiffness_eigenvalues(result, design, load, options) -> np.ndarray:
    """Eigenvalues of the paper VP's tangent stiffness K = -dQ/dq at a static answer (complex-step,
    both bending planes: a planar answer can be unstable out of plane), N m^2 units of Q per 1/m.
    A real part below zero is a direction in which the equilibrium is not a minimum."""
    from vp_model import cached_model

    q = np.asarray(result.curvatures_per_m, float)
    S = q.shape[0]
    n = 2 * S
    h = 1e-30
    model = cached_model(design, options.subsegments, options.lumping)
    X = q.reshape(-1)[None, :] + 1j * h * np.eye(n)
    Q = model.generalised_forces(X.reshape(n, S, 2), load, options.friction, planar=False).reshape(n, n)
    K = -(np.imag(Q).T / h)
    return np.linalg.eigvals(K)


def negative_stiffness(result, design, load, options) -> list[str]:
    """A flag when the paper VP's answer has negative tangent stiffness (not for the coupled
    contact, whose equilibrium is a constrained one: its stability is the KKT reduced Hessian)."""
    if options.contact != "paper" or not result.converged or result.curvatures_per_m is None:
        return []
    lam = stiffness_eigenvalues(result, design, load, options)
    scale = float(np.max(np.abs(lam))) or 1.0
    neg = np.real(lam)[np.real(lam) < -1e-9 * scale]
    if neg.size == 0:
        return []
    return [
        f"negative tangent stiffness at the solution ({neg.size} direction(s), down to {neg.min():.3g} "
        "N m^2 per 1/m): an unstable equilibrium (the robot would buckle away from it)"
    ]
