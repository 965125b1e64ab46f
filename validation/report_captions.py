"""Titles and captions of the report's figures, keyed on the figure's file name.

The report (``report.html``, ``report.md``, ``summary.json`` ``figure_info``) shows every
figure under a title and with a one-paragraph caption that says what is plotted, against
what, and where the numbers come from; the gallery (:mod:`validation.gallery`) reuses them.
:func:`figure_info` looks a file up in :data:`CAPTIONS` (a regular expression on the file's
stem; named groups fill the templates); a figure without an entry gets the title stored in
the PNG itself (``Title`` text chunk, if any) or its file name, and an empty caption.
"""

from __future__ import annotations

import re
from pathlib import Path

__all__ = ["CAPTIONS", "figure_info", "anchor"]

_TIMES = "The note under the chart says how the times were taken (warm solves or first calls) and on what machine."

#: (stem pattern, title, caption): the first pattern that matches the whole stem wins.
CAPTIONS: list[tuple[str, str, str]] = [
    (
        r"friction_table2",
        "Friction iteration against the paper's Table 2",
        "Largest contact-force error of the contact/friction iteration against its 10th iteration, per "
        "iteration, one rod at 30 N: the paper's Table 2 against this suite's, with the friction coefficient "
        "fitted to each column and predicted for the other.",
    ),
    (
        r"convergence_f1",
        "Convergence of the first natural frequency",
        "Error of the first bending frequency against degrees of freedom for each model family as the "
        "discretisation is refined: against one shared reference (so the gap between models shows) and against "
        "each model's own limit (self-convergence).",
    ),
    (
        r"convergence_tip_sag",
        "Convergence of the tip sag under gravity",
        "Error of the gravity tip sag against degrees of freedom for each model family as the discretisation is "
        "refined: against one shared reference and against each model's own limit (self-convergence).",
    ),
    (
        r"pareto_f1_hz",
        "Speed against accuracy: first natural frequency",
        "Solve time against error in the first natural frequency for every model and discretisation; the "
        "Pareto front (no model both faster and more accurate) is joined. " + _TIMES,
    ),
    (
        r"pareto_tip_sag_mm",
        "Speed against accuracy: tip sag",
        "Solve time against error in the gravity tip sag for every model and discretisation; the Pareto "
        "front is joined. " + _TIMES,
    ),
    (
        r"scaling_cost",
        "Cost against robot size",
        "Warm static solve time against each model's own number of unknowns n on the scaled prototype (more disks "
        "per segment, more segments, more VP subsegments), one line per model with the fitted slope p of "
        "t = C n^p; grey guides of slope 1 and 3. " + _TIMES,
    ),
    (
        r"pareto_actuated_tip",
        "Speed against accuracy: actuated tip position",
        "Solve time against the worst-case actuated tip error (against the exact rods reference, free holes) "
        "for every VP variant and the tied-hole rods model; the Pareto front is joined. Each time is the "
        "median over the scenes of a warm median (one warm-up call per solver and worker process first, its "
        "time the table's first_call_s, not drawn). " + _TIMES,
    ),
    (
        r"ladder_chart",
        "The model ladder: time per solve against tip error, both robots",
        "Every rung of the ladder (model and options) on the tendon benchmark robot (Rao et al. 2021: tendon "
        "1-1 at 2 to 8 N, three tendon pairs, a 0.5 N tip force, no gravity) and on the rod-driven prototype "
        "(zero actuation, rods 1-1 and 2-2 at 10 N, g = 9.81 m/s²): the median time per solve over the cases "
        "against the worst tip error over the cases, in % of the tip deflection, against the finest "
        "reference of each robot (the Cosserat rod per subsegment; the multi-backbone rods with free holes), "
        "whose time is the dotted line (its error is 0 by definition); the hollow marker is the median error "
        "over the cases. A rung that cannot take every load (constant curvature: no tip load) or is run on "
        "some cases only (PyElastica: minutes per solve) is drawn over the cases it answers, says so in its "
        "label and is never on the Pareto front (joined, among the rungs that answer every case). The "
        "published benchmark's numbers are not available to the suite and are not drawn. " + _TIMES,
    ),
    (
        r"actuated_errors_(?P<fam>rod\d+)_g(?P<g>[-\d.e]+)",
        "Actuated tip error, {fam} cases, g = {g} m/s²",
        "VP tip error (relative to the exact rods reference's tip deflection) of each VP variant (contact "
        "regularisation, coupled contact, subsegments), against rod tension where the run has several tensions; "
        "failed solves are marked, not drawn as data.",
    ),
    (
        r"actuated_shapes",
        "Actuated shapes: VP against the exact rods reference",
        "Disk centres of the actuated cases (g = 9.81 m/s², mu = 0): the rods reference with free and tied "
        "holes and the VP solutions overlaid, and the distance of each disk centre from the reference.",
    ),
    (
        r"render_rods_(?P<case>.+)",
        "Rods reference render, {case}",
        "Off-screen render of the exact rods reference (free holes, g = 9.81 m/s²) for case {case}: every "
        "backbone and the hole contact forces on the rods as arrows (scale in the image).",
    ),
    (
        r"dynamics_frequencies",
        "Natural frequencies against tension: VP against the rods reference",
        "The first two natural frequencies (four for the out-of-plane rod 2-1) about the actuated equilibrium "
        "with gravity, against the rod's tension: the rods reference with mass (free holes, black; tied holes), "
        "the VP with the paper's and the coupled contact (one subsegment per spacing and the finest), the beam "
        "model at 0 N. Filled markers the lower mode of each pair, hollow the upper; unstable linearisations "
        "(complex or negative eigenvalues) are failed markers at their real parts, not frequencies.",
    ),
    (
        r"dynamics_frequency_errors",
        "Frequency error against the rods reference, against tension",
        "Error of each VP variant (and of the tied-hole reference) against the rods reference with free holes, "
        "modes matched by shape (MAC of the disk translations), the worst mode of each pair, against the rod's "
        "tension; the dashed line is the verdict's threshold on the first two modes. Unstable linearisations "
        "are failed markers.",
    ),
    (
        r"dynamics_steps",
        "Step responses: disk 8 x against time",
        "The paper's actuated runs (Sec. 6.3): a rod stepped to 10 N at t = 0 from the zero-tension equilibrium "
        "under gravity; the tip (disk 8) x displacement of the rods reference (black, frictionless) and of each "
        "VP variant, frictionless and with friction (no reference: the rods transient is frictionless).",
    ),
    (
        r"dynamics_pareto",
        "Dynamic Pareto: runtime per simulated second against error",
        "Wall time per simulated second of each frictionless step run against its dominant-frequency error and "
        "its step-response error (RMS of the disk-8 x difference over the first period, % of the step) against "
        "the rods reference, whose own runtime is the dotted line (its error is 0 by definition). Each run timed "
        "once after a short warm-up run of the same model (compilation excluded), one run at a time in one process.",
    ),
    (
        r"stability_straight_starts",
        "Straight starts: Newton iterations from k -> 0",
        "Newton iterations of the VP static solve started from (nearly) straight configurations (initial "
        "curvature -> 0), per case and solve path.",
    ),
    (
        r"stability_tension",
        "Tension sweep to failure",
        "VP static tip position against rod tension, one rod at a time, up to and beyond the tension where the "
        "solve fails (the Euler load of a core span marked); failed solves are marked, not drawn as data.",
    ),
    (
        r"stability_friction_mu",
        "Friction fixed-point contraction",
        "Median error ratio per iteration of the friction fixed point against the friction coefficient; a "
        "ratio at or above 1 means the iteration does not contract.",
    ),
    (
        r"stability_regularization",
        "Contact least squares: effect of the regularisation weight",
        "Change of the VP tip position against the contact regularisation weight, relative to a reference "
        "weight, per tension and gravity; failed solves are marked, not drawn as data.",
    ),
    (
        r"discrepancy_waterfall",
        "Discrepancy budget: 7.81 Hz (VP) to 9.76 Hz (COMSOL)",
        "The gap between the paper's VP and FEA first frequencies, explained one modelling assumption at a "
        "time; the remainder is what no listed assumption explains.",
    ),
    (
        r"discrepancy_inverse_budget",
        "Inverse budget: which modelling choices put f1 in the published bin",
        "f1 (eigenvalue, gravity plane) of each enumerated way COMSOL's model may have differed from ours, "
        "alone and in pairs, on the solid (converged mesh unless the choice is a mesh) and the beam; the "
        "shaded band is the published 9.76 Hz's bin (25 bins of 1/2.56 s), filled markers land in it, rings "
        "mark the variants that also reproduce the static 0.2958 %.",
    ),
    (
        r"discrepancy_fft_spectra",
        "The paper's Fig. 14 rebuilt: FFT of disks 1 and 8",
        "Amplitude spectra of the x displacement of disk 1 and disk 8 over the 2.56 s release under gravity "
        "(1 ms sampling): the VP as the paper built it and the FE references released the same way "
        "(the paper's FEA procedure), with the published 7.81 and 9.76 Hz marked.",
    ),
    (
        r"shapes_zero_actuation",
        "Zero actuation: VP against the FE references",
        "Disk centres under gravity alone (no rod tension): VP static shape against the beam FE and, where "
        "computed, the solid FE and the VP dynamic steady state (Fig. 13 of the paper).",
    ),
    (
        r"shapes_cases",
        "VP static shapes of the paper's cases",
        "VP static disk centres of the paper's tension cases (Figs. 11-12, 16-19 of the paper).",
    ),
    (
        r"shapes_static_vs_dynamic_(?P<case>.+)",
        "Static against dynamic steady state, {case}",
        "VP static shape against the steady state of the VP dynamic simulation for case {case} (Figs. 11-12).",
    ),
    (
        r"curvatures_(?P<case>.+)",
        "Curvature histories, {case}",
        "beta curvature of each subsegment against time in the VP dynamic simulation of case {case} "
        "(Figs. 8-10 of the paper).",
    ),
    (
        r"render_static_cases",
        "Render of the VP static shapes",
        "Off-screen renders of the VP static shapes: zero actuation and the paper's tension cases.",
    ),
    (
        r"render_rod11-30N",
        "Render of the VP static shape, rod 1-1 at 30 N",
        "Off-screen render of the VP static shape (core, disks, rods) with rod 1-1 pulled at 30 N.",
    ),
    (
        r"render_first_modes",
        "First bending mode of each model",
        "Off-screen render of the first bending mode shape of each model (VP lumpings, beam FE, solid FE), "
        "labelled with its frequency.",
    ),
    (
        r"render_solid_deformed",
        "Solid FE deformed under gravity",
        "Off-screen render of the solid FE mesh deformed under gravity (displacement magnified; coloured by "
        "the displacement magnitude).",
    ),
]


def _png_title(path: Path) -> str:
    """The ``Title`` text chunk of a PNG (matplotlib's ``savefig(metadata=...)``), or ""."""
    try:
        from PIL import Image

        with Image.open(path) as im:
            return str(getattr(im, "text", {}).get("Title", "") or "")
    except Exception:  # no PIL or not a PNG: the file name is the title
        return ""


def anchor(stem: str) -> str:
    """An HTML id for a figure or table stem: ``fig-`` + the stem with only [A-Za-z0-9_-]."""
    return re.sub(r"[^A-Za-z0-9_-]+", "-", stem)


def figure_info(path: str | Path) -> dict:
    """``{"file", "name", "title", "caption", "id"}`` of the figure file ``path``."""
    p = Path(path)
    stem = p.stem
    for pattern, title, caption in CAPTIONS:
        m = re.fullmatch(pattern, stem)
        if m:
            g = m.groupdict()
            return {
                "file": str(p),
                "name": p.name,
                "title": title.format(**g),
                "caption": caption.format(**g),
                "id": "fig-" + anchor(stem),
            }
    return {
        "file": str(p),
        "name": p.name,
        "title": _png_title(p) or stem.replace("_", " "),
        "caption": "",
        "id": "fig-" + anchor(stem),
    }
