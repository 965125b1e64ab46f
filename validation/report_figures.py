"""The report's figures: for each study, the charts (:mod:`validation.plots`) and off-screen
renders (:mod:`validation.render`) drawn from its result (:func:`study_figures`).  Drawing
only: every solve is a cached grid point of the studies.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .studies import Context, StudyResult

__all__ = ["study_figures", "FIGURE_NEEDS"]

#: the other studies whose results a study's figures read (``ctx.need``)
FIGURE_NEEDS = {"reproduction": ("convergence",)}


def study_figures(name: str, res: StudyResult, ctx: Context, figdir: Path, render: bool, notes: list[str]) -> list[str]:
    """The figure files of study ``name``, drawn into ``figdir``; a failed render goes to ``notes``."""
    from . import figstyle, plots

    out: list[str] = []

    def save(fig_ax, fname):
        out.append(plots.save(fig_ax[0], figdir / fname))

    def styled(fig_ax, fname):  # the suite's figure style: saved at figstyle.DPI
        out.append(figstyle.save(fig_ax[0], figdir / fname))

    if name == "friction":
        styled(plots.friction_table2(res), "friction_table2.png")
    elif name == "convergence":
        save(plots.convergence(res, "f1_hz"), "convergence_f1.png")
        save(plots.convergence(res, "tip_sag_mm"), "convergence_tip_sag.png")
    elif name == "speed":
        for q in ("f1_hz", "tip_sag_mm"):
            save(plots.pareto(res.tables[f"pareto_{q}"], q, res.data.reference), f"pareto_{q}.png")
        if "pareto_actuated_tip" in res.tables:
            save(
                plots.pareto(res.tables["pareto_actuated_tip"], "actuated tip, worst case", "rods, free holes"),
                "pareto_actuated_tip.png",
            )
    elif name == "scaling" and res.data is not None and res.data.fits:
        from .report_scaling import scaling_chart

        styled((scaling_chart(res.data),), "scaling_cost.png")
    elif name == "ladder":
        from . import plots_ladder

        if res.tables.get("ladder_summary"):
            fig = plots_ladder.ladder_chart(res.tables["ladder_summary"], getattr(res.data, "robots", None))
            out.append(figstyle.save(fig, figdir / "ladder_chart.png"))
    elif name == "actuated":
        out.extend(_actuated_figures(res, ctx, figdir, render, notes))
    elif name == "actuated_dynamics":
        out.extend(plots.dynamics_study_figures(res, figdir))
    elif name == "stability":
        styled(plots.straight_starts(res.tables["straight_starts"]), "stability_straight_starts.png")
        styled(plots.tension_sweep(res.tables["tension_sweep"]), "stability_tension.png")
        styled(plots.friction_contraction(res.tables["friction_contraction"]), "stability_friction_mu.png")
        styled(plots.regularization(res.tables["contact_regularization"]), "stability_regularization.png")
    elif name == "discrepancy":
        save(plots.waterfall(res.tables["waterfall"]), "discrepancy_waterfall.png")
        from . import plots_discrepancy

        if res.tables.get("inverse_budget"):
            fig = plots_discrepancy.inverse_budget_chart(res.tables["inverse_budget"], pair_window_hz=0.15)
            out.append(figstyle.save(fig, figdir / "discrepancy_inverse_budget.png"))
        spectra = getattr(res.data, "spectra", None)
        if spectra:
            fig = plots_discrepancy.fft_spectra_chart(spectra, f_max_hz=16.0)
            out.append(figstyle.save(fig, figdir / "discrepancy_fft_spectra.png"))
    elif name == "reproduction":
        out.extend(_shape_figures(res, ctx, figdir, render, notes))
    return out


def _actuated_figures(res: StudyResult, ctx: Context, figdir: Path, render: bool, notes: list[str]) -> list[str]:
    """Tip error against tension per VP variant, shapes of VP and reference overlaid, a render
    of the reference with its contact forces (drawing only: the solves are the study's points)."""
    from . import figstyle, plots
    from .studies.actuated import COUPLED, VP_DEFAULT, variant_label

    data = res.data
    if not data.scenes:
        return []
    out = []
    rows = res.tables["tip_errors"]
    for g in sorted({s["gravity"] for s in data.scenes}, reverse=True):
        for fam in ("rod11", "rod22"):
            if any(r["case"].startswith(fam) and r["gravity_m_s2"] == g for r in rows):
                fig, _ = plots.actuated_errors(rows, gravity=g, mu=0.0, family=fam)
                out.append(figstyle.save(fig, figdir / f"actuated_errors_{fam}_g{g:g}.png"))
    from .studies.actuated import SPATIAL_CASES  # x-z shapes: the out-of-plane scenes are not drawn

    cases = list(
        dict.fromkeys(
            s["case"] for s in data.scenes if s["gravity"] == 9.81 and s["mu"] == 0.0 and s["case"] not in SPATIAL_CASES
        )
    )
    shown = [(variant_label(VP_DEFAULT), "VP, paper contact (reg 1e-3)")]
    shown += [
        (variant_label(v), f"VP coupled, {v['holes']} holes")
        for v in COUPLED
        if v["subsegments"] == 1 and variant_label(v) in {variant_label(w) for w in data.variants}
    ]
    shapes = {}
    for c in cases:
        key = f"{c}|9.81|0.0"
        sh = {}
        for holes in ("free", "tied"):
            r = data.reference.get(f"{key}|{holes}") or {}
            if r.get("converged"):
                sh[f"rods, {holes} holes"] = r["disk_positions_m"]
        for lab, name in shown:
            r = data.vp.get(f"{key}|{lab}") or {}
            if r.get("converged"):
                sh[name] = r["disk_positions_m"]
        shapes[c] = sh
    fig, _ = plots.actuated_shapes(
        shapes,
        cases,
        title="Actuated shapes (disk centres, g = 9.81 m/s$^2$, mu = 0): VP against the exact rods reference",
    )
    out.append(figstyle.save(fig, figdir / "actuated_shapes.png"))
    if render:
        try:
            from . import render as rnd

            for c in ("rod11-30N", "rod22-30N"):
                r = data.reference.get(f"{c}|9.81|0.0|free") or {}
                if r.get("converged") and r.get("backbones_m"):
                    out.append(
                        rnd.render_reference(
                            ctx.design,
                            r["disk_positions_m"],
                            r["disk_rotations"],
                            r["backbones_m"],
                            r["contact_forces_n"],
                            figdir / f"render_rods_{c}.png",
                            f"rods reference, free holes, {c}, g = 9.81",
                        )
                    )
        except Exception as exc:  # a render failure is reported, the report still gets written
            notes.append(f"rods render failed: {type(exc).__name__}: {exc}")
    return out


def _shape_figures(res: StudyResult, ctx: Context, figdir: Path, render: bool, notes: list[str]) -> list[str]:
    """Shapes, curvature histories and renders of the reproduction study (drawing only: every
    solve is a cached grid point of the studies)."""
    from . import figstyle, plots

    out = []
    d = ctx.design
    data = res.data
    st = data.statics
    conv = ctx.need("convergence")
    fe = sorted([r for r in conv.data.raw if r.get("family") == "beam-sliding"], key=lambda r: r["h_m"])
    shapes = {"VP static (as built), zero actuation": st.get("zero-actuation")}
    if fe:
        shapes["beam FE, rods sliding"] = fe[0]["disk_positions_m"]
    solid = sorted([r for r in conv.data.raw if r.get("family") == "solid"], key=lambda r: r["h_m"])
    if solid:
        shapes["solid FE (finest)"] = solid[0]["disk_positions_m"]
    dyn = data.dynamics
    if "zero-actuation" in dyn and "steady_m" in dyn["zero-actuation"]:
        shapes["VP dynamic, steady state"] = dyn["zero-actuation"]["steady_m"]
    fig, ax = plots.static_shapes(
        {k: v for k, v in shapes.items() if v is not None},
        title="Zero actuation, sag under gravity: VP vs FE (Fig. 13 style)",
        aspect="stretch",
    )
    out.append(figstyle.save(fig, figdir / "shapes_zero_actuation.png"))
    # Figs. 11-12, 16-19 style: the VP static shapes of the tension cases
    sols = data.shapes
    mu = next(iter(sols.values())).mu if sols else float("nan")
    fig, ax = plots.static_shapes(
        {c: np.asarray(r.disk_positions_m) for c, r in sols.items()},
        title=f"VP static shapes of the paper's cases (mu = {mu:.3g}; Figs. 11-12, 16-19)",
    )
    out.append(figstyle.save(fig, figdir / "shapes_cases.png"))
    for c in ("rod11-10N", "rod22-10N"):
        if c in dyn and "steady_m" in dyn[c] and c in st:
            fig, ax = plots.static_shapes(
                {"VP static": st[c], "VP dynamic steady state": dyn[c]["steady_m"]},
                title=f"{c}: static vs dynamic steady state (Figs. 11-12)",
            )
            out.append(figstyle.save(fig, figdir / f"shapes_static_vs_dynamic_{c}.png"))
    for c, r in dyn.items():
        if "history_beta" in r:
            fig, ax = plots.curvatures(
                r["history_t_s"],
                r["history_beta"],
                title=f"VP dynamic simulation, {c}: beta curvature of each subsegment against time (Figs. 8-10)",
            )
            out.append(plots.save(fig, figdir / f"curvatures_{c}.png"))
    if not any("history_beta" in r for r in dyn.values()):
        notes.append(
            "beta/gamma curvature histories (Figs. 8-10): "
            + (data.dynamics_reason or "no history recorded")
            + "; the static curvature profiles are in reproduction_statics.csv."
        )
    if render:
        try:
            from . import render as rnd

            def bg(rec):
                q = np.asarray(rec.curvatures_per_m)
                return q[:, 0], q[:, 1]

            sh = {"zero actuation": bg(data.zero_shape)} if data.zero_shape is not None else {}
            sh.update({c: bg(r) for c, r in sols.items()})
            out.append(rnd.render_cases(d, sh, figdir / "render_static_cases.png"))
            if "rod11-30N" in sols:
                out.append(
                    rnd.render_robot(
                        d, *bg(sols["rod11-30N"]), figdir / "render_rod11-30N.png", "VP static, rod 1-1 at 30 N"
                    )
                )
            modes = {}
            for fam, lab in (
                ("vp-paper", "VP, paper lumping"),
                ("vp", "VP, tributary wire"),
                ("beam-sliding", "beam, sliding"),
                ("solid", "solid"),
            ):
                rs = sorted([r for r in conv.data.raw if r.get("family") == fam], key=lambda r: -r["h_m"])
                if not rs:
                    continue
                r = rs[0] if fam.startswith("vp") else rs[-1]
                labels = r["mode_labels"][:2]
                k = labels.index("bending-x") if "bending-x" in labels else 0
                f1 = r["frequencies_hz"][k]
                disc = (
                    f"{r['level']} subsegment{'s' if r['level'] != 1 else ''} per spacing"
                    if fam.startswith("vp")
                    else f"{r['level']} elements per spacing"
                    if fam.startswith("beam")
                    else f"h = {r['h_m'] * 1e3:g} mm"
                )
                kind = {"bending-x": "1st bending, gravity plane x-z", "bending-y": "1st bending, plane y-z"}.get(
                    labels[k], f"mode 1 ({labels[k]})"
                )
                modes[f"{lab} ({disc})"] = (f1, np.asarray(r["mode_shapes"][k]), kind)
            out.append(rnd.render_modes(d, modes, figdir / "render_first_modes.png"))
            if data.solid_vtu:
                import shutil

                vtu = figdir.parent / "tables" / "solid_gravity.vtu"
                shutil.copyfile(data.solid_vtu, vtu)
                out.append(rnd.render_solid(vtu, figdir / "render_solid_deformed.png", scale=10.0))
            else:
                notes.append(data.solid_note)
        except Exception as exc:  # a render failure is reported, the report still gets written
            notes.append(f"renders failed: {type(exc).__name__}: {exc}")
    return out
