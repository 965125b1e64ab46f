"""Issue 24, hidden instability: the VP's modes say when the linearisation is unstable.

Every finite eigenvalue omega^2 of K phi = omega^2 M phi is classified by the rods reference's rule
(complex: flutter, negative: divergence; with friction a damped eigenvalue with Re s > 0); those
modes' frequencies are NaN, never the real part; ``vpfea modes`` exits 1 and says UNSTABLE with
the growth rate; ``--n-modes`` beyond what the model has is refused before the solve.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from vp_model import Friction, LoadCase, Lumping, VPOptions, prototype
from vp_model.dynamics import modes as vpm
from vp_model.dynamics.modes import EIG_TOL, classify_spectrum, linearise, solve_modes
from vp_model.results import InputError

from validation.cli import main

DESIGN = prototype()
#: The torsion-free model (two curvatures per subsegment), whose numbers these tests pin (issue 24);
#: with the twist (the default for spatial modes) see tests/test_torsion_dynamics.py.
#: and the paper's lumping (Table 1 masses, the wire one spacing per disk: the default when they were measured)
NO_TWIST = {"torsion": False, "lumping": Lumping.paper()}
ROD21_10N = LoadCase({"2-1": 10.0})  # the paper's gravity (9.81 m/s^2 along -x0)
ALL_PUSHED = LoadCase({r: -20.0 for r in ("1-1", "1-2", "1-3", "2-1", "2-2", "2-3")})


def _state_growth(lin) -> float:
    """max Re s of the undamped state matrix [[0, I], [-M^-1 K, 0]] (1/s): the growth the modes must report."""
    n = lin.M.shape[0]
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(lin.M, lin.K), np.zeros((n, n))]])
    return float(np.max(np.linalg.eigvals(A).real))


# --- the rule -------------------------------------------------------------------------------


def test_classification_rule_on_a_synthetic_spectrum():
    lam = np.array([-50.0, 3000.0, 5e5 - 2e5j, 5e5 + 2e5j, 9e5 + 1e-3j, 2e6])
    out = classify_spectrum(lam, n_modes=4)
    assert [u["mode"] for u in out] == [1, 3, 4]  # 1e-3 of 9e5 (1e-9 relative) is round-off
    assert out[0]["kind"] == vpm.DIVERGENCE and out[0]["growth_rate_per_s"] == pytest.approx(np.sqrt(50.0))
    assert {out[1]["kind"], out[2]["kind"]} == {vpm.FLUTTER}
    grow = abs(np.sqrt(5e5 + 2e5j).imag)  # s = +-i sqrt(omega^2): Re s = -+Im sqrt(omega^2)
    assert out[1]["growth_rate_per_s"] == pytest.approx(grow) and grow == pytest.approx(138.77, abs=0.01)
    assert out[2]["eigenvalue_rad2_s2"] == [5e5, 2e5]
    # the tolerance is EIG_TOL of the largest |omega^2| in the window of the lowest max(k, n_modes)
    s = 3000.0
    assert classify_spectrum([-0.5 * EIG_TOL * s, s], 2) == []
    assert [u["mode"] for u in classify_spectrum([-2 * EIG_TOL * s, s], 2)] == [1]
    assert [u["mode"] for u in classify_spectrum([s, s * (1 + 3 * EIG_TOL * 1j)], 2)] == [2]
    assert classify_spectrum([], 3) == []


def test_negative_damping_is_found_on_a_synthetic_linearisation():
    """M = I, K = diag(1, 4) (stable), C = diag(-0.1, 0.1): mode 1 grows at 0.05 1/s."""
    lin = vpm.Linearisation(
        q_eq=np.zeros((1, 2)),
        M=np.eye(2),
        C=np.diag([-0.1, 0.1]),
        K=np.diag([1.0, 4.0]),
        planar=False,
        V_disks=np.zeros((1, 3, 2)),
        asymmetry=0.0,
    )
    lam = vpm._spectrum(lin)[0]
    assert classify_spectrum(lam, 2) == []
    (u,) = vpm._negative_damping(vpm._damped(lin), lam, [])
    assert u["mode"] == 1 and u["kind"] == vpm.NEGATIVE_DAMPING
    assert u["growth_rate_per_s"] == pytest.approx(0.05) and u["frequency_hz"] == pytest.approx(
        np.sqrt(1 - 0.05**2) / (2 * np.pi)
    )


def test_massless_direction_with_negative_stiffness_is_a_divergence_not_a_crash():
    """M singular (a massless direction) and K symmetric indefinite: eigh(M, K) cannot run (K not
    positive definite, the old path raised LinAlgError); the general pencil finds omega^2 = -1."""
    lin = vpm.Linearisation(
        q_eq=np.zeros((1, 2)),
        M=np.diag([1.0, 0.0]),
        C=np.zeros((2, 2)),
        K=np.diag([-1.0, 2.0]),
        planar=False,
        V_disks=np.zeros((1, 3, 2)),
        asymmetry=0.0,
    )
    lam, vec, solver, mass_pd = vpm._spectrum(lin)
    assert not mass_pd and "1 infinite-frequency" in solver and lam.size == 1
    (u,) = classify_spectrum(lam, 1)
    assert u["kind"] == vpm.DIVERGENCE and u["growth_rate_per_s"] == pytest.approx(1.0)


# --- the paper's contact about rod 2-1 (the example) ----------------------------------


@pytest.mark.parametrize("backend", ["numpy", "auto"])
def test_paper_contact_rod21_10N_is_flutter_never_a_frequency(backend):
    r = solve_modes(DESIGN, ROD21_10N, 6, VPOptions(contact="paper", backend=backend, **NO_TWIST))
    assert r.stable is False and r.details["stable"] is False
    flutter = [u for u in r.unstable_modes if u["kind"] == vpm.FLUTTER]
    assert [u["mode"] for u in flutter][:2] == [6, 7]  # a complex pair: modes 6 and 7
    first = flutter[0]
    re, im = first["eigenvalue_rad2_s2"]
    assert re == pytest.approx(8.793e5, rel=1e-3) and abs(im) == pytest.approx(1.5953e6, rel=1e-3)
    assert first["growth_rate_per_s"] == pytest.approx(686.4, rel=1e-3) and first["growth_rate_per_s"] > 100
    f = r.frequencies_hz
    assert np.isnan(f[5]) and np.all(np.isfinite(f[:5])) and np.all(f[:5] > 5)
    # not the real part's 149.2 Hz the old code printed
    assert not np.any(np.isclose(f[np.isfinite(f)], np.sqrt(re) / (2 * np.pi), rtol=1e-3))
    assert np.isnan(r.details["omega2_rad2_s2"][5])
    # the fastest growth reported is the state matrix's (every finite eigenvalue is checked)
    lin = linearise(DESIGN, ROD21_10N, planar=False, backend=backend, lumping=Lumping.paper())
    assert max(u["growth_rate_per_s"] for u in r.unstable_modes) == pytest.approx(_state_growth(lin), rel=1e-6)
    assert any("UNSTABLE" in w and "beyond the 6 asked" in w for w in r.warnings)


@pytest.mark.parametrize("tension, growth", [(5.0, 420.5), (30.0, 730.6)])
def test_paper_contact_rod21_is_unstable_from_5_to_30N(tension, growth):
    r = solve_modes(DESIGN, LoadCase({"2-1": tension}), 4, VPOptions(contact="paper", **NO_TWIST))
    assert r.stable is False
    assert max(u["growth_rate_per_s"] for u in r.unstable_modes) == pytest.approx(growth, rel=1e-3)


def test_coupled_contact_there_is_stable():
    r = solve_modes(DESIGN, ROD21_10N, 6, VPOptions(contact="coupled", **NO_TWIST))
    assert r.stable is True and r.unstable_modes == () and r.details["unstable_modes"] == []
    w2 = np.array(r.details["eigenvalues_rad2_s2"])
    assert w2.shape == (16, 2) and np.all(w2[:, 1] == 0) and np.all(w2[:, 0] > 0)
    assert r.frequencies_hz[0] == pytest.approx(8.851, abs=2e-3) and np.all(np.isfinite(r.frequencies_hz))


@pytest.mark.parametrize("contact", ["paper", "coupled"])
def test_straight_pose_is_stable(contact):
    r = solve_modes(DESIGN, LoadCase(gravity_m_s2=0.0), 4, VPOptions(contact=contact))
    assert r.stable is True and r.unstable_modes == () and not r.warnings
    assert r.frequencies_hz[0] == pytest.approx(r.frequencies_hz[1], rel=1e-9) and r.frequencies_hz[0] > 8


def test_planar_paper_contact_rod11_is_stable_and_massless_frames_find_the_flutter():
    """The planar path (rod 1-1 in the bending plane, K asymmetric) has no complex pair; with
    massless frames (4 subsegments, wire='paper': M_wgt singular) the flutter of rod 2-1 is found."""
    p = solve_modes(
        DESIGN, LoadCase({"1-1": 10.0}), 4, VPOptions(contact="paper", planar=True, lumping=Lumping.paper())
    )
    assert p.stable is True and p.details["stiffness_asymmetry"] > 0.1 and "eig " in p.details["method"]
    m = solve_modes(DESIGN, ROD21_10N, 6, VPOptions(contact="paper", subsegments=4, **NO_TWIST))
    assert "massless" in m.details["method"] and m.stable is False
    assert [u["mode"] for u in m.unstable_modes][:2] == [5, 6] and np.all(np.isnan(m.frequencies_hz[4:6]))
    assert m.unstable_modes[0]["growth_rate_per_s"] == pytest.approx(51.08, rel=1e-3)


# --- other instances of the class ------------------------------------------------------------


def test_friction_feeds_a_mode_of_the_paper_contact():
    """Negative damping: with mu = 0.22 the paper contact's mode 2 (stable without damping) grows
    at about 0.49 1/s (K not symmetric, C not symmetric); the coupled contact damps every mode."""
    fr = Friction(mu=0.22)
    r = solve_modes(DESIGN, ROD21_10N, 6, VPOptions(contact="paper", friction=fr, **NO_TWIST))
    (u,) = [u for u in r.unstable_modes if u["mode"] == 2]
    assert u["kind"] == vpm.NEGATIVE_DAMPING and u["growth_rate_per_s"] == pytest.approx(0.4933, rel=1e-3)
    assert u["frequency_hz"] == pytest.approx(11.45, abs=0.01) and np.isnan(r.frequencies_hz[1])
    c = solve_modes(DESIGN, ROD21_10N, 6, VPOptions(contact="coupled", friction=fr, **NO_TWIST))
    assert c.stable is True and all(d["damping_ratio"] > 0 for d in c.details["damped_modes"])


def test_pushed_rods_torsional_divergence_with_the_twist_and_without_it():
    """All six rods at -20 N: the rods reference diverges in torsion (omega^2 about -1.8e4).  With
    the twist (the default) the VP's coupled contact finds it: mode 1, a torsion mode, omega^2
    -1.65e4 (measured, 8 % from the rods reference; -1.56e4 with Table 1's lumping).  The
    torsion-free VP has no twist unknowns: its coupled contact is stable in bending and warns; its
    paper contact has a complex pair."""
    from fea_reference.rods import solve_modes as rods_modes

    rods = rods_modes(DESIGN, ALL_PUSHED, 2)
    assert rods.stable is False and rods.unstable_modes[0]["kind"] == vpm.DIVERGENCE
    w2_rods = rods.unstable_modes[0]["eigenvalue_rad2_s2"][0]
    assert w2_rods == pytest.approx(-1.79e4, rel=0.02)
    t = solve_modes(DESIGN, ALL_PUSHED, 4, VPOptions(contact="coupled"))
    (u,) = t.unstable_modes
    assert t.stable is False and u["mode"] == 1 and u["kind"] == vpm.DIVERGENCE and t.labels[0] == "torsion"
    assert u["eigenvalue_rad2_s2"][0] == pytest.approx(w2_rods, rel=0.15)
    assert not any("no twist unknowns" in w for w in t.warnings)
    c = solve_modes(DESIGN, ALL_PUSHED, 4, VPOptions(contact="coupled", **NO_TWIST))
    assert c.stable is True and any("torsion" in w for w in c.warnings)
    p = solve_modes(DESIGN, ALL_PUSHED, 6, VPOptions(contact="paper", **NO_TWIST))
    assert p.stable is False and [u["kind"] for u in p.unstable_modes] == [vpm.FLUTTER] * 2


# --- n_modes: never answered with fewer ----------------------------------------------------------


def test_too_many_modes_are_refused_before_the_linearisation(monkeypatch):
    def never(*a, **k):
        raise AssertionError("linearised before the refusal")

    monkeypatch.setattr(vpm, "linearise", never)
    # spatial: 3 S unknowns with the twist (the default), 2 S without
    cases = (
        (VPOptions(), 24),
        (VPOptions(**NO_TWIST), 16),
        (VPOptions(planar=True), 8),
        (VPOptions(subsegments=2), 48),
    )
    for opts, top in cases:
        with pytest.raises(InputError, match=f"at most {top} modes") as exc:
            solve_modes(DESIGN, None, top + 1, opts)
        assert exc.value.field == "n_modes"
    for bad in (0, True, 2.0):
        with pytest.raises(InputError):
            solve_modes(DESIGN, None, bad)


def test_massless_frames_refuse_more_modes_than_they_have():
    """4 subsegments, wire='paper': 64 unknowns, at most 48 rows of M_wgt (refused before the solve),
    and the finite-frequency modes counted after it: never fewer modes than asked."""
    opts = VPOptions(contact="paper", subsegments=4, **NO_TWIST)
    assert vpm.max_modes(DESIGN, opts) == 48
    with pytest.raises(InputError, match="infinite-frequency") as exc:
        solve_modes(DESIGN, LoadCase(gravity_m_s2=0.0), 48, opts)
    assert exc.value.field == "n_modes"


# --- the command line ------------------------------------------------------------------------


def test_cli_says_unstable_with_growth_and_exit_1(capsys, tmp_path):
    toml = tmp_path / "no_twist.toml"
    toml.write_text('[vp]\ntorsion = false\nlumping = "paper"\n')  # the torsion-free model these numbers are of
    argv = ["modes", "--tension", "2-1=10", "--contact-model", "paper", "--n-modes", "6", "--options", str(toml)]
    assert main(argv + ["--json"]) == 1
    cap = capsys.readouterr()
    d = json.loads(cap.out)
    assert d["stable"] is False and d["unstable"] is True and d["stability_source"] == "model"
    u6 = next(u for u in d["unstable_modes"] if u["mode"] == 6)
    assert u6["kind"] == vpm.FLUTTER and u6["growth_rate_per_s"] == pytest.approx(686.4, rel=1e-3)
    assert d["frequencies_hz"][5] is None and d["nulls"]["values"]["/frequencies_hz[5]"] == "NaN"
    assert d["unstable_omega2_rad2_s2"] == []  # no divergence here: flutter only
    err = cap.err.strip().splitlines()
    assert len(err) == 1 and "UNSTABLE equilibrium" in err[0] and "flutter" in err[0] and "736.1 1/s" in err[0]
    assert main(argv) == 1
    out = capsys.readouterr().out
    line6 = next(ln for ln in out.splitlines() if ln.strip().startswith("mode 6:"))
    assert "UNSTABLE" in line6 and "growth 686.4 1/s" in line6 and "Hz" not in line6


def test_cli_stable_coupled_contact_exit_0(capsys):
    assert main(["modes", "--tension", "2-1=10", "--n-modes", "4", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["stable"] is True and d["unstable_modes"] == [] and d["unstable"] is False and "nulls" not in d


def test_cli_stability_for_a_model_that_does_not_check(capsys, monkeypatch):
    """A model with ``stable`` None (the beam): the one rule reads its frequencies; stable -> exit 0."""
    assert main(["modes", "--model", "beam", "--n-modes", "2", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["stable"] is True and d["unstable_modes"] == [] and d["stability_source"].startswith("frequencies")


@pytest.mark.parametrize(
    "argv, words",
    [
        (["--n-modes", "1000"], ("--n-modes", "n_modes = 1000", "at most 24")),  # 3 S: with the twist
        (["--n-modes", "9", "--planar", "yes"], ("--n-modes", "at most 8")),
        (["--n-modes", "1000", "--model", "beam"], ("--n-modes", "dofs - 1 = 383")),
        (["--n-modes", "1000", "--model", "rods", "--dyn-elements", "2"], ("--n-modes", "ask for at most")),
    ],
)
def test_cli_too_many_modes_exit_2_one_line(capsys, argv, words):
    with pytest.raises(SystemExit) as exc:
        main(["modes"] + argv)
    err = capsys.readouterr().err.strip()
    assert exc.value.code == 2 and len(err.splitlines()) == 1 and "Traceback" not in err
    assert all(w in err for w in words), err


def test_actuated_dynamics_study_reads_the_vps_own_flag():
    """The study's VP points take ``stable`` / ``unstable_modes`` from the model (no recomputation);
    its columns stay (n_unstable counts a complex pair once)."""
    from validation.studies.actuated_dynamics_points import modes_point

    base = {"model": "vp", "rod": "2-1", "tension_n": 10.0, "gravity": 9.81, "n_modes": 6, "subsegments": 1}
    p = modes_point({**base, "contact": "paper", "holes": "tied"}, DESIGN)
    # with the twist (the default; measured): five flutter pairs, all beyond the six modes asked
    assert p["stable"] is False and p["stability_source"] == "model" and p["n_complex"] == 10
    assert (
        p["n_unstable"] == 5 and p["n_negative"] == 0 and p["max_growth_rate_per_s"] == pytest.approx(659.8, rel=1e-3)
    )
    assert np.all(np.isfinite(p["frequencies_hz"])) and min(p["unstable_frequencies_hz"]) == pytest.approx(
        146.14, abs=0.01
    )
    c = modes_point({**base, "contact": "coupled", "holes": "free"}, DESIGN)
    assert c["stable"] is True and c["n_unstable"] == 0 and c["max_growth_rate_per_s"] == 0.0
