"""Kinetic energy of the director model (:mod:`.director`): local terms (idx, fun(q, v) -> (dT/dq, dT/dv)).

Core nodes: lumped mass (trapezoidal wire mass + disk mass at the stations) and rotary inertia
as director inertia 1/2 sum_i E_i |d_i-dot|^2, E_i = tr(J)/2 - J_i (J the principal inertia of
the disk and the core's section at the node: exact for a rigid body).  Rod nodes: their wire's
trapezoidal mass moving with the material velocity p-dot + t sigma-dot (sigma the node's
material coordinate, the rod length beyond it to the end disk: the rods' sliding inertia) and
the section's rotary inertia on t-dot.  Behind the plate: the pulled-in length (plus the
actuator mass) moving axially with the pull-in rate.
"""

from __future__ import annotations

import numpy as np

__all__ = ["kinetic_terms", "rod_node_tables"]


def rod_node_tables(n_spans: int, n_el: int) -> tuple[np.ndarray, np.ndarray]:
    """(A, C), each (n_spans n_el + 1, n_spans), of a rod with ``n_el`` elements per span: node j's
    trapezoidal length is sum_k A[j, k] l_k and its material coordinate's rate sum_k C[j, k] l-dot_k
    (sigma_j = the rod length beyond node j to the end disk)."""
    T, N = n_spans, n_el
    nn = T * N + 1
    A = np.zeros((nn, T))
    C = np.zeros((nn, T))
    for k in range(T):
        A[k * N : (k + 1) * N, k] += 0.5 / N
        A[k * N + 1 : (k + 1) * N + 1, k] += 0.5 / N
    for j in range(nn):
        k, i = divmod(j, N)
        if k < T:
            C[j, k] = 1.0 - i / N
            C[j, k + 1 :] = 1.0
    return A, C


def kinetic_terms(model, design=None) -> list:
    """Local kinetic-energy terms: list of (idx (nt, nl), fun(q, v) -> (dT/dq, dT/dv), each (..., nt, nl))."""
    from vp_model.design import disk_rigid_bodies

    lay, N = model.lay, model.N
    nd = lay.n_disks
    n0 = nd * N
    h0 = model.h_core
    trib = np.zeros(n0 + 1)
    trib[:-1] += 0.5 * h0
    trib[1:] += 0.5 * h0
    m = lay.core_rho_a * trib
    m[model.stations] += lay.disk_mass_kg
    # principal inertia per core node: the core's section (rho I, rho I, rho J_p per length) + disks
    J = np.zeros((n0 + 1, 3))
    if design is not None:
        core = design.segments[0].core
        i_area = np.pi * core.diameter_m**4 / 64.0  # m^4
        rho_i = core.material.density_kg_m3 * i_area  # kg m per m of wire
        J += trib[:, None] * rho_i * np.array([1.0, 1.0, 2.0])[None, :]
        _, Jd = disk_rigid_bodies(design)
        J[model.stations] += Jd
    E = 0.5 * np.sum(J, axis=1, keepdims=True) - J
    E = np.maximum(E, 0.0)
    out = []
    idx = np.concatenate([model.P0, model.D0.reshape(n0 + 1, 9)], axis=1)
    diag = np.concatenate([np.repeat(m[:, None], 3, axis=1), np.repeat(E, 3, axis=1)], axis=1)
    out.append((idx, _diagonal(diag)))
    groups: dict[int, list] = {}
    for r in range(lay.n_rods):
        T = model.term_r[r]
        nn = T * N + 1
        A, C = rod_node_tables(T, N)
        idx = np.concatenate([model.PR[r], model.TR[r], np.repeat(model.ELL[r][None, :], nn, axis=0)], axis=1)
        # the wire's rotary (bending) inertia rho I per length at nominal span lengths
        rho_i = 0.0
        if design is not None:
            w = design.rod(lay.names[r][0]).wire
            rho_i = w.material.density_kg_m3 * np.pi * w.diameter_m**4 / 64.0 * lay.count[r]
        Jt = rho_i * (A @ lay.spans_m[:T])
        L_r = float(np.sum(lay.spans_m[:T]))
        groups.setdefault(T, []).append(
            (
                idx,
                lay.rod_rho_a[r] * A,
                C,
                Jt,
                model.ELL[r],
                lay.rod_rho_a[r],
                L_r,
                model.actuator_mass * lay.count[r],
            )
        )
    for gr in groups.values():  # rods ending at the same disk: one term each
        idx = np.concatenate([g[0] for g in gr])
        out.append((idx, _rod_kinetic(*(np.concatenate([g[i] for g in gr]) for i in (1, 2, 3)))))
        out.append(
            (
                np.stack([g[4] for g in gr]),
                _behind_plate(*(np.array([g[i] for g in gr])[:, None] for i in (5, 6, 7))),
            )
        )
    return out


# ---------------------------------------------------------------------- kinetic term functions
def _diagonal(diag):
    """T = 1/2 sum diag * v^2 (constant mass)."""

    def fun(q, v):
        return 0.0 * v, diag * v

    return fun


def _rod_kinetic(A, C, Jt):
    """T = 1/2 m(l) |p-dot + t (C l-dot)|^2 + 1/2 J |t-dot|^2 per rod node, m = A l (A already
    times rho A), J the section's rotary inertia at the node (kg m^2)."""

    def fun(q, v):
        t, ell = q[..., 3:6], q[..., 6:]
        pd, ld = v[..., 0:3], v[..., 6:]
        m = np.sum(A * ell, axis=-1)[..., None]
        s = np.sum(C * ld, axis=-1)[..., None]
        w = pd + t * s
        tw = np.sum(t * w, axis=-1, keepdims=True)
        w2 = np.sum(w * w, axis=-1, keepdims=True)
        dq = np.concatenate([0.0 * pd, m * s * w, 0.5 * w2 * A + 0.0 * ell], axis=-1)
        dv = np.concatenate([m * w, Jt[:, None] * v[..., 3:6], m * tw * C], axis=-1)
        return dq, dv

    return fun


def _behind_plate(rho_a, length, m_act):
    """T = 1/2 (rho A (L - sum l) + m_act) (sum l-dot)^2: the rod behind the plate (and actuator)."""

    def fun(q, v):
        S = np.sum(v, axis=-1, keepdims=True)
        mu = rho_a * (length - np.sum(q, axis=-1, keepdims=True)) + m_act
        return -0.5 * rho_a * S * S + 0.0 * q, mu * S + 0.0 * v

    return fun
