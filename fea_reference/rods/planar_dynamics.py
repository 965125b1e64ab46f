"""In-plane modes on the planar energy method (:mod:`.energy_planar`): the independent planar path.

The planar discrete-energy / KKT formulation (node positions x, z and tangent angles theta,
the rods' span lengths, mirror rods merged) gets its kinetic energy here, written apart from
the spatial director model's (:mod:`.director_kinetic`): core nodes with their trapezoidal wire
mass and the disks' mass on (x, z), the disks' and the core section's rotary inertia about y
on theta-dot; rod nodes with their (merged) wire mass moving with the material velocity
(x-dot + sin(theta) sigma-dot, z-dot + cos(theta) sigma-dot) and their section's rotary
inertia; the pulled-in length behind the plate moving with the pull-in rate.  The modes are
the same bordered pencil (:func:`.linearise.modes_about`) about the planar equilibrium: the
in-plane modes only, which on a planar case must equal the spatial model's in-plane modes to
their discretisation error (a check of both, the two sharing no element code).
"""

from __future__ import annotations

import numpy as np

from vp_model.design import disk_rigid_bodies

from .director_kinetic import _behind_plate, rod_node_tables
from .energy_planar import PlanarEnergy
from .linearise import mass_matrix_from_terms

__all__ = ["PlanarDynamics", "planar_kinetic_terms", "planar_mass_matrix"]


class PlanarDynamics(PlanarEnergy):
    """The planar energy method as a system :func:`.transient.integrate` can step: tensions per
    design rod, rod lengths, disk centres and energies (force control, actuator reading of T)."""

    def __init__(self, lay, design, *, tied: bool, n_el: int):
        super().__init__(lay, tied=tied, actuator=True, n_el=n_el)
        self.design = design
        self.rod_tension = np.array(lay.tension, float)  # per backbone, times count (N)
        self._group = {name: r for r, names in enumerate(lay.names) for name in names}
        self._order = [self._group[rod.name] for rod in design.rods]

    def set_tensions(self, tensions_n) -> None:
        """Each design rod's actuator force (N); mirror rods of one backbone must be equal."""
        T = np.zeros(self.lay.n_rods)
        for j, r in enumerate(self._order):
            T[r] = tensions_n[j]  # merged rods carry equal tensions (checked when the path is chosen)
        self.rod_tension = T * self.lay.count
        self.act_T[:] = self.rod_tension[self.act_rod]

    def rod_lengths(self, v: np.ndarray) -> np.ndarray:
        return np.array([float(np.sum(v[self.ELL[b + 1]])) for b in range(self.lay.n_rods)])

    def disk_positions(self, v: np.ndarray) -> np.ndarray:
        st = np.arange(1, self.lay.n_disks + 1) * self.N
        out = np.zeros((st.size, 3))
        out[:, 0], out[:, 2] = v[self.X[0][st]], v[self.Z[0][st]]
        return out

    def energies(self, v: np.ndarray) -> tuple[float, float]:
        """(elastic, gravitational) energy (J), as the energy method's potential."""
        lay, N = self.lay, self.N
        gx, gz = float(lay.gravity[0]), float(lay.gravity[2])
        rho = np.concatenate([[lay.core_rho_a], lay.rod_rho_a])
        el = grav = 0.0
        for b in range(lay.n_rods + 1):
            h = np.repeat(v[self.ELL[b]] / N, N)
            el += float(np.sum(0.5 * self.ei_b[b] * np.diff(v[self.TH[b]]) ** 2 / h))
            w = np.zeros(h.size + 1)
            w[:-1] += 0.5 * h
            w[1:] += 0.5 * h
            grav -= float(np.sum(rho[b] * w * (gx * v[self.X[b]] + gz * v[self.Z[b]])))
            if b:
                grav += float(self.act_W[self.act_rod == b - 1][0] * np.sum(v[self.ELL[b]])) if lay.term[b - 1] else 0.0
        p = self.disk_positions(v)
        grav -= float(np.sum(lay.disk_mass_kg * (gx * p[:, 0] + gz * p[:, 2])))
        return el, grav

    def kinetic_terms(self, design=None, fused: bool = True) -> list:
        return planar_kinetic_terms(self, self.design if design is None else design, fused=fused)


def planar_kinetic_terms(pe, design, actuator_mass_kg: float = 0.0, fused: bool = True) -> list:
    """Local kinetic terms (idx, fun(q, v) -> (dT/dq, dT/dv)) of a :class:`.energy_planar.PlanarEnergy`.

    ``fused`` (default): the rods' node terms as one term over every rod's nodes (the span-length
    columns padded to the longest rod's with zero weights: the same kinetic energy, one vectorised
    call instead of one per rod, the transient's kinetic rows and Jacobians at round-off of the
    per-rod terms of ``fused=False``)."""
    lay, N = pe.lay, pe.N
    nd = lay.n_disks
    h0 = np.repeat(np.asarray(lay.spans_m, float) / N, N)
    trib = np.zeros(nd * N + 1)
    trib[:-1] += 0.5 * h0
    trib[1:] += 0.5 * h0
    st = np.arange(1, nd + 1) * N
    m = lay.core_rho_a * trib
    m[st] += lay.disk_mass_kg
    core = design.segments[0].core
    J = core.material.density_kg_m3 * np.pi * core.diameter_m**4 / 64.0 * trib
    _, Jd = disk_rigid_bodies(design)
    J[st] += Jd[:, 1]  # about y
    idx = np.stack([pe.X[0], pe.Z[0], pe.TH[0]], axis=1)
    diag = np.stack([m, m, J], axis=1)
    out = [(idx, lambda q, v, d=diag: (0.0 * v, d * v))]
    rods, plates = [], []
    for r in range(lay.n_rods):
        b, T = r + 1, int(lay.term[r])
        nn = T * N + 1
        A, C = rod_node_tables(T, N)
        w = design.rod(lay.names[r][0]).wire
        Jt = w.material.density_kg_m3 * np.pi * w.diameter_m**4 / 64.0 * lay.count[r] * (A @ lay.spans_m[:T])
        idx = np.concatenate(
            [pe.X[b][:, None], pe.Z[b][:, None], pe.TH[b][:, None], np.repeat(pe.ELL[b][None, :], nn, axis=0)], axis=1
        )
        rods.append((idx, lay.rod_rho_a[r] * A, C, Jt))
        L = float(np.sum(lay.spans_m[:T]))
        plates.append((pe.ELL[b], lay.rod_rho_a[r], L, actuator_mass_kg * lay.count[r]))
    if fused and len(rods) > 1:
        return out + [_fused_rods(rods), _fused_plates(plates)]
    return out + [
        t
        for (idx, A, C, Jt), (ell, rho, L, m_act) in zip(rods, plates)
        for t in ((idx, _rod(A, C, Jt)), (ell[None, :], _behind_plate(rho, L, m_act)))
    ]


def _fused_plates(plates) -> tuple:
    """The rods behind the plate (:func:`.director_kinetic._behind_plate`) as one term, a row per rod,
    the span lengths padded with zero weights: T = 1/2 (rho A (L - sum l) + m_act) (sum l-dot)^2."""
    w = max(ell.size for ell, *_ in plates)
    idx = np.stack([np.concatenate([ell, np.repeat(ell[-1:], w - ell.size)]) for ell, *_ in plates])
    mask = np.stack([np.arange(w) < ell.size for ell, *_ in plates]).astype(float)
    rho = np.array([p[1] for p in plates])[:, None]
    L = np.array([p[2] for p in plates])[:, None]
    m_act = np.array([p[3] for p in plates])[:, None]

    def fun(q, v):
        S = np.sum(mask * v, axis=-1, keepdims=True)
        mu = rho * (L - np.sum(mask * q, axis=-1, keepdims=True)) + m_act
        return -0.5 * rho * S * S * mask + 0.0 * q, mu * S * mask + 0.0 * v

    return idx, fun


def _fused_rods(rods) -> tuple:
    """One node term over every rod: idx, A and C padded to the most spans with zero weights
    (a padded column repeats the row's last span-length index: its contributions are exact zeros)."""
    w = max(idx.shape[1] for idx, *_ in rods) - 3
    I, As, Cs = [], [], []
    for idx, A, C, _ in rods:
        pad = w - A.shape[1]
        I.append(np.concatenate([idx, np.repeat(idx[:, -1:], pad, axis=1)], axis=1))
        As.append(np.pad(A, ((0, 0), (0, pad))))
        Cs.append(np.pad(C, ((0, 0), (0, pad))))
    Jt = np.concatenate([J for *_, J in rods])
    return np.concatenate(I), _rod(np.concatenate(As), np.concatenate(Cs), Jt)


def planar_mass_matrix(pe, v: np.ndarray, design, actuator_mass_kg: float = 0.0):
    """Mass matrix (primal x primal) of the planar energy method at ``v`` (SI units)."""
    return mass_matrix_from_terms(planar_kinetic_terms(pe, design, actuator_mass_kg), v, pe.n_primal)


def _rod(A, C, Jt):
    def fun(q, v):
        th, ell = q[..., 2], q[..., 3:]
        xd, zd, thd, ld = v[..., 0], v[..., 1], v[..., 2], v[..., 3:]
        s, c = np.sin(th), np.cos(th)
        m = np.sum(A * ell, axis=-1)
        sig = np.sum(C * ld, axis=-1)
        wx, wz = xd + s * sig, zd + c * sig
        dq = np.concatenate(
            [(0 * xd)[..., None], (0 * xd)[..., None], (m * sig * (c * wx - s * wz))[..., None],
             0.5 * (wx * wx + wz * wz)[..., None] * A + 0.0 * ell],
            axis=-1,
        )  # fmt: skip
        dv = np.concatenate(
            [(m * wx)[..., None], (m * wz)[..., None], (Jt * thd)[..., None], (m * (s * wx + c * wz))[..., None] * C],
            axis=-1,
        )
        return dq, dv

    return fun
