"""Planar discrete-energy / KKT formulation: the independent second method (``method="energy"``).

Nothing here integrates the Kirchhoff ODEs of :mod:`.shooting_planar`: the equilibrium is
the stationary point of a discretised total potential under equality constraints, solved
by Newton on the KKT system (sparse, exact Jacobian from element-level complex steps).

Discretisation.  Every backbone b (core, each rod backbone) is cut at the disk planes into
spans; span k of b has length l_{b,k} (the core's fixed, the rods' unknown: sliding is the
redistribution of rod length between spans) and N equal elements of length h = l / N.
Unknowns per node: position (x, z) and tangent angle theta (d3 = (sin theta, cos theta));
nodes at span ends are shared, so the tangent is continuous along each backbone.  Per
element (nodes a, b) the discrete inextensibility constraint (trapezoidal rule)

    p_b - p_a - h/2 (d3(theta_a) + d3(theta_b)) = 0          (multiplier lambda_e ~ n)

and the element's share of the potential

    Pi_e = EI (theta_b - theta_a)^2 / (2 h) - rho A h/2 g . (p_a + p_b).

The total potential adds the disks' weight (-m_d g . p at the core node of the disk
station), the actuators' work and the weight of the rod length pulled in behind the plate
(held straight at the hole position, as in the shooting model):

    Pi = sum Pi_e - sum_d m_d g . p_d + sum_rods (T_act + rho A g . p_plate) sum_k l_k.

Constraints (each with its multiplier = the reaction): core clamp (p = 0, theta = 0) and
rod guides (p = plate hole point, theta = 0; the rod starts at the plate, the pull-in is
L_end - sum_k l_k); the core span lengths; at every hole the rod's span-end node on the
hole point p_c + R(theta_c) r_h of the disk (2: contact force = -multiplier, whose axial
part is whatever the stationarity in l gives: ~0 for free holes, the configurational force
for tied ones); tied holes and end disks: theta_rod = theta_core (1: couple); end disk:
the hole point too.  ``tension_at="plate"``: T_act = T + mu_g^2 / (2 EI) with mu_g the
guide's moment multiplier (a non-variational row term).

Coulomb friction (mu > 0, :mod:`.friction`): the virtual work of the friction force
phi_c = mu |f_n| tanh(d_c / eps) at hole c on the rod's sliding there, d_c = sum_{j > c}
(L_j - l_j) (Eq. (46)'s displacement, an auxiliary unknown), adds -phi_c to the rows of l_j,
j > c, with f_n the hole multiplier's component normal to the rod (non-variational rows).

Everything is second order in h (trapezoidal positions and weights, midpoint curvature):
measured tip order 2.0; Richardson extrapolation of N and 2N is then O(h^4).
"""

from __future__ import annotations

import numpy as np

from .kkt import KKTSystem, Term
from .layout import Layout

__all__ = ["PlanarEnergy"]


class PlanarEnergy(KKTSystem):
    """KKT residual and sparse Jacobian of the planar discrete-energy problem."""

    planar = True

    def __init__(
        self,
        lay: Layout,
        *,
        tied: bool,
        actuator: bool,
        n_el: int,
        friction_mu: float = 0.0,
        friction_eps: float = 1e-8,
    ):
        self.lay, self.tied, self.actuator, self.N = lay, tied, actuator, int(n_el)
        self.mu = float(friction_mu)
        nd, nr, N = lay.n_disks, lay.n_rods, self.N
        self.nspan = np.concatenate([[nd], lay.term]).astype(int)  # spans per backbone
        nb = nr + 1
        c = 0
        self.X, self.Z, self.TH, self.ELL = [], [], [], []
        for b in range(nb):
            nn = self.nspan[b] * N + 1
            ids = np.arange(c, c + 3 * nn).reshape(nn, 3)
            c += 3 * nn
            self.X.append(ids[:, 0])
            self.Z.append(ids[:, 1])
            self.TH.append(ids[:, 2])
            self.ELL.append(np.arange(c, c + self.nspan[b]))
            c += self.nspan[b]
        self.n_primal = c
        ei = np.concatenate([[lay.core_ei], lay.rod_ei])
        self.ei_b = ei
        rho_a = np.concatenate([[lay.core_rho_a], lay.rod_rho_a])
        hx = np.concatenate([[0.0], lay.hole_local_m[:, 0]])
        gx, gz = float(lay.gravity[0]), float(lay.gravity[2])
        terms: list[Term] = []

        def mult(k):
            nonlocal c
            out = np.arange(c, c + k)
            c += k
            return out

        # elements
        rows, EIe, RAe = [], [], []
        self.lam = []
        for b in range(nb):
            ne = self.nspan[b] * N
            lam = mult(2 * ne).reshape(ne, 2)
            self.lam.append(lam)
            a, e = np.arange(ne), np.arange(1, ne + 1)
            span = np.arange(ne) // N
            rows.append(
                np.stack(
                    [
                        self.X[b][a],
                        self.Z[b][a],
                        self.TH[b][a],
                        self.X[b][e],
                        self.Z[b][e],
                        self.TH[b][e],
                        self.ELL[b][span],
                        lam[:, 0],
                        lam[:, 1],
                    ],
                    axis=1,
                )
            )
            EIe.append(np.full(ne, ei[b]))
            RAe.append(np.full(ne, rho_a[b]))
        EIe, RAe = np.concatenate(EIe), np.concatenate(RAe)

        def element(v, EI=EIe, RA=RAe, N=float(N)):
            xa, za, ta, xb, zb, tb, ell, lx, lz = (v[..., i] for i in range(9))
            h = ell / N
            dt = tb - ta
            sa, ca, sb, cb = np.sin(ta), np.cos(ta), np.sin(tb), np.cos(tb)
            w = 0.5 * RA * h
            mom = EI * dt / h
            return np.stack(
                [
                    -w * gx - lx,
                    -w * gz - lz,
                    -mom - 0.5 * h * (lx * ca - lz * sa),
                    -w * gx + lx,
                    -w * gz + lz,
                    mom - 0.5 * h * (lx * cb - lz * sb),
                    (
                        -0.5 * EI * dt * dt / (h * h)
                        - 0.5 * RA * (gx * (xa + xb) + gz * (za + zb))
                        - 0.5 * lx * (sa + sb)
                        - 0.5 * lz * (ca + cb)
                    )
                    / N,
                    xb - xa - 0.5 * h * (sa + sb),
                    zb - za - 0.5 * h * (ca + cb),
                ],
                axis=-1,
            )

        terms.append(Term("element", np.concatenate(rows), element))
        # fixed values: base clamp / guides, core span lengths
        fix_idx, fix_val = [], []
        self.base_mult = []
        for b in range(nb):
            m = mult(3)
            self.base_mult.append(m)
            fix_idx += [[self.X[b][0], m[0]], [self.Z[b][0], m[1]], [self.TH[b][0], m[2]]]
            fix_val += [hx[b], 0.0, 0.0]
        m = mult(nd)
        self.core_len_mult = m
        for k in range(nd):
            fix_idx.append([self.ELL[0][k], m[k]])
            fix_val.append(lay.spans_m[k])
        fix_val = np.array(fix_val)

        def fix(v, val=fix_val):
            return np.stack([v[..., 1], v[..., 0] - val], axis=-1)

        terms.append(Term("fix", np.array(fix_idx), fix))
        # holes (rod span-end node on the hole point) and ties
        hole_idx, hole_hx, tie_idx = [], [], []
        self.hole_mult = np.full((nr, nd, 2), -1, dtype=int)
        self.tie_mult = np.full((nr, nd), -1, dtype=int)
        for r in range(nr):
            b = r + 1
            for k in range(1, int(lay.term[r]) + 1):
                nr_node, nc_node = k * N, k * N
                m = mult(2)
                self.hole_mult[r, k - 1] = m
                hole_idx.append(
                    [
                        self.X[b][nr_node],
                        self.Z[b][nr_node],
                        self.X[0][nc_node],
                        self.Z[0][nc_node],
                        self.TH[0][nc_node],
                        m[0],
                        m[1],
                    ]
                )
                hole_hx.append(hx[b])
                if tied or k == lay.term[r]:
                    t = mult(1)[0]
                    self.tie_mult[r, k - 1] = t
                    tie_idx.append([self.TH[b][nr_node], self.TH[0][nc_node], t])
        hole_hx = np.array(hole_hx)

        def hole(v, hx=hole_hx):
            xr, zr, xc, zc, tc, mx, mz = (v[..., i] for i in range(7))
            s, co = np.sin(tc), np.cos(tc)
            return np.stack([mx, mz, -mx, -mz, hx * (mx * s + mz * co), xr - xc - hx * co, zr - zc + hx * s], axis=-1)

        terms.append(Term("hole", np.array(hole_idx), hole))
        if tie_idx:

            def tie(v):
                return np.stack([v[..., 2], -v[..., 2], v[..., 0] - v[..., 1]], axis=-1)

            terms.append(Term("tie", np.array(tie_idx), tie))
        # disk weights (constant row terms)
        wd = lay.disk_mass_kg
        disk_nodes = np.arange(1, nd + 1) * N

        def disk_weight(v, wd=wd):
            return np.stack([-wd * gx + 0 * v[..., 0], -wd * gz + 0 * v[..., 1]], axis=-1)

        terms.append(Term("disk_weight", np.stack([self.X[0][disk_nodes], self.Z[0][disk_nodes]], axis=1), disk_weight))
        # actuators (and the weight pulled in behind the plate) on the rod span lengths
        act_idx, act_T, act_W, act_EI, act_r = [], [], [], [], []
        for r in range(nr):
            for k in range(int(lay.term[r])):
                act_idx.append([self.ELL[r + 1][k], self.base_mult[r + 1][2]])
                act_T.append(lay.tension[r])
                act_r.append(r)
                act_W.append(lay.rod_rho_a[r] * gx * hx[r + 1])
                act_EI.append(lay.rod_ei[r])
        act_T, act_W, act_EI = np.array(act_T), np.array(act_W), np.array(act_EI)
        # the actuator rows' tensions (N, times count) and backbones: mutable for the dynamics
        self.act_T, self.act_rod, self.act_W = act_T, np.array(act_r, dtype=int), act_W

        def actuator_term(v, T=act_T, W=act_W, EI=act_EI, plate=not actuator):
            extra = v[..., 1] ** 2 / (2 * EI) if plate else 0.0 * v[..., 1]
            return np.stack([T * self._lam_scale + W + extra, 0.0 * v[..., 1]], axis=-1)

        terms.append(Term("actuator", np.array(act_idx).reshape(-1, 2), actuator_term))
        # Coulomb friction (:mod:`.friction`): per hole an auxiliary unknown d_c with its own
        # row d_c - sum_{j > c} (L_j - l_j) = 0, and -phi_c = -mu |f_n| tanh(d_c / eps) on the
        # rows of the span lengths l_j beyond the hole (the friction's virtual work)
        self.disp = np.full((nr, nd), -1, dtype=int)
        if self.mu > 0 and nr:
            d_idx, sum_idx, sum_L, fr_idx = [], [], [], []
            for r in range(nr):
                b = r + 1
                for k in range(1, int(lay.term[r])):  # hole at disk k
                    dc = mult(1)[0]
                    self.disp[r, k - 1] = dc
                    d_idx.append([dc])
                    for j in range(k, int(lay.term[r])):  # spans beyond disk k
                        sum_idx.append([dc, self.ELL[b][j]])
                        sum_L.append(lay.spans_m[j])
                        fr_idx.append([self.ELL[b][j], *self.hole_mult[r, k - 1], self.TH[b][k * N], dc])
            sum_L = np.array(sum_L)

            def disp_self(v):
                return v

            def disp_sum(v, L=sum_L):
                return np.stack([-(L - v[..., 1]), 0.0 * v[..., 1]], axis=-1)

            def friction(v, eps=friction_eps):
                mu = self.mu * self._fr_scale
                mx, mz, t, d = v[..., 1], v[..., 2], v[..., 3], v[..., 4]
                fn = mx * np.cos(t) - mz * np.sin(t)  # multiplier along the rod's d1
                afn = fn * np.sign(np.real(fn))
                z = 0.0 * fn
                return np.stack([-mu * afn * np.tanh(d / eps), z, z, z, z], axis=-1)

            terms += [
                Term("disp", np.array(d_idx), disp_self),
                Term("disp_sum", np.array(sum_idx), disp_sum),
                Term("friction", np.array(fr_idx), friction),
            ]
        self.terms = terms
        self.n = c
        self._lam_scale = 1.0
        self._fr_scale = 1.0
        # row scales of the convergence measure (equivalent lengths, as the shooting's)
        fs, ms, L0 = lay.force_scale(), lay.moment_scale(), float(lay.spans_m[0])
        scale = np.full(self.n, fs)
        for b in range(nb):
            scale[self.TH[b]] = ms
        for t in terms:
            if t.name == "element":
                scale[t.idx[:, 7:9]] = 1.0
            elif t.name == "fix":
                scale[t.idx[:, 1]] = 1.0
                for b in range(nb):
                    scale[self.base_mult[b][2]] = L0
            elif t.name == "hole":
                scale[t.idx[:, 5:7]] = 1.0
            elif t.name == "tie":
                scale[t.idx[:, 2]] = L0
            elif t.name == "disp":
                scale[t.idx[:, 0]] = 1.0
        self.row_scale = scale
        self._pattern = None

    # ------------------------------------------------------------------ start and read-out
    def initial_guess(self) -> np.ndarray:
        lay, N = self.lay, self.N
        v = np.zeros(self.n)
        hx = np.concatenate([[0.0], lay.hole_local_m[:, 0]])
        T = float(np.sum(lay.tension))
        for b in range(lay.n_rods + 1):
            spans = lay.spans_m[: self.nspan[b]]
            s = np.concatenate([[0.0], np.cumsum(np.repeat(spans / N, N))])
            v[self.X[b]] = hx[b]
            v[self.Z[b]] = s
            v[self.ELL[b]] = spans
            v[self.lam[b][:, 1]] = -T if b == 0 else lay.tension[b - 1]
        return v

    def state(self, v: np.ndarray) -> dict:
        """Named quantities of a solution ``v``."""
        lay, N, nd = self.lay, self.N, self.lay.n_disks
        nodes = np.arange(1, nd + 1) * N
        out = {
            "disk_xz": np.stack([v[self.X[0][nodes]], v[self.Z[0][nodes]]], axis=-1),
            "disk_theta": v[self.TH[0][nodes]],
            "polylines_xz": [np.stack([v[self.X[b]], v[self.Z[b]]], axis=-1) for b in range(lay.n_rods + 1)],
            "theta": [v[self.TH[b]] for b in range(lay.n_rods + 1)],
            "ell": [v[self.ELL[b]] for b in range(lay.n_rods + 1)],
            "hole_mult": np.where(self.hole_mult >= 0, v[np.maximum(self.hole_mult, 0)], 0.0),
            "tie_mult": np.where(self.tie_mult >= 0, v[np.maximum(self.tie_mult, 0)], 0.0),
            "base_mult": np.array([v[m] for m in self.base_mult]),
            "disp": np.where(self.disp >= 0, v[np.maximum(self.disp, 0)], 0.0),
            "lambda": [v[lam] for lam in self.lam],
        }
        return out
