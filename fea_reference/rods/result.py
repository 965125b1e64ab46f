"""Assembly of the :class:`~vp_model.results.StaticResult` from a solved shooting problem."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

__all__ = ["assemble"]


def _to3(xz: np.ndarray, y=0.0) -> np.ndarray:
    out = np.zeros(xz.shape[:-1] + (3,))
    out[..., 0], out[..., 1], out[..., 2] = xz[..., 0], y, xz[..., 1]
    return out


def _planar_frames(theta: np.ndarray) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    R = np.zeros(theta.shape + (3, 3))
    R[..., 0, 0], R[..., 0, 2], R[..., 1, 1], R[..., 2, 0], R[..., 2, 2] = c, s, 1.0, -s, c
    return R


def _polyline(tr: np.ndarray, n_spans: int) -> np.ndarray:
    """(n, 3) polyline of one backbone from its per-span step positions (nd, steps+1, 3)."""
    pts = [tr[0, 0]] + [p for k in range(n_spans) for p in tr[k, 1:]]
    return np.array(pts)


def assemble(design, load, prob, x: np.ndarray):
    """(fields, details) of the result from the converged unknowns ``x``."""
    lay = prob.lay
    _, rec = prob(np.asarray(x, dtype=float)[None, :], record=True)
    rec = {k: (v[0] if isinstance(v, np.ndarray) else v) for k, v in rec.items()}
    nr = lay.n_rods
    S = rec["start"]  # (nd, nb, ns)
    g = lay.gravity
    if prob.planar:
        disk_p = _to3(rec["disk_xz"])
        disk_R = _planar_frames(rec["disk_theta"])
        F_rod = _to3(rec["force_on_rod_xz"])  # (nd, nr, 3), per backbone
        C_rod = np.zeros(F_rod.shape)
        C_rod[..., 1] = rec["couple_on_rod_y"]
        n0 = _to3(S[0, :, 3:5])  # (nb, 3)
        m0 = np.zeros((nr + 1, 3))
        m0[:, 1] = S[0, :, 5]
        ip = _to3(rec["int_p_ds_xz"])  # (nb, 3)
        mb2 = S[0, 1:, 5] ** 2
    else:
        disk_p, disk_R = rec["disk_p"], rec["disk_R"]
        F_rod, C_rod = rec["force_on_rod"], rec["couple_on_rod"]
        n0, m0 = S[0, :, 6:9], S[0, :, 9:12]
        ip = rec["int_p_ds"]
        mb2 = np.sum(m0[1:, :2] ** 2, axis=1)
    # curvature per span (rotation vector of the span, in its start disk frame) and twist
    curv, twist = curvatures_from_frames(disk_R, lay.spans_m)
    tr = rec["trace"]  # (nd, steps+1, nb, 2|3)
    if prob.planar:
        tr = _to3(tr)
    backbones = {"core": _polyline(tr[:, :, 0], lay.n_disks)}
    axial = {}
    ell = rec["ell"]  # (nd, nr)
    arc_end = np.cumsum(lay.spans_m)
    contact, pull_in, guide_force, actuator, plate_axial, m_guide = {}, {}, {}, {}, {}, {}
    for b in range(nr):
        cnt = lay.count[b]
        term = int(lay.term[b])
        rows = F_rod[:term, b] / cnt
        length = float(ell[:term, b].sum())
        for name in lay.names[b]:
            ry = rows.copy()
            if prob.planar:
                ry[:, 1] = 0.0
            contact[name] = ry
            pull_in[name] = float(arc_end[term - 1] - length)
            guide_force[name] = (-n0[b + 1] / cnt).tolist()
            plate_axial[name] = float(n0[b + 1, 2] / cnt)
            actuator[name] = float((n0[b + 1, 2] + mb2[b] / (2 * lay.rod_ei[b])) / cnt)
            m_guide[name] = float(np.sqrt(mb2[b]) / cnt)
            backbones[name] = _polyline(tr[:, :, b + 1], term)
            if prob.planar:  # a merged mirror rod runs at its own y offset
                backbones[name][:, 1] = design.rod(name).hole_local_m[1]
            axial[name] = {
                "before_n": (rec["rod_axial_before"][:term, b] / cnt).tolist(),
                "after_n": (rec["rod_axial_after"][: term - 1, b] / cnt).tolist(),
                "normal_contact_n": (np.abs(rec["normal_force"][: term - 1, b]) / cnt).tolist(),
            }
    # global balance of the whole robot (external: clamp, guides, weights)
    w_lin = np.concatenate([[lay.core_rho_a], lay.rod_rho_a])
    lengths = np.concatenate([[lay.length_m], ell.sum(axis=0)])
    p_base = np.vstack([np.zeros(3), lay.hole_local_m])
    F_ext = -n0.sum(axis=0) + (w_lin * lengths).sum() * g + lay.disk_mass_kg.sum() * g
    M_ext = (
        (-m0 + np.cross(p_base, -n0)).sum(axis=0)
        + np.cross((w_lin[:, None] * ip).sum(axis=0), g)
        + np.cross((lay.disk_mass_kg[:, None] * disk_p).sum(axis=0), g)
    )
    details = {
        "rod_pull_in_m": pull_in,
        "base_reactions": {
            "core_force_n": (-n0[0]).tolist(),
            "core_moment_n_m": (-m0[0]).tolist(),
            "rod_guide_force_n": guide_force,
            "rod_actuator_force_n": actuator,
            "rod_axial_force_at_plate_n": plate_axial,
            "rod_guide_moment_n_m": m_guide,
        },
        "global_force_balance_n": F_ext.tolist(),
        "global_moment_balance_n_m": M_ext.tolist(),
        "core_twist_per_span_rad": twist,
        "disk_rotations": disk_R,
        "backbones_m": backbones,
        "rod_axial_force_at_holes": axial,
        "bending_energy_j": float(rec["bending_energy_j"]),
        "gravity_potential_j": float(rec["gravity_potential_j"]),
        "rod_span_lengths_m": {n: ell[: int(lay.term[b]), b].tolist() for b in range(nr) for n in lay.names[b]},
    }
    return disk_p, curv, contact, details


def curvatures_from_frames(disk_R: np.ndarray, spans_m: np.ndarray):
    """(curvatures (nd, 2), twist (nd,)) of each span from the relative rotation of its end frames."""
    R_prev = np.concatenate([np.eye(3)[None], disk_R[:-1]], axis=0)
    rel = np.einsum("kji,kjl->kil", R_prev, disk_R)
    phi = Rotation.from_matrix(rel).as_rotvec()
    return np.stack([phi[:, 1], -phi[:, 0]], axis=1) / spans_m[:, None], phi[:, 2]


def assemble_energy(design, load, pe, v: np.ndarray):
    """(fields, details) of the result from a solved :class:`~.energy_planar.PlanarEnergy`."""
    lay = pe.lay
    st = pe.state(v)
    nr = lay.n_rods
    g = lay.gravity
    disk_p = _to3(st["disk_xz"])
    disk_R = _planar_frames(st["disk_theta"])
    curv, twist = curvatures_from_frames(disk_R, lay.spans_m)
    arc_end = np.cumsum(lay.spans_m)
    bm = st["base_mult"]  # (nb, 3): x, z, theta
    contact, pull_in, guide_force, actuator, plate_axial, m_guide, spans = {}, {}, {}, {}, {}, {}, {}
    backbones = {"core": _to3(st["polylines_xz"][0])}
    for r in range(nr):
        cnt, term = lay.count[r], int(lay.term[r])
        rows = np.zeros((term, 3))
        rows[:, 0], rows[:, 2] = -st["hole_mult"][r, :term, 0] / cnt, -st["hole_mult"][r, :term, 1] / cnt
        ell = st["ell"][r + 1]
        m0 = abs(bm[r + 1, 2])
        n0z = bm[r + 1, 1]
        for name in lay.names[r]:
            contact[name] = rows.copy()
            pull_in[name] = float(arc_end[term - 1] - ell.sum())
            guide_force[name] = [float(-bm[r + 1, 0] / cnt), 0.0, float(-n0z / cnt)]
            plate_axial[name] = float(n0z / cnt)
            actuator[name] = float((n0z + m0**2 / (2 * lay.rod_ei[r])) / cnt)
            m_guide[name] = float(m0 / cnt)
            spans[name] = ell.tolist()
            backbones[name] = _to3(st["polylines_xz"][r + 1], design.rod(name).hole_local_m[1])
    # global balance: reactions (clamp, guides) + discrete weights (trapezoidal, as the energy)
    F = np.zeros(3)
    M = np.zeros(3)
    rho = np.concatenate([[lay.core_rho_a], lay.rod_rho_a])
    bend = grav = 0.0
    for b in range(nr + 1):
        P = _to3(st["polylines_xz"][b])
        w = np.zeros(len(P))
        h = np.repeat(st["ell"][b] / pe.N, pe.N)
        w[:-1] += 0.5 * h
        w[1:] += 0.5 * h
        Wn = rho[b] * w[:, None] * g[None, :]
        react = np.array([-bm[b, 0], 0.0, -bm[b, 1]])
        F += Wn.sum(axis=0) + react
        M += np.cross(P, Wn).sum(axis=0) + np.cross(P[0], react) + np.array([0.0, -bm[b, 2], 0.0])
        bend += float(np.sum(0.5 * (pe.ei_b[b]) * np.diff(st["theta"][b]) ** 2 / h))
        grav += float(-np.sum(Wn * P))
    Wd = lay.disk_mass_kg[:, None] * g[None, :]
    F += Wd.sum(axis=0)
    M += np.cross(disk_p, Wd).sum(axis=0)
    grav += float(-np.sum(Wd * disk_p))
    details = {
        "rod_pull_in_m": pull_in,
        "base_reactions": {
            "core_force_n": [float(-bm[0, 0]), 0.0, float(-bm[0, 1])],
            "core_moment_n_m": [0.0, float(-bm[0, 2]), 0.0],
            "rod_guide_force_n": guide_force,
            "rod_actuator_force_n": actuator,
            "rod_axial_force_at_plate_n": plate_axial,
            "rod_guide_moment_n_m": m_guide,
        },
        "global_force_balance_n": F.tolist(),
        "global_moment_balance_n_m": M.tolist(),
        "core_twist_per_span_rad": twist,
        "disk_rotations": disk_R,
        "backbones_m": backbones,
        "bending_energy_j": bend,
        "gravity_potential_j": grav,
        "rod_span_lengths_m": spans,
    }
    return disk_p, curv, contact, details
