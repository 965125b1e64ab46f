"""Which lumping is the VP's default: the paper's, tributary, or consistent (issue 22).

A *consistent* treatment of the wire distributes its weight and inertia along every arc
instead of lumping them at the arc ends.  It is measured here without writing it: a VP with
``fine`` subsegments per disk spacing and tributary lumping whose curvatures are constrained
equal within each coarse arc (``coarse`` arcs per spacing), q_fine = T q_coarse
(:func:`constraint_matrix`), has the coarse model's kinematics (``coarse`` circular arcs per
spacing) and, as ``fine`` grows, the wire's mass spread along each arc: the *consistent proxy*.

* Statics: the virtual-power residual of the constrained model is T^T Q_fine(T q) (Eq. (4)
  restricted to the constrained velocities), solved by Newton (:func:`proxy_static`); gravity
  only, so no rod contact forces (the paper contact's rods bend with the core).
* Modes: K_c = -d(T^T Q_fine(T q))/dq (complex step, both bending planes) and
  M_c = T^T M_wgt T (Eq. (57)) about that rest state; f = sqrt(eig(K_c, M_c)) / (2 pi)
  (:func:`proxy_modes`).

With ``fine == coarse`` (T = I) the proxy *is* the plain tributary VP at ``coarse``
subsegments (``tests/test_lumping_choice.py`` checks it).  :func:`lumping_rows` compares, at
the coarse levels n = 1, 2, the paper's lumping, tributary lumping and the proxy (N_f = 8, 16)
on the tip sag and f1 against the converged VP (n = 16, tributary, geometry masses) and the
beam reference (:mod:`fea_reference.beam`, 8 elements per spacing), on the prototype and five
designs of the design sweep.  ``python -m validation.studies.lumping_choice`` prints the table.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from vp_model.contact import Friction
from vp_model.design import RobotDesign
from vp_model.loadcase import LoadCase
from vp_model.lumping import Lumping
from vp_model.model import cached_model
from vp_model.newton import complex_step_jacobian, complex_step_lanes, newton_solve
from vp_model.results import InputError

__all__ = [
    "PAPER",
    "TRIBUTARY",
    "SWEEP_DESIGNS",
    "ProxyStatic",
    "constraint_matrix",
    "proxy_static",
    "proxy_modes",
    "study_designs",
    "lumping_rows",
    "main",
]

#: the paper's lumping (Table 1 masses, one spacing of wire centred on each disk)
PAPER = Lumping(mass="table1", inertia="geometry", wire="paper")
#: tributary lumping with geometry masses (each arc's wire split between its end frames)
TRIBUTARY = Lumping(mass="geometry", inertia="geometry", wire="tributary")
#: five designs of the design sweep (docs/design-sweep/sweep_designs.csv, its parameters):
#: 2-3 segments, 2-5 disks each, short and long spacings, rods thinner and thicker than the core,
#: gravity-sag estimates 0.7-9.7 % of the length
SWEEP_DESIGNS = {
    "d0002": (2, 3, 0.052196876, 0.016906924, 0.000647552, 0.001204074, 0.199541643),
    "d0012": (1, 5, 0.051532172, 0.00660161, 0.000746341, 0.000794148, 0.067745248),
    "d0014": (3, 3, 0.039024866, 0.012529337, 0.00143573, 0.0013001, 0.168915968),
    "d0018": (2, 5, 0.046372758, 0.009838792, 0.001043914, 0.000975218, 0.397403952),
    "d0024": (2, 5, 0.021560002, 0.012799502, 0.000705134, 0.001367974, 0.314678365),
}
#: Newton tolerance of the proxy statics (an equivalent curvature, 1/m, as VPOptions.tol)
TOL = 1e-10


def constraint_matrix(n_disks: int, coarse: int, fine: int) -> np.ndarray:
    """T (n_disks fine, n_disks coarse): fine arc m takes the curvature of coarse arc
    m // (fine / coarse) (arcs numbered from the base, ``coarse`` / ``fine`` per spacing)."""
    for name, v in (("n_disks", n_disks), ("coarse", coarse), ("fine", fine)):
        if not isinstance(v, (int, np.integer)) or isinstance(v, bool) or v < 1:
            raise InputError(f"{name} must be an integer >= 1, got {v!r}", field=name)
    if fine % coarse:
        raise InputError(f"fine ({fine}) must be a multiple of coarse ({coarse}) arcs per spacing", field="fine")
    sf, k = n_disks * fine, fine // coarse
    T = np.zeros((sf, n_disks * coarse))
    T[np.arange(sf), np.arange(sf) // k] = 1.0
    return T


@dataclass(frozen=True, eq=False)
class ProxyStatic:
    """Rest state of the constrained fine model (SI units)."""

    design: RobotDesign
    coarse: int
    fine: int
    #: T (S_fine, S_coarse) of :func:`constraint_matrix`
    T: np.ndarray
    #: coarse curvatures (beta, gamma) per coarse arc (1/m), (S_coarse, 2)
    q_coarse: np.ndarray
    #: the fine model's curvatures T q_coarse (1/m), (S_fine, 2)
    q_fine: np.ndarray
    #: disk centre positions (m), (n_disks, 3)
    disk_positions_m: np.ndarray
    converged: bool
    iterations: int
    #: |T^T Q|_inf / min(L EJ) at the solution (1/m)
    residual: float
    message: str


def _fine_model(design: RobotDesign, fine: int, lumping: Lumping | None):
    return cached_model(design, fine, lumping or TRIBUTARY)


def proxy_static(
    design: RobotDesign,
    load: LoadCase | None = None,
    *,
    coarse: int = 1,
    fine: int = 8,
    lumping: Lumping | None = None,
    max_iterations: int = 50,
) -> ProxyStatic:
    """Planar rest state of the ``fine`` model constrained to ``coarse`` arcs per spacing:
    Newton on T^T Q_fine(T q) = 0 (beta only: gravity in the x-z plane, no rod tension).
    ``lumping`` of the fine model (default :data:`TRIBUTARY`)."""
    load = load if load is not None else LoadCase(tensions_n={}, name="zero")
    bound = load.bind(design)
    if np.any(bound.tensions):
        raise InputError("proxy_static takes gravity-only loads (no rod tension)", field="load")
    if abs(bound.gravity_vector_m_s2[1]) > 0:
        raise InputError("proxy_static is planar: gravity must lie in the x-z plane", field="load")
    model = _fine_model(design, fine, lumping)
    fr = model.frames
    T = constraint_matrix(design.n_disks, coarse, fine)
    fric = Friction()

    def residual(X):  # (B, S_c) -> (B, S_c)
        q = np.zeros(X.shape[:-1] + (fr.n_frames, 2), dtype=X.dtype)
        q[..., 0] = X @ T.T
        Q = model.generalised_forces(q, bound, fric, planar=True, contacts=False)
        return Q[..., 0] @ T

    scale = float(np.min((T.T @ fr.lengths_m) * (T.T @ fr.core_ej) / T.sum(0)))
    rep = newton_solve(residual, np.zeros(T.shape[1]), scale=scale, tol=TOL, max_iterations=max_iterations)
    qc = np.zeros((T.shape[1], 2))
    qc[:, 0] = rep.x
    qf = T @ qc
    return ProxyStatic(
        design=design,
        coarse=coarse,
        fine=fine,
        T=T,
        q_coarse=qc,
        q_fine=qf,
        disk_positions_m=np.asarray(model.disk_positions(qf)),
        converged=rep.converged,
        iterations=rep.iterations,
        residual=rep.residual,
        message=rep.message,
    )


def proxy_modes(st: ProxyStatic, load: LoadCase | None = None, n_modes: int = 2, lumping: Lumping | None = None):
    """The lowest ``n_modes`` natural frequencies (Hz) of the constrained model about ``st``, both
    bending planes: K_c = T^T K_fine T by the complex step of T^T Q_fine(T q) (a constant T, so
    exact), M_c = T^T M_wgt(T q) T (Eq. (57))."""
    from vp_model.dynamics.system import VPDynamics

    load = load if load is not None else LoadCase(tensions_n={}, name="zero")
    bound = load.bind(st.design)
    model = _fine_model(st.design, st.fine, lumping)
    fr = model.frames
    Tx = np.kron(st.T, np.eye(2))  # x = q.ravel(): (beta, gamma) per arc
    xc = st.q_coarse.ravel()
    X = complex_step_lanes(xc)
    qf = (X @ Tx.T).reshape(X.shape[0], fr.n_frames, 2)
    Q = model.generalised_forces(qf, bound, Friction(), planar=False, contacts=False)
    K = -complex_step_jacobian(Q.reshape(X.shape[0], -1) @ Tx)
    g = bound.gravity_vector_m_s2
    dyn = VPDynamics(model, np.zeros(fr.n_rods), g, planar=False, check_mass=False, backend="numpy")
    M = Tx.T @ dyn.mass_matrix(st.q_fine.ravel()) @ Tx
    lam = scipy.linalg.eigh(0.5 * (K + K.T), 0.5 * (M + M.T), eigvals_only=True)
    return np.sqrt(np.clip(lam[:n_modes], 0.0, None)) / (2.0 * np.pi)


def study_designs(ids=None) -> dict:
    """name -> design: the prototype and the sweep designs ``ids`` (default all of
    :data:`SWEEP_DESIGNS`)."""
    from vp_model.design import prototype

    from validation.sweep.space import PARAMS, design_from_params

    out = {"prototype": prototype()}
    for i in SWEEP_DESIGNS if ids is None else ids:
        out[i] = design_from_params(dict(zip(PARAMS, SWEEP_DESIGNS[i])))
    return out


def _sag_m(design: RobotDesign, positions) -> float:
    return float(np.linalg.norm(np.asarray(positions)[-1] - np.array([0.0, 0.0, design.length_m])))


def _pct(v: float, ref: float) -> float:
    return (v / ref - 1.0) * 100.0


def _plain(design, load, n: int, lumping: Lumping) -> tuple[float, float]:
    """(sag m, f1 Hz) of the plain VP (paper contact: gravity only, no contact forces; torsion-free
    modes, as the proxy's: f1 is a bending mode)."""
    from vp_model.dynamics.modes import solve_modes
    from vp_model.statics.solve import solve_static

    st = solve_static(design, load, contact="paper", subsegments=n, lumping=lumping, raise_on_failure=True)
    md = solve_modes(design, load, 2, contact="paper", subsegments=n, lumping=lumping, torsion=False)
    return _sag_m(design, st.disk_positions_m), float(np.real(md.frequencies_hz[0]))


def lumping_rows(designs: dict | None = None, coarse=(1, 2), fine=(8, 16), converged_n: int = 16) -> list[dict]:
    """Rows of the comparison: per design and coarse level, the paper's lumping, tributary and the
    consistent proxy at each ``fine``; tip sag (mm) and f1 (Hz) with their errors (%) against the
    converged VP (``converged_n`` subsegments, :data:`TRIBUTARY`) and the beam reference."""
    from fea_reference import beam

    designs = study_designs() if designs is None else designs
    load = LoadCase(tensions_n={}, name="zero")
    bopt = beam.BeamOptions(elements_per_spacing=8)
    rows = []
    for name, d in designs.items():
        b_sag = _sag_m(d, beam.solve_static(d, load, bopt).disk_positions_m)
        b_f1 = float(beam.solve_modes(d, load, 2, bopt).frequencies_hz[0])
        c_sag, c_f1 = _plain(d, load, converged_n, TRIBUTARY)
        base = {"design": name, "n_disks": d.n_disks}

        def row(variant, n, sag, f1, **extra):
            rows.append(
                {
                    **base,
                    "variant": variant,
                    "n": n,
                    "sag_mm": sag * 1e3,
                    "sag_vs_vp_pct": _pct(sag, c_sag),
                    "sag_vs_beam_pct": _pct(sag, b_sag),
                    "f1_hz": f1,
                    "f1_vs_vp_pct": _pct(f1, c_f1),
                    "f1_vs_beam_pct": _pct(f1, b_f1),
                    **extra,
                }
            )

        row("beam reference", None, b_sag, b_f1)
        row(f"converged VP (tributary, n={converged_n})", converged_n, c_sag, c_f1)
        for n in coarse:
            row("paper", n, *_plain(d, load, n, PAPER))
            row("tributary", n, *_plain(d, load, n, TRIBUTARY))
            for nf in fine:
                if nf % n:
                    continue
                st = proxy_static(d, load, coarse=n, fine=nf)
                if not st.converged:
                    raise RuntimeError(f"{name}: proxy n={n} N_f={nf} did not converge: {st.message}")
                f1 = float(proxy_modes(st, load, 1)[0])
                row(f"consistent proxy (N_f={nf})", n, _sag_m(d, st.disk_positions_m), f1)
    return rows


def format_rows(rows: list[dict]) -> str:
    """The rows as a fixed-width text table."""
    head = (
        f"{'design':10s} {'variant':32s} {'n':>3s} {'sag mm':>9s} {'vs VP16':>8s} {'vs beam':>8s} "
        f"{'f1 Hz':>8s} {'vs VP16':>8s} {'vs beam':>8s}"
    )
    lines = [head, "-" * len(head)]
    for r in rows:
        n = "" if r["n"] is None else str(r["n"])
        lines.append(
            f"{r['design']:10s} {r['variant']:32s} {n:>3s} {r['sag_mm']:9.4f} {r['sag_vs_vp_pct']:+8.3f} "
            f"{r['sag_vs_beam_pct']:+8.3f} {r['f1_hz']:8.4f} {r['f1_vs_vp_pct']:+8.3f} {r['f1_vs_beam_pct']:+8.3f}"
        )
    return "\n".join(lines)


def main(argv=None) -> int:
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--designs", nargs="*", default=None, help=f"sweep design ids (default {' '.join(SWEEP_DESIGNS)})")
    ap.add_argument("--fine", nargs="*", type=int, default=[8, 16], help="N_f of the proxy (default 8 16)")
    args = ap.parse_args(argv)
    rows = lumping_rows(study_designs(args.designs), fine=tuple(args.fine))
    print(format_rows(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
