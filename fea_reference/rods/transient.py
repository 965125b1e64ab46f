"""Time integration of the director model: a variational (discrete Lagrangian) midpoint scheme.

With the discrete Lagrangian L_d(q0, q1) = dt [T(q_m, (q1 - q0)/dt) - Pi(q_m)], q_m the
midpoint, the constrained discrete Euler-Lagrange equations in momentum form (SHAKE:
the constraint impulse acts at the known state, the constraints are met at the new one)

    p_n + D1 L_d(q_n, q_{n+1}) - dt G(q_n)^T lambda_n + dt/2 f_d = 0,   g(q_{n+1}) = 0
    p_{n+1} = D2 L_d(q_n, q_{n+1}) + dt/2 f_d

are solved per step by Newton for (q_{n+1}, lambda_n); f_d = -C (q_{n+1} - q_n)/dt is the
optional Rayleigh damping (discrete Lagrange-d'Alembert).  Without damping the scheme is
symplectic and momentum-consistent: its energy error stays bounded, O(dt^2), without drift
(measured and reported per run), and second order in dt.  T(q, q-dot) is the exact kinetic
energy of the discretisation, including the rods' sliding (a configuration-dependent mass);
Pi includes the actuators' dead load T(t) sum l at the midpoint time, so a tension step or
release is a time-dependent potential whose work, sum T (pull-in increment), is recorded.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

__all__ = ["integrate", "energies", "Stepping", "PREVIOUS_STEPPING"]

_H = 1e-30


@dataclass(frozen=True)
class Stepping:
    """How each step's Newton iteration is run (the scheme, its equations and ``newton_tol`` are not
    changed by these: only how many iterations and factorizations reach the tolerance).

    The iteration is a modified Newton from the constant-velocity predictor 2 x_n - x_{n-1}: the
    sparse LU of the step Jacobian is kept across iterations and steps and refreshed (at the current
    iterate) when the scaled residual contracts by less than ``refactor_ratio`` (in (0, 1)) in an
    iteration.  Measured side by side (``python -m validation.bench rods_dynamics --compare
    [--refactor-ratio 0.5]``, 2 cores, load 2.3, medians of 3): 0.5 instead of 0.25 trades more
    iterations for fewer factorizations (40 instead of 100 on the quick report's 0.32 s record, 7.1
    instead of 5.8 iterations per step): 7.9 against 8.0 ms per step there, 10.4 against 11.4 at 4
    elements per spacing, but 27 against 19 on the spatial path; so 0.25 stays the default.  A
    quadratic (constant-acceleration) predictor and Anderson mixing of the iterates were tried and
    did not reduce the iterations.

    ``fused_kinetic`` (the planar path): the rods' kinetic terms as one vectorised term each for the
    rod nodes and the rods behind the plate (:func:`.planar_dynamics.planar_kinetic_terms`), the same
    kinetic rows at round-off for a sixth of their cost per iteration (0.2 against 1.35 ms): the quick
    record 8.0 against 10.8 ms per step, 11.4 against 13.4 at 4 elements per spacing, the same
    iterations and factorizations, the disk positions within 3e-16 m of the previous path's."""

    refactor_ratio: float = 0.25
    fused_kinetic: bool = True

    def __post_init__(self) -> None:
        from vp_model.results import InputError

        r = self.refactor_ratio
        if not isinstance(r, (int, float)) or isinstance(r, bool) or not 0.0 < r < 1.0:
            raise InputError(f"Stepping.refactor_ratio must be a number in (0, 1), got {r!r}", field="refactor_ratio")
        if not isinstance(self.fused_kinetic, bool):
            raise InputError(
                f"Stepping.fused_kinetic must be True or False, got {self.fused_kinetic!r}", field="fused_kinetic"
            )


#: the previous path's stepping (kept for the benchmark and the tests)
PREVIOUS_STEPPING = Stepping(refactor_ratio=0.25, fused_kinetic=False)


def energies(model, v: np.ndarray) -> tuple[float, float]:
    """(elastic, gravitational) energy (J) of state ``v``, as the director model's potential
    (trapezoidal wire weights, disks at their core node, the pulled-in length at the plate)."""
    lay, N = model.lay, model.N
    g = np.asarray(lay.gravity, float)
    P0, D, h = v[model.P0], v[model.D0], model.h_core
    el = 0.0
    for i, (_, j, k) in enumerate(((0, 1, 2), (1, 2, 0), (2, 0, 1))):
        kap = (np.sum(D[:-1, k] * D[1:, j], axis=1) - np.sum(D[:-1, j] * D[1:, k], axis=1)) / (2 * h)
        el += float(np.sum(0.5 * h * model.K_core[i] * kap**2))
    grav = -float(np.sum(lay.core_rho_a * _trapezoid(h)[:, None] * (P0 @ g)[:, None])) / 1.0
    grav -= float(np.sum(lay.disk_mass_kg * (P0[model.stations] @ g)))
    for r in range(lay.n_rods):
        P, T, ell = v[model.PR[r]], v[model.TR[r]], v[model.ELL[r]]
        he = np.repeat(ell / N, N)
        el += float(np.sum(0.5 * lay.rod_ei[r] / he * np.sum((T[1:] - T[:-1]) ** 2, axis=1)))
        grav -= float(np.sum(lay.rod_rho_a[r] * _trapezoid(he) * (P @ g)))
        grav += float(model.pulled_weight[r] * np.sum(ell))
    return el, grav


def _trapezoid(h: np.ndarray) -> np.ndarray:
    w = np.zeros(len(h) + 1)
    w[:-1] += 0.5 * h
    w[1:] += 0.5 * h
    return w


def _assemble_rows(terms, q0, q1, dt, n):
    """(D1 rows, D2 rows, kinetic energy at the midpoint) of the kinetic terms."""
    qm, vv = 0.5 * (q0 + q1), (q1 - q0) / dt
    d1 = np.zeros(n)
    d2 = np.zeros(n)
    kin = 0.0
    for idx, fun in terms:
        dq, dv = fun(qm[idx], vv[idx])
        d1 += np.bincount(idx.ravel(), weights=(0.5 * dt * dq - dv).ravel(), minlength=n)
        d2 += np.bincount(idx.ravel(), weights=(0.5 * dt * dq + dv).ravel(), minlength=n)
        kin += 0.5 * float(np.sum(dv * vv[idx]))
    return d1, d2, kin


def _assemble_d1(terms, q0, q1, dt, n):
    """The D1 rows of :func:`_assemble_rows` alone (the Newton residual needs nothing else)."""
    qm, vv = 0.5 * (q0 + q1), (q1 - q0) / dt
    d1 = np.zeros(n)
    for idx, fun in terms:
        dq, dv = fun(qm[idx], vv[idx])
        d1 += np.bincount(idx.ravel(), weights=(0.5 * dt * dq - dv).ravel(), minlength=n)
    return d1


def _kinetic_jacobian(terms, q0, q1, dt, n):
    """d(D1 rows)/dq1 by element complex steps (sparse n x n)."""
    rows, cols, data = [], [], []
    for idx, fun in terms:
        nl = idx.shape[1]
        e = np.zeros((nl,) + idx.shape, dtype=complex)
        e[np.arange(nl), :, np.arange(nl)] = 1j * _H
        qm = 0.5 * (q0[idx] + q1[idx]) + 0.5 * e
        vv = (q1[idx] - q0[idx]) / dt + e / dt
        dq, dv = fun(qm, vv)
        D = np.imag(0.5 * dt * dq - dv) / _H
        data.append(D.ravel())
        rows.append(np.broadcast_to(idx[None, :, :], D.shape).ravel())
        cols.append(np.broadcast_to(idx.T[:, :, None], D.shape).ravel())
    return sp.coo_matrix((np.concatenate(data), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)).tocsr()


def _nodal_kinetic(model, x, p_mom, kinetic) -> float:
    """Kinetic energy at a step (J): 1/2 p . v with v the velocity tangent to the constraints whose
    momentum is p (the KKT solve [M G^T; G 0] [v; mu] = [p; 0]); for a linear system this is the
    energy the midpoint scheme conserves exactly."""
    from .linearise import mass_matrix_from_terms

    npr = model.n_primal
    if not np.any(p_mom):
        return 0.0
    M = mass_matrix_from_terms(kinetic, x, npr)
    G = model.jacobian(x).tocsr()[npr:][:, :npr]
    A = sp.bmat([[M, G.T], [G, None]], format="csc")
    sol = spla.spsolve(A, np.concatenate([p_mom, np.zeros(G.shape[0])]))
    return 0.5 * float(p_mom @ sol[:npr])


def integrate(
    model,
    x0: np.ndarray,
    kinetic,
    tension_fun,
    *,
    t_end_s: float,
    dt_s: float,
    dt_out_s: float,
    damping: sp.spmatrix | None = None,
    newton_tol: float = 1e-10,
    max_iterations: int = 25,
    energy_every_s: float = 0.01,
    stepping: Stepping | None = None,
    debug: bool = False,
) -> dict:
    """Integrate from rest at ``x0`` (primal state and multiplier guess) to ``t_end_s``.

    ``tension_fun(t)`` -> each rod's actuator force (N) at time t (s).  Returns a dict of the
    sampled outputs (every ``dt_out_s``), energies, works and statistics; ``success`` False with
    the step, iterations and residual in ``message`` when Newton fails (the samples up to
    there are kept).  ``stepping``: the Newton iteration's LU refresh rule (:class:`Stepping`;
    default ``Stepping()``; :data:`PREVIOUS_STEPPING` the previous path's).
    """
    t_start = time.perf_counter()
    stepping = Stepping() if stepping is None else stepping
    refactor_ratio = stepping.refactor_ratio
    n, npr = model.n, model.n_primal
    sub = max(1, int(round(dt_out_s / dt_s)))
    dt = dt_out_s / sub
    n_steps = int(round(t_end_s / dt))
    # the energies need a KKT solve (the velocity from the momentum): every energy_every_s only
    energy_stride = max(1, int(round(energy_every_s / dt_out_s)))
    x = np.array(x0, float)
    q0 = x[:npr].copy()
    p_mom = np.zeros(npr)
    C = damping
    scale = model.row_scale.copy()
    scale[:npr] = scale[:npr] / dt  # impulse rows -> force rows -> equivalent length
    lengths = model.rod_lengths(x)
    out_t, out_disk, out_kin, out_el, out_gr, out_w = [0.0], [model.disk_positions(x).copy()], [0.0], [], [], [0.0]
    el, gr = model.energies(x)
    out_el.append(el)
    out_gr.append(gr)
    work = 0.0
    iters_total = 0
    factorizations = 0
    lu = None
    x_prev = None
    ok, msg = True, "integrated"

    def static_rows(xs):
        return model.residual(xs)

    for step in range(n_steps):
        t_mid = (step + 0.5) * dt
        model.set_tensions(tension_fun(t_mid))
        x1 = x.copy()
        if x_prev is not None:  # constant-velocity predictor (multipliers too)
            x1 = 2.0 * x - x_prev
        res_hist = []
        for it in range(max_iterations + 1):
            q1 = x1[:npr]
            xm = x1.copy()
            xm[:npr] = 0.5 * (q0 + q1)
            Fm, F1 = model.residuals(np.stack([xm, x1]))
            d1 = _assemble_d1(kinetic, q0, q1, dt, npr)
            vv = (q1 - q0) / dt
            fd = -(C @ vv) if C is not None else 0.0
            R = np.empty(n)
            R[:npr] = p_mom + d1 - 0.5 * dt * Fm[:npr] + 0.5 * dt * fd
            R[npr:] = F1[npr:]
            res = float(np.max(np.abs(R * scale)))
            res_hist.append(res)
            if res <= newton_tol:
                break
            if it == max_iterations or not np.isfinite(res):
                ok = False
                break
            if lu is None or (it >= 1 and res > refactor_ratio * res_hist[-2]):
                J_m = model.jacobian(xm).tocsr()  # its constraint rows at q_m stand for G(q_1)
                J_1 = J_m
                top = _kinetic_jacobian(kinetic, q0, q1, dt, npr) - 0.25 * dt * J_m[:npr][:, :npr]
                if C is not None:
                    top = top - 0.5 * C
                A = sp.bmat([[top, -0.5 * dt * J_m[:npr][:, npr:]], [J_1[npr:][:, :npr], None]], format="csc")
                lu = spla.splu(A)
                factorizations += 1
            x1 = x1 - lu.solve(R)
        iters_total += it
        if not ok:
            msg = (
                f"Newton did not converge at step {step + 1} (t = {(step + 1) * dt:.6g} s) in {it} "
                f"iterations, residual {res:.3e} m (tolerance {newton_tol:.1e} m)"
            )
            break
        q1 = x1[:npr]
        _, d2, _ = _assemble_rows(kinetic, q0, q1, dt, npr)
        xm = x1.copy()
        xm[:npr] = 0.5 * (q0 + q1)
        vv = (q1 - q0) / dt
        fd = -(C @ vv) if C is not None else 0.0
        p_mom = d2 - 0.5 * dt * static_rows(xm)[:npr] + 0.5 * dt * fd
        new_len = model.rod_lengths(x1)
        work += float(np.sum(model.rod_tension * (lengths - new_len)))
        lengths = new_len
        x_prev = x
        x, q0 = x1, x1[:npr].copy()
        if debug:
            print(step, it, [f"{r:.1e}" for r in res_hist])
        if (step + 1) % sub == 0 or step + 1 == n_steps:
            out_t.append((step + 1) * dt)
            out_disk.append(model.disk_positions(x).copy())
            out_w.append(work)
            if len(out_t) % energy_stride == 1 or step + 1 == n_steps:
                out_kin.append(_nodal_kinetic(model, x, p_mom, kinetic))
                el, gr = model.energies(x)
            else:
                out_kin.append(np.nan)
                el = gr = np.nan
            out_el.append(el)
            out_gr.append(gr)
    return {
        "success": ok,
        "message": msg,
        "t": np.array(out_t),
        "disk_positions_m": np.array(out_disk),
        "kinetic_j": np.array(out_kin),
        "elastic_j": np.array(out_el),
        "gravity_j": np.array(out_gr),
        "tension_work_j": np.array(out_w),
        "steps": step + 1 if n_steps else 0,
        "newton_iterations": iters_total,
        "factorizations": factorizations,
        "stepping": {"refactor_ratio": stepping.refactor_ratio, "fused_kinetic": stepping.fused_kinetic},
        "dt_s": dt,
        "wall_time_s": time.perf_counter() - t_start,
        "final_state": x,
    }
