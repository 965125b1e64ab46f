"""The coupled contact model's KKT system: residual, exact Jacobian, unknown layout.

Unknowns (``x``, one vector)
    * the core's arc curvatures q (S, 2) as in :mod:`vp_model.kinematics` (planar: beta only),
      with ``torsion`` (spatial only) (S, 3): and the core's twist rate tau (rad/m) per arc
      (:mod:`vp_model.twist_kinematics`, :mod:`vp_model.statics.twist`); the rods have no
      twist coordinate (they transmit no torque): they resist the core's twist by bending, the
      holes of the twisted disks moving tangentially;
    * every rod's own arc curvatures: ``m`` arcs per disk spacing (``rod_subsegments``), a
      chain from the base guide (held along z0 at the hole point) to its end disk;
    * every rod's span lengths l_k between consecutive disks (the rod slides; arc length of
      each of the span's m arcs is l_k / m);
    * the multipliers: per rod and disk passed, the force mu_k (base frame, 3 components,
      planar 2) of the disk on the rod at the hole point; per tangent constraint a couple
      nu_a (the end disk always, every hole with ``holes="tied"``).

Equations (the stationarity of Pi - mu . c written as virtual power, and c = 0)
    * core rows: -L E_c J_c q (twist: -L G_c J_c tau) + Q(gravity of the lumped frames) + Q(-mu at the hole points
      of the disks, -nu_a (t_r x d_a) couples) = 0;  the rods' stiffness is *not* lumped into
      the core here (each rod carries its own);
    * rod curvature rows: -E_r J_r kappa h + Q(mu, nu on the rod) = 0;
    * rod length rows: sum over the span's arcs of (Q_h - E_r J_r k^2 / 2) / m - T = 0
      (T the actuator force behind the guide: its potential is T x the rod length in front);
    * compatibility: p_rod(end of span k) - p_hole,k = 0 (the rod hits the hole point; with
      the span length free this is "in the disk plane at the hole"), and at the end disk
      (and at every hole when tied) t_rod . d_x = t_rod . d_y = 0 (rod along the disk normal).

Friction (:mod:`vp_model.coupled.statics`) enters through its virtual work on the sliding:
a friction force phi_c at hole c opposing the rod's displacement d_c = sum_{k > c} (L_k - l_k)
(Eq. (46)) adds +phi_c to the length rows of every span beyond disk c, so the rod's axial
force drops by phi_c across the hole (Eq. (41)) and the hole multiplier (the force of the disk
on the rod) takes the friction as its axial part.

Jacobian: complex step (every term analytic) with a colouring: one lane per core
coordinate, and one lane per rod unknown shared by all rods (the rods do not see each
other).  The rod lanes leave the core rows mixed, and the multiplier columns are not
perturbed at all; both come from the structure:  d R_x / d mu = (d c / d x)^T exactly
(the contact forces enter as mu . dc/dx), and d R_core / d x_rod = (d R_rod / d q)^T for the
conservative part (a Hessian; the given friction forces do not depend on x).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .. import backend as _backend
from ..kinematics import chain_kinematics, chain_kinematics_planar, generalised_forces
from ..lumping import Frames
from ..newton import COMPLEX_STEP
from ..results import InputError
from .blocks import BlockArrow
from .chain import arc_chain, chain_forces, cross, planar_chain, planar_chain_forces
from .no_rods import core_only_residual

__all__ = ["CoupledSystem"]


class CoupledSystem(BlockArrow):
    """Unknown layout, residual and Jacobian of the coupled model for one design and options."""

    def __init__(
        self,
        frames: Frames,
        *,
        planar: bool,
        tied: bool,
        rod_subsegments: int,
        backend: str = "auto",
        torsion: bool = False,
    ):
        self.frames = fr = frames
        #: ``"numba"`` or ``"numpy"`` (:func:`vp_model.backend.resolve` of the option)
        self.backend = _backend.resolve(backend)
        self.planar, self.tied, self.m = bool(planar), bool(tied), int(rod_subsegments)
        m = self.m
        nc = 1 if planar else 2
        #: coordinates per arc of the rods (and of the core without torsion); ``nq`` the core's
        self.nc = nc
        #: does the core carry its twist rate (spatial only: a planar solve has none)
        self.torsion = bool(torsion) and not self.planar
        self.nq = nq = 3 if self.torsion else nc
        S = fr.n_frames
        self.S = S
        design = fr.design
        rods = design.rods
        # backbones: every rod; in the planar reduction mirror-image rods (same hole x, end
        # disk and wire; the planar decision guarantees equal tensions) deform alike and are
        # merged, stiffness and tension times their count, hole on the x-z plane
        groups: list[list[int]] = []
        for j, r in enumerate(rods):
            for gr in groups if planar else ():
                o = rods[gr[0]]
                if (
                    abs(o.hole_local_m[0] - r.hole_local_m[0]) <= 1e-12 * max(abs(r.hole_local_m[0]), 1e-30)
                    and o.termination_disk == r.termination_disk
                    and o.wire == r.wire
                ):
                    gr.append(j)
                    break
            else:
                groups.append([j])
        self.groups = groups
        for r in rods:
            ei = r.wire.bending_stiffness_n_m2
            if not (np.isfinite(ei) and ei > 0):
                raise InputError(
                    f"rod {r.name}: the coupled contact needs every rod elastic, bending stiffness "
                    f"E J > 0 (N m^2, finite), got {ei!r}",
                    field="rod",
                )
        R = len(groups)
        self.R = R
        self.count = np.array([len(gr) for gr in groups], dtype=float)
        self.rod_names = tuple(rods[gr[0]].name for gr in groups)
        self.names = tuple(tuple(rods[i].name for i in gr) for gr in groups)
        self.rod_ei = np.array([rods[gr[0]].wire.bending_stiffness_n_m2 for gr in groups], dtype=float) * self.count
        self.end_disk = np.array([rods[gr[0]].termination_disk for gr in groups], dtype=int).reshape(R)
        self.spacings = np.asarray(design.disk_spacings_m, dtype=float)
        e_max = int(self.end_disk.max(initial=0))
        self.e_max = e_max
        A_max = e_max * m
        self.A_max = A_max
        self.arc_span = np.arange(A_max) // m
        self.a_end = np.arange(1, e_max + 1) * m - 1
        self.r_loc = np.zeros((R, 3))
        for b, gr in enumerate(groups):
            self.r_loc[b, :2] = rods[gr[0]].hole_local_m[:2]
        if planar:
            self.r_loc[:, 1] = 0.0
        self.p0 = self.r_loc.copy()
        self._tmap = np.zeros((R, len(rods)))
        for b, gr in enumerate(groups):
            self._tmap[b, gr] = 1.0
        self.core_idx = np.arange(S * nq).reshape(S, nq)
        c = S * nq
        self.n_core = c
        self.curv_idx = np.full((R, A_max, 2), -1, dtype=int)
        self.len_idx = np.full((R, e_max), -1, dtype=int)
        self.rod_cols = []
        for j in range(R):
            A = self.end_disk[j] * m
            cols = np.arange(c, c + A * nc).reshape(A, nc)
            self.curv_idx[j, :A, :nc] = cols
            c += A * nc
            lc = np.arange(c, c + self.end_disk[j])
            self.len_idx[j, : self.end_disk[j]] = lc
            c += self.end_disk[j]
            self.rod_cols.append(np.concatenate([cols.ravel(), lc]))
        self.n_primal = c
        comps = (0, 2) if planar else (0, 1, 2)
        tcomps = (0,) if planar else (0, 1)
        self.pt_idx = np.full((R, e_max, 3), -1, dtype=int)
        self.tan_idx = np.full((R, e_max, 2), -1, dtype=int)
        self.rod_rows_c = []
        for j in range(R):
            rows = []
            for k in range(self.end_disk[j]):
                for a in comps:
                    self.pt_idx[j, k, a] = c
                    rows.append(c)
                    c += 1
                if tied or k == self.end_disk[j] - 1:
                    for a in tcomps:
                        self.tan_idx[j, k, a] = c
                        rows.append(c)
                        c += 1
            self.rod_rows_c.append(np.array(rows, dtype=int))
        self.n = c
        # row scales: equivalent curvature (1/m) as the VP's residual
        L0 = float(np.min(self.spacings))
        ej = float(np.min(fr.lengths_m * fr.core_ej))
        scale = np.full(self.n, ej)
        scale[self.len_idx[self.len_idx >= 0]] = ej / L0**2
        scale[self.pt_idx[self.pt_idx >= 0]] = L0**2
        scale[self.tan_idx[self.tan_idx >= 0]] = L0
        self.row_scale = scale
        # Jacobian colouring: lane 0 real, then core columns, then shared rod columns
        self.n_rod_lanes = max((len(cc) for cc in self.rod_cols), default=0)
        nl = 1 + self.n_core + self.n_rod_lanes
        E = np.zeros((nl, self.n), dtype=complex)
        E[1 + np.arange(self.n_core), np.arange(self.n_core)] = 1j * COMPLEX_STEP
        rr, cc_, ll = [], [], []
        for j in range(R):
            cols = self.rod_cols[j]
            E[1 + self.n_core + np.arange(cols.size), cols] = 1j * COMPLEX_STEP
            rows = np.concatenate([cols, self.rod_rows_c[j]])  # rod primal rows == its primal cols
            for i, col in enumerate(cols):
                rr.append(rows)
                cc_.append(np.full(rows.size, col))
                ll.append(np.full(rows.size, 1 + self.n_core + i))
        self.E = E
        nk = self.n_core
        cl = np.arange(1 + nk)
        cmap = np.concatenate([cl, np.zeros(nl - 1 - nk, dtype=int)])
        rl = np.concatenate([[0], np.arange(1 + nk, nl)])
        rmap = np.concatenate([np.zeros(1 + nk, dtype=int), np.arange(1, nl - nk)])
        self._lane_maps = (cl, cmap, rl, rmap)
        self._fill = (np.concatenate(rr), np.concatenate(cc_), np.concatenate(ll)) if rr else None
        self.rod_primal_rows = np.concatenate(self.rod_cols) if self.rod_cols else np.zeros(0, int)
        self.core_rows = np.arange(self.n_core)
        self.mult = np.arange(self.n_primal, self.n)
        nb = max((len(cc) + len(rc) for cc, rc in zip(self.rod_cols, self.rod_rows_c)), default=0)
        blk = np.full((R, nb), -1, dtype=int)
        for j in range(R):
            idx = np.concatenate([self.rod_cols[j], self.rod_rows_c[j]])
            blk[j, : idx.size] = idx
        self.blk_pad = blk < 0
        self.blk = np.where(self.blk_pad, 0, blk)
        self.core_lengths = fr.lengths_m
        self.core_stiff = fr.lengths_m * fr.core_ej
        #: the core's stiffness per coordinate (S, 2 or 3): L E_c J_c, L E_c J_c[, L G_c J_c]
        self.core_stiff_q = np.stack([self.core_stiff] * 2 + ([fr.lengths_m * fr.core_gj] if self.torsion else []), -1)
        self.mass = fr.mass_kg

    def kernel(self):
        """The compiled residual on the ``numba`` backend (:mod:`vp_model.backend`), or None (numpy
        path): :mod:`vp_model.kernels.coupled` (planar), :mod:`vp_model.kernels.coupled_spatial`."""
        if self.backend == "numpy" or self.R == 0:  # no rods: the core-only residual is cheap numpy
            return None
        k = getattr(self, "_kernel", False)
        if k is False:
            if self.planar:
                from ..kernels.coupled import kernel_for
            else:  # spatial, with the core's twist when torsion: residual and Jacobian
                from ..kernels.coupled_spatial import kernel_for
            self._kernel = k = kernel_for(self)
        return k

    def backbone_tensions(self, tensions) -> np.ndarray:
        """Design tension vector (rods of the design) -> backbone tensions (summed over merged rods)."""
        return self._tmap @ np.asarray(tensions, dtype=float)

    # ------------------------------------------------------------------ unpacking
    def unpack(self, X):
        """Named arrays from X (B, n): q (B,S,2) (torsion: (B,S,3)), beta, gamma (B,R,A), l (B,R,e),
        mu (B,R,e,3), nu (B,R,e,2)."""
        B = X.shape[0]
        Xe = np.concatenate([X, np.zeros((B, 1), dtype=X.dtype)], axis=1)
        q = np.zeros((B, self.S, 3 if self.torsion else 2), dtype=X.dtype)
        q[..., : self.nq] = X[:, self.core_idx]
        beta = Xe[:, self.curv_idx[..., 0]]
        gamma = Xe[:, self.curv_idx[..., 1]]
        ell = Xe[:, self.len_idx]
        mu = Xe[:, self.pt_idx]
        nu = Xe[:, self.tan_idx]
        return q, beta, gamma, ell, mu, nu

    def kinematics(self, q, beta, gamma, ell, lanes=None):
        """Core kinematics and rod chains.  ``lanes`` = (core lanes, core map, rod lanes, rod map):
        evaluate the core only on the lanes that perturb it and the rods only on theirs (the
        others equal lane 0), then spread them to every lane."""
        fr = self.frames
        h = ell[..., self.arc_span] / self.m
        if lanes is not None:
            cl, cmap, rl, rmap = lanes
            q, beta, gamma, hh = q[cl], beta[rl], gamma[rl], h[rl]
        else:
            hh = h
        if self.planar:
            kin = chain_kinematics_planar(q, fr.lengths_m)
            ch = planar_chain(beta, hh, self.p0[:, 0])
        else:
            kin = chain_kinematics(q, fr.lengths_m)
            ch = arc_chain(beta, gamma, hh, self.p0)
        if lanes is not None:
            kin = dataclasses.replace(kin, **{f.name: getattr(kin, f.name)[cmap] for f in dataclasses.fields(kin)})
            ch = ch.take(rmap)
        return kin, ch, h

    def rod_ends(self, ch):
        """Rod points p_r and tangents t_r (B, R, e, 3) at the stations (span ends)."""
        if not self.planar:
            return ch.p[:, :, self.a_end], ch.R[:, :, self.a_end][..., :, 2]
        x, z, th = ch.x[..., self.a_end], ch.z[..., self.a_end], ch.th[..., self.a_end]
        y = np.broadcast_to(self.p0[None, :, None, 1], x.shape)
        zero = np.zeros_like(x)
        return np.stack([x, y + zero, z], -1), np.stack([np.sin(th), zero, np.cos(th)], -1)

    def rod_forces(self, ch, F, M):
        """Generalised forces (B, R, A, 3) on (beta, gamma, h) of wrenches (B, R, e, 3) at the stations."""
        B = F.shape[0]
        A = self.A_max
        dtype = np.result_type(F, M, ch.h if self.planar else ch.p)
        if self.planar:
            Fx = np.zeros((B, self.R, A), dtype=dtype)
            Fz = np.zeros_like(Fx)
            My = np.zeros_like(Fx)
            Fx[..., self.a_end] = F[..., 0]
            Fz[..., self.a_end] = F[..., 2]
            My[..., self.a_end] = M[..., 1]
            Qb, Qh = planar_chain_forces(ch, Fx, Fz, My)
            return np.stack([Qb, np.zeros_like(Qb), Qh], -1)
        Farc = np.zeros((B, self.R, A, 3), dtype=dtype)
        Marc = np.zeros_like(Farc)
        Farc[:, :, self.a_end] = F
        Marc[:, :, self.a_end] = M
        return chain_forces(ch, Farc, Marc)

    # ------------------------------------------------------------------ residual
    def residual(self, X, load_tensions, gravity, phi=None, *, record: bool = False, lanes=None, ext=None):
        """R(X) (B, n); ``load_tensions`` (R,) N, ``gravity`` (3,), ``phi`` (R, e) friction (N);
        ``ext`` the tendons and tip load (:class:`vp_model.tendons.ExternalLoads`, frame wrenches on
        the core; None: none)."""
        X = np.atleast_2d(X)
        if ext is not None and not ext.active:
            ext = None
        k = self.kernel() if ext is None else None
        if k is not None and not record:  # the compiled residual (every lane in full; same values)
            return k.residual(X, load_tensions, gravity, phi)
        if k is not None and hasattr(k, "record"):  # spatial: the record off the kernel's chains
            return k.record(self, X, load_tensions, gravity, phi)
        fr = self.frames
        q, beta, gamma, ell, mu, nu = self.unpack(X)
        if self.R == 0:  # no rods (a tendon-driven design): the core alone
            return core_only_residual(self, X, q, gravity, record, lanes, ext)
        kin, ch, h = self.kinematics(q, beta, gamma, ell, lanes)
        e = self.e_max
        df = fr.disk_frames[:e]
        p_d = kin.p[:, df]  # (B, e, 3)
        R_d = kin.R[:, df]  # (B, e, 3, 3)
        r_w = np.einsum("bkij,rj->brki", R_d, self.r_loc)  # (B, R, e, 3)
        p_h = p_d[:, None] + r_w
        p_r, t_r = self.rod_ends(ch)
        dx, dy, dz = R_d[..., :, 0], R_d[..., :, 1], R_d[..., :, 2]  # (B, e, 3)
        c_pt = p_r - p_h
        c_t0 = np.sum(t_r * dx[:, None], -1)
        c_t1 = np.sum(t_r * dy[:, None], -1)
        M0 = cross(t_r, np.broadcast_to(dx[:, None], t_r.shape))
        M1 = cross(t_r, np.broadcast_to(dy[:, None], t_r.shape))
        Mt = nu[..., 0:1] * M0 + nu[..., 1:2] * M1  # couple of the disk on the rod
        F_on_rod = mu
        B = X.shape[0]
        dtype = np.result_type(X, float)
        Qr = self.rod_forces(ch, F_on_rod, Mt)  # (B, R, A, 3)
        ei = self.rod_ei[None, :, None]
        Qb = Qr[..., 0] - ei * beta * h
        Qg = Qr[..., 1] - ei * gamma * h
        Qh = Qr[..., 2] - ei * (beta * beta + gamma * gamma) / 2
        Ql = Qh.reshape(B, self.R, e, self.m).sum(-1) / self.m - np.asarray(load_tensions)[None, :, None]
        if phi is not None:  # friction: virtual work phi_c on the spans beyond hole c
            Ql = Ql + (np.cumsum(phi, -1) - phi)[None]
        # core
        Fc = np.zeros((B, self.S, 3), dtype=dtype)
        Mc = np.zeros((B, self.S, 3), dtype=dtype)
        Fc += self.mass[None, :, None] * np.asarray(gravity)[None, None, :]
        valid = (self.pt_idx[..., 0] >= 0)[None, :, :, None]
        Fd = np.where(valid, F_on_rod, 0.0)
        Fc[:, df] -= Fd.sum(1)
        Mc[:, df] -= (cross(r_w, Fd) + np.where(valid, Mt, 0.0)).sum(1)
        if ext is not None:  # tendons and tip load: frame wrenches of the core (vp_model.tendons)
            ext.wrenches(fr, kin, Fc, Mc)
        Qc = -self.core_stiff_q[None] * q + generalised_forces(kin, Fc, Mc)
        out = np.zeros((B, self.n + 1), dtype=dtype)
        out[:, self.core_idx] = Qc[..., : self.nq]
        out[:, self.curv_idx[..., 0]] = Qb
        if not self.planar:
            out[:, self.curv_idx[..., 1]] = Qg
        out[:, self.len_idx] = Ql
        out[:, self.pt_idx] = c_pt
        out[:, self.tan_idx[..., 0]] = c_t0
        out[:, self.tan_idx[..., 1]] = c_t1
        res = out[:, : self.n]
        extra = {}
        if record:
            extra.update(
                kin=kin,
                chain=ch,
                p_hole=p_h,
                p_rod=p_r,
                t_rod=t_r,
                dz=dz,
                dx=dx,
                dy=dy,
                F_on_rod=F_on_rod,
                couple=Mt,
                q=q,
                beta=beta,
                gamma=gamma,
                ell=ell,
                mu=mu,
                nu=nu,
            )
        return (res, extra) if record else res

    # ------------------------------------------------------------------ Jacobian
    def residual_and_jacobian(self, x, tensions, gravity, phi=None, ext=None):
        """(r (n,), J (n, n)) at x: exact to round-off (see the module docstring).  The tendons and
        tip load (``ext``) act on the core only: the core lanes differentiate them."""
        k = self.kernel() if ext is None or not ext.active else None
        if k is not None and hasattr(k, "residual_and_jacobian"):  # compiled (spatial), the same J
            return k.residual_and_jacobian(x, tensions, gravity, phi)
        lanes = self.residual(x[None, :] + self.E, tensions, gravity, phi, lanes=self._lane_maps, ext=ext)
        r = np.real(lanes[0])
        D = np.imag(lanes[1:]) / COMPLEX_STEP  # (lanes-1, n): row = lane, col = residual row
        n, nk, npr = self.n, self.n_core, self.n_primal
        J = np.zeros((n, n))
        J[:, :nk] = D[:nk].T
        if self._fill is not None:
            rows, cols, lanes_i = self._fill
            J[rows, cols] = D[lanes_i - 1, rows]
            # core rows x rod columns: the transpose of rod rows x core columns (a Hessian; the
            # friction terms are constant forces on the rod lengths)
            rp = self.rod_primal_rows
            J[np.ix_(self.core_rows, rp)] = D[:nk, rp]
        # multiplier columns: (dc/dx)^T
        J[:npr, npr:] = J[npr:, :npr].T
        return r, J

    def scaled_norm(self, r) -> float:
        v = float(np.max(np.abs(r) / self.row_scale)) if r.size else 0.0
        return v if np.isfinite(v) else np.inf
