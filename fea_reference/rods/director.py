"""Spatial director model of the multi-backbone rods: the discretisation behind the rods'
dynamics and modes (:mod:`.modes`, :mod:`.transient`).

Same mechanics as the shooting statics (every backbone an inextensible, unshearable
Kirchhoff rod, rigid disks fixed to the core, rods sliding through the holes, clamped to
their end disk, a slope-holding guide at the base with the actuator force T behind it), now
discretised so that inertia can be added: every backbone is cut at the disk planes into
spans of N equal elements; the unknowns are nodal positions and directors.

* Core nodes: position p and the orthonormal frame (d1, d2, d3) as nine director
  components (six orthonormality constraints per node): bending and torsion.
* Rod nodes: position p and unit tangent t (one constraint): rods carry no torsion (zero at
  the guide and conserved, as in the statics), so their twist is not a coordinate.
* Rod span lengths l (unknown: sliding redistributes rod length between spans; the pull-in
  behind the plate is the rod's length minus their sum).

Per element (nodes a, b, length h) the discrete inextensibility / unshearability

    p_b - p_a - h/2 (d3_a + d3_b) = 0      (core; t for rods; multiplier ~ internal force)

and the stored energy, second order in h:

    core:  h/2 sum_i K_i kappa_i^2,  kappa_i = (d_k^a . d_j^b - d_j^a . d_k^b) / (2 h)   ((i, j, k) cyclic,
           K = (E I, E I, G J)): the skew part of R_a^T R_b, exact to O((h kappa)^2)
    rods:  E I / (2 h) |t_b - t_a|^2

plus the wires' weight (trapezoidal), the disks' weight at their core node, the actuators'
potential T sum_k l_k and the weight of the length pulled in behind the plate (held at the
hole position, as in the statics).  Constraints: core clamp and rod guides at the base
(p, frame / tangent fixed), the hole of every intermediate disk (rod node at the hole point
p_c + x_h d1 + y_h d2 + z_h d3 of the disk, three components: the axial part of the
multiplier is what the stationarity in l leaves, zero for free holes), ``holes="tied"``: the
rod tangent along the disk normal (t . d1 = t . d2 = 0), the end disk: hole point and tangent.
With ``rod_control="displacement"`` each rod's length in front of the plate is held instead
(sum_k l_k fixed; its multiplier is the rod tension).  Stationarity of Pi + lambda . g is
solved by Newton on the sparse KKT system (:class:`.kkt.KKTSystem`); its Jacobian at the
solution is the Hessian of the Lagrangian bordered by the constraint Jacobian, which is what
the modes linearise.

Kinetic energy (:meth:`DirectorRods.kinetic_terms`): core nodes lumped mass (trapezoidal
wire mass + disk mass at the stations) and rotary inertia as director inertia
1/2 sum_i E_i |d_i-dot|^2 with E_i = tr(J)/2 - J_i (J the principal inertia of the disk and
the core's section at the node: exact for a rigid body); rod nodes carry their wire's
trapezoidal mass moving with the material velocity p-dot + t sigma-dot, sigma the node's
material coordinate (rod length beyond it to the end disk), so the rods' axial (sliding)
inertia is in; the length pulled in behind the plate (plus ``actuator_mass_kg``) moves
axially with the pull-in rate.
"""

from __future__ import annotations

import numpy as np

from .kkt import KKTSystem, Term
from .layout import Layout

__all__ = ["DirectorRods"]

_CYC = ((0, 1, 2), (1, 2, 0), (2, 0, 1))  # (i, j, k) cyclic


class DirectorRods(KKTSystem):
    """KKT residual and Jacobian of the spatial director model, plus its kinetic energy."""

    def __init__(
        self,
        lay: Layout,
        *,
        tied: bool,
        n_el: int,
        rod_control: str = "force",
        actuator_mass_kg: float = 0.0,
        held_lengths_m=None,
    ):
        self.lay, self.tied, self.N = lay, bool(tied), int(n_el)
        self.rod_control = rod_control
        self.actuator_mass = float(actuator_mass_kg)
        nd, nr, N = lay.n_disks, lay.n_rods, self.N
        self.term_r = [int(t) for t in lay.term]
        c = 0

        def take(k):
            nonlocal c
            out = np.arange(c, c + k)
            c += k
            return out

        n0 = nd * N
        self.P0 = take(3 * (n0 + 1)).reshape(n0 + 1, 3)
        self.D0 = take(9 * (n0 + 1)).reshape(n0 + 1, 3, 3)  # [node, director a, component]
        self.PR, self.TR, self.ELL = [], [], []
        for r in range(nr):
            nn = self.term_r[r] * N + 1
            self.PR.append(take(3 * nn).reshape(nn, 3))
            self.TR.append(take(3 * nn).reshape(nn, 3))
            self.ELL.append(take(self.term_r[r]))
        self.n_primal = c
        g = np.asarray(lay.gravity, float)
        spans = np.asarray(lay.spans_m, float)
        hole = np.asarray(lay.hole_local_m, float).reshape(-1, 3)
        terms: list[Term] = []
        scale_rows: list[tuple[np.ndarray, float]] = []
        fs, ms, L0 = lay.force_scale(), lay.moment_scale(), float(spans[0])

        # --- core elements ------------------------------------------------------------------
        h0 = np.repeat(spans / N, N)
        lam0 = take(3 * n0).reshape(n0, 3)
        a, b = np.arange(n0), np.arange(1, n0 + 1)
        idx = np.concatenate(
            [self.P0[a], self.D0[a].reshape(n0, 9), self.P0[b], self.D0[b].reshape(n0, 9), lam0], axis=1
        )
        K = np.array([lay.core_ei, lay.core_ei, lay.core_gj])
        self.K_core, self.h_core = K, h0
        terms.append(Term("core_element", idx, _core_element(h0, K, lay.core_rho_a, g)))
        scale_rows.append((lam0.ravel(), 1.0))
        self.lam_core = lam0
        # --- core orthonormality (nodes 1..n0; node 0 is clamped) ---------------------------
        mu = take(6 * n0).reshape(n0, 6)
        terms.append(Term("core_frame", np.concatenate([self.D0[1:].reshape(n0, 9), mu], axis=1), _orthonormal))
        scale_rows.append((mu.ravel(), L0))
        # --- fixed values: core clamp, rod guides --------------------------------------------
        fix_idx, fix_val = [], []
        for comp in range(3):
            fix_idx.append(self.P0[0, comp])
            fix_val.append(0.0)
        for a_ in range(3):
            for comp in range(3):
                fix_idx.append(self.D0[0, a_, comp])
                fix_val.append(1.0 if a_ == comp else 0.0)
        for r in range(nr):
            for comp in range(3):
                fix_idx += [self.PR[r][0, comp], self.TR[r][0, comp]]
                fix_val += [hole[r, comp] if comp < 2 else 0.0, 1.0 if comp == 2 else 0.0]
        fm = take(len(fix_idx))
        self.fix_mult = fm
        fix_val = np.array(fix_val)
        terms.append(Term("fix", np.stack([np.array(fix_idx), fm], axis=1), _fix(fix_val)))
        scale_rows.append((fm, 1.0))
        # --- rods: elements, unit tangents -----------------------------------------------------
        self.lam_rod, self.hole_mult, self.tie_mult = [], {}, {}
        rod_el, unit_idx = [], []
        ei_el, ra_el = [], []
        for r in range(nr):
            ne = self.term_r[r] * N
            lam = take(3 * ne).reshape(ne, 3)
            self.lam_rod.append(lam)
            a, b = np.arange(ne), np.arange(1, ne + 1)
            span = a // N
            rod_el.append(
                np.concatenate(
                    [self.PR[r][a], self.TR[r][a], self.PR[r][b], self.TR[r][b], self.ELL[r][span][:, None], lam],
                    axis=1,
                )
            )
            ei_el.append(np.full(ne, lay.rod_ei[r]))
            ra_el.append(np.full(ne, lay.rod_rho_a[r]))
            scale_rows.append((lam.ravel(), 1.0))
            um = take(ne)
            unit_idx.append(np.concatenate([self.TR[r][1:], um[:, None]], axis=1))
            scale_rows.append((um, L0))
        if nr:
            terms.append(
                Term(
                    "rod_element",
                    np.concatenate(rod_el),
                    _rod_element(np.concatenate(ei_el), np.concatenate(ra_el), N, g),
                )
            )
            terms.append(Term("rod_unit", np.concatenate(unit_idx), _unit))
        # --- holes and ties -------------------------------------------------------------------
        hole_idx, hole_xyz, tie_idx = [], [], []
        for r in range(nr):
            for k in range(1, self.term_r[r] + 1):
                m = take(3)
                self.hole_mult[r, k] = m
                j = k * N
                hole_idx.append(np.concatenate([self.PR[r][j], self.P0[j], self.D0[j].ravel(), m]))
                hole_xyz.append(hole[r])
                scale_rows.append((m, 1.0))
                if self.tied or k == self.term_r[r]:
                    t = take(2)
                    self.tie_mult[r, k] = t
                    tie_idx.append(np.concatenate([self.TR[r][j], self.D0[j, 0], self.D0[j, 1], t]))
                    scale_rows.append((t, L0))
        if hole_idx:
            terms.append(Term("hole", np.array(hole_idx), _hole(np.array(hole_xyz))))
        if tie_idx:
            terms.append(Term("tie", np.array(tie_idx), _tie))
        # --- disk weights -----------------------------------------------------------------------
        stations = np.arange(1, nd + 1) * N
        self.stations = stations
        wd = np.asarray(lay.disk_mass_kg, float)[:, None] * g[None, :]
        terms.append(Term("disk_weight", self.P0[stations], _constant(-wd)))
        # --- actuators (force control) or held lengths (displacement control) -------------------
        self.length_mult = {}
        #: each rod's actuator force (N), the dead load of force control (set_tensions changes it)
        self.rod_tension = np.array(lay.tension, float) if rod_control == "force" else np.zeros(nr)
        act_idx, act_rod, act_W = [], [], []
        for r in range(nr):
            W = lay.rod_rho_a[r] * float(g @ np.array([hole[r, 0], hole[r, 1], 0.0]))
            for k in range(self.term_r[r]):
                act_idx.append(self.ELL[r][k])
                act_rod.append(r)
                act_W.append(W)
        self.pulled_weight = np.array(
            [lay.rod_rho_a[r] * float(g @ np.array([hole[r, 0], hole[r, 1], 0.0])) for r in range(nr)]
        )
        if act_idx:
            terms.append(
                Term("actuator", np.array(act_idx)[:, None], self._actuator(np.array(act_rod), np.array(act_W)))
            )
        if rod_control == "displacement" and nr:
            held = np.asarray(held_lengths_m, float)
            for r in range(nr):
                m = take(1)
                self.length_mult[r] = m[0]
                idx = np.concatenate([self.ELL[r], m])[None, :]
                terms.append(Term(f"held_length_{r}", idx, _held(float(held[r]))))
                scale_rows.append((m, 1.0))
        self.terms = terms
        self.n = c
        self._lam_scale = 1.0
        scale = np.full(self.n, fs)
        scale[self.D0.ravel()] = ms
        for r in range(nr):
            scale[self.TR[r].ravel()] = ms
        for rows, s in scale_rows:
            scale[rows] = s
        self.row_scale = scale
        self.primal = np.arange(self.n_primal)
        self.mult = np.arange(self.n_primal, self.n)

    def _actuator(self, rod, W):
        def fun(v):
            return (self.rod_tension[rod] * self._lam_scale + W + 0.0 * v[..., 0])[..., None]

        return fun

    def set_tensions(self, tensions_n) -> None:
        """Set each rod's actuator force (N), in design order (force control)."""
        if self.rod_control == "force":
            self.rod_tension[:] = np.asarray(tensions_n, float)

    # ------------------------------------------------------------------ start and read-out
    def initial_guess(self) -> np.ndarray:
        lay, N = self.lay, self.N
        v = np.zeros(self.n)
        s0 = np.concatenate([[0.0], np.cumsum(np.repeat(lay.spans_m / N, N))])
        v[self.P0[:, 2]] = s0
        for a_ in range(3):
            v[self.D0[:, a_, a_]] = 1.0
        hole = np.asarray(lay.hole_local_m, float).reshape(-1, 3)
        for r in range(lay.n_rods):
            nn = self.term_r[r] * N + 1
            v[self.PR[r][:, 0]], v[self.PR[r][:, 1]] = hole[r, 0], hole[r, 1]
            v[self.PR[r][:, 2]] = s0[:nn]
            v[self.TR[r][:, 2]] = 1.0
            v[self.ELL[r]] = lay.spans_m[: self.term_r[r]]
        return v

    def state(self, v: np.ndarray) -> dict:
        """Named quantities of a state ``v`` (SI units)."""
        st = self.stations
        D = v[self.D0[st]]  # (nd, 3 directors, 3 components)
        out = {
            "disk_p": v[self.P0[st]],
            "disk_R": np.transpose(D, (0, 2, 1)),  # columns d1, d2, d3
            "core_m": v[self.P0],
            "rods_m": [v[p] for p in self.PR],
            "ell": [v[e] for e in self.ELL],
            "pull_in_m": np.array(
                [
                    float(np.sum(self.lay.spans_m[: self.term_r[r]]) - np.sum(v[self.ELL[r]]))
                    for r in range(self.lay.n_rods)
                ]
            ),
        }
        return out

    def disk_positions(self, v: np.ndarray) -> np.ndarray:
        """Disk centres (n_disks, 3) (m), base frame."""
        return v[self.P0[self.stations]]

    def energies(self, v: np.ndarray) -> tuple[float, float]:
        """(elastic, gravitational) energy (J): :func:`.transient.energies`."""
        from .transient import energies

        return energies(self, v)

    def rod_lengths(self, v: np.ndarray) -> np.ndarray:
        """Each rod's length in front of the base plate, sum_k l_k (m)."""
        return np.array([float(np.sum(v[e])) for e in self.ELL])

    # ------------------------------------------------------------------ kinetic energy
    def kinetic_terms(self, design=None):
        """Local kinetic-energy terms (:func:`.director_kinetic.kinetic_terms`)."""
        from .director_kinetic import kinetic_terms

        return kinetic_terms(self, design)


# ---------------------------------------------------------------------- local term functions
def _core_element(h, K, rho_a, g):
    def fun(v):
        pa, pb = v[..., 0:3], v[..., 12:15]
        da = [v[..., 3 + 3 * i : 6 + 3 * i] for i in range(3)]
        db = [v[..., 15 + 3 * i : 18 + 3 * i] for i in range(3)]
        lam = v[..., 24:27]
        hh = h[..., None]
        rows = [None] * 27
        gda = [0.0 * da[0] for _ in range(3)]
        gdb = [0.0 * db[0] for _ in range(3)]
        for i, (_, j, k) in enumerate(_CYC):
            kap = (np.sum(da[k] * db[j], axis=-1) - np.sum(da[j] * db[k], axis=-1)) / (2 * h)
            Mi = (K[i] * kap)[..., None] / 2  # h K kappa * 1/(2h)
            gda[k] = gda[k] + Mi * db[j]
            gdb[j] = gdb[j] + Mi * da[k]
            gda[j] = gda[j] - Mi * db[k]
            gdb[k] = gdb[k] - Mi * da[j]
        w = (0.5 * rho_a * h)[..., None] * g
        gpa = -w - lam
        gpb = -w + lam
        gda[2] = gda[2] - 0.5 * hh * lam
        gdb[2] = gdb[2] - 0.5 * hh * lam
        con = pb - pa - 0.5 * hh * (da[2] + db[2])
        rows = [gpa, *gda, gpb, *gdb, con]
        return np.concatenate(rows, axis=-1)

    return fun


def _orthonormal(v):
    d1, d2, d3 = v[..., 0:3], v[..., 3:6], v[..., 6:9]
    mu = [v[..., 9 + i : 10 + i] for i in range(6)]
    r1 = 2 * mu[0] * d1 + mu[3] * d2 + mu[5] * d3
    r2 = 2 * mu[1] * d2 + mu[3] * d1 + mu[4] * d3
    r3 = 2 * mu[2] * d3 + mu[4] * d2 + mu[5] * d1

    def dot(x, y):
        return np.sum(x * y, axis=-1, keepdims=True)

    con = [dot(d1, d1) - 1, dot(d2, d2) - 1, dot(d3, d3) - 1, dot(d1, d2), dot(d2, d3), dot(d3, d1)]
    return np.concatenate([r1, r2, r3, *[0.5 * c if i < 3 else c for i, c in enumerate(con)]], axis=-1)


def _fix(val):
    def fun(v):
        return np.stack([v[..., 1], v[..., 0] - val], axis=-1)

    return fun


def _rod_element(EI, RA, N, g):
    def fun(v):
        pa, ta, pb, tb = v[..., 0:3], v[..., 3:6], v[..., 6:9], v[..., 9:12]
        ell, lam = v[..., 12], v[..., 13:16]
        h = ell / N
        dt = tb - ta
        k = (EI / h)[..., None]
        w = (0.5 * RA * h)[..., None] * g
        gpa, gpb = -w - lam, -w + lam
        gta = -k * dt - 0.5 * h[..., None] * lam
        gtb = k * dt - 0.5 * h[..., None] * lam
        gl = (
            -0.5 * EI * np.sum(dt * dt, axis=-1) / (h * h)
            - 0.5 * RA * np.sum(g * (pa + pb), axis=-1)
            - 0.5 * np.sum(lam * (ta + tb), axis=-1)
        ) / N
        con = pb - pa - 0.5 * h[..., None] * (ta + tb)
        return np.concatenate([gpa, gta, gpb, gtb, gl[..., None], con], axis=-1)

    return fun


def _unit(v):
    t, mu = v[..., 0:3], v[..., 3:4]
    return np.concatenate([mu * t, 0.5 * (np.sum(t * t, axis=-1, keepdims=True) - 1)], axis=-1)


def _hole(xyz):
    def fun(v):
        pr, pc = v[..., 0:3], v[..., 3:6]
        d = [v[..., 6 + 3 * i : 9 + 3 * i] for i in range(3)]
        lam = v[..., 15:18]
        x = [xyz[:, i][..., None] for i in range(3)]
        con = pr - pc - x[0] * d[0] - x[1] * d[1] - x[2] * d[2]
        return np.concatenate([lam, -lam, -x[0] * lam, -x[1] * lam, -x[2] * lam, con], axis=-1)

    return fun


def _tie(v):
    t, d1, d2 = v[..., 0:3], v[..., 3:6], v[..., 6:9]
    n1, n2 = v[..., 9:10], v[..., 10:11]
    con = np.concatenate([np.sum(t * d1, axis=-1, keepdims=True), np.sum(t * d2, axis=-1, keepdims=True)], axis=-1)
    return np.concatenate([n1 * d1 + n2 * d2, n1 * t, n2 * t, con], axis=-1)


def _constant(rows):
    def fun(v):
        return rows + 0.0 * v

    return fun


def _held(value):
    def fun(v):
        nu = v[..., -1:]
        return np.concatenate([nu + 0.0 * v[..., :-1], np.sum(v[..., :-1], axis=-1, keepdims=True) - value], axis=-1)

    return fun
