"""The FE release transient (Sec. 6.5's FEA procedure): closed forms, integrator order, FFT peak.

:mod:`fea_reference.release` on small systems with exact answers (step responses by the matrix
exponential of the state-space system, an independent route), the generalised-alpha order and
energy conservation, then on the prototype's beam model (cheap) and a coarse solid mesh (of the
prototype with two disks per segment; the full prototype is the slow case): the FFT peak bin is
the bin of the model's own eigenvalue, the refined frequency the eigenvalue.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.linalg import expm

from fea_reference.release import ReleaseOptions, beam_release, release_response
from vp_model.results import InputError

#: A 9.2 Hz oscillator (the prototype's f1) of unit mass.
W1 = 2 * math.pi * 9.2


def _exact_step(K, M, C, f, t):
    """Step response from rest of M x'' + C x' + K x = f via expm of the first-order system."""
    K, M, C = (np.atleast_2d(np.asarray(a, float)) for a in (K, M, C))
    n = K.shape[0]
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
    xs = np.linalg.solve(K, f)
    y0 = np.concatenate([-xs, np.zeros(n)])  # deviation from the static state
    E = expm(A * (t[1] - t[0]))
    out = np.empty((t.size, n))
    y = y0
    for i in range(t.size):
        out[i] = xs + y[:n]
        y = E @ y
    return out


def _two_dof():
    k, m1, m2 = 4.0e3, 0.3, 0.1
    K = np.array([[2 * k, -k], [-k, k]])
    M = np.diag([m1, m2])
    f = np.array([0.0, -0.981])
    return K, M, f


# --- (1) closed forms ------------------------------------------------------------------------


def test_one_dof_step_response_is_exact():
    k, m, F = W1**2 * 0.2, 0.2, -1.962
    o = ReleaseOptions(n_modes=1)
    t, x, modes = release_response(sp.csc_matrix([[k]]), sp.csc_matrix([[m]]), [F], [0], o)
    xs = F / k
    assert t.size == 2561 and t[-1] == pytest.approx(2.56, abs=1e-12)
    np.testing.assert_allclose(x[:, 0], xs * (1 - np.cos(math.sqrt(k / m) * t)), rtol=0, atol=1e-13 * abs(xs))
    assert modes.frequencies_hz[0] == pytest.approx(math.sqrt(k / m) / (2 * math.pi), rel=1e-14)


def test_two_dof_step_response_matches_matrix_exponential():
    K, M, f = _two_dof()
    o = ReleaseOptions(record_s=0.5, n_modes=2)
    t, x, modes = release_response(sp.csc_matrix(K), sp.csc_matrix(M), f, [0, 1], o)
    ref = _exact_step(K, M, np.zeros((2, 2)), f, t)
    scale = np.abs(np.linalg.solve(K, f)).max()
    np.testing.assert_allclose(x, ref, rtol=0, atol=1e-11 * scale)
    np.testing.assert_allclose(x[0], 0.0, atol=1e-15 * scale)  # released from rest at u = 0


def test_static_correction_keeps_the_exact_static_centre():
    """With one of two modes kept, the motion still oscillates about K^-1 f; the mode left out
    sits at its static share, so u(0) = phi_2 q_static,2 (the mode-acceleration method)."""
    K, M, f = _two_dof()
    xs = np.linalg.solve(K, f)
    _, x, modes = release_response(sp.csc_matrix(K), sp.csc_matrix(M), f, [0, 1], ReleaseOptions(n_modes=1))
    np.testing.assert_allclose(modes.static_at_samples, xs, rtol=1e-13)
    lam, phi = np.linalg.eigh(np.linalg.solve(np.sqrt(M), np.linalg.solve(np.sqrt(M), K).T))
    phi2 = np.linalg.solve(np.sqrt(M), phi[:, 1])
    np.testing.assert_allclose(x[0], phi2 * (phi2 @ f) / lam[1], rtol=1e-10)


def _chain(n=400, stiff_every=7):
    """A clamped spring-mass chain (n dofs) with every stiff_every-th spring 1e6 times stiffer:
    K with entries of very different size (like steel rods on ABS disks), M consistent (tridiagonal)."""
    k = np.where(np.arange(n + 1) % stiff_every == 0, 1e10, 1e4)
    main = k[:-1] + k[1:]
    K = sp.diags([-k[1:-1], main, -k[1:-1]], [-1, 0, 1], format="csc")
    h = 1e-3
    M = sp.diags([np.full(n - 1, h / 6), np.full(n, 2 * h / 3), np.full(n - 1, h / 6)], [-1, 0, 1], format="csc")
    f = -9.81 * (M @ np.ones(n))
    return K, M, f


def _thomas(K, f) -> np.ndarray:
    """K^-1 f for the tridiagonal M-matrix K by elimination in extended precision (np.longdouble)."""
    a, b, c = (np.array(K.diagonal(j), dtype=np.longdouble) for j in (-1, 0, 1))
    d = np.array(f, dtype=np.longdouble)
    for i in range(1, b.size):
        w = a[i - 1] / b[i - 1]
        b[i] -= w * c[i - 1]
        d[i] -= w * d[i - 1]
    x = np.zeros(b.size, dtype=np.longdouble)
    x[-1] = d[-1] / b[-1]
    for i in range(b.size - 2, -1, -1):
        x[i] = (d[i] - c[i] * x[i + 1]) / b[i]
    return x


def _err(u, ref) -> float:
    return float(np.max(np.abs(np.asarray(u, dtype=np.longdouble) - ref)) / np.max(np.abs(ref)))


@pytest.mark.parametrize("sigma", [-0.39, -3.0])
def test_static_solve_on_the_shifted_factor_is_as_accurate_as_a_direct_solve(sigma):
    """The release's static solve reuses the shift-invert factor of A = K - sigma M (the fixed
    point u = A^-1 (f - (K - A) u)): as close to K^-1 f as a factorisation of K, in the steps
    that the contraction |sigma| / (lambda_1 - sigma) predicts."""
    from fea_reference import release_response as rr

    K, M, f = _chain()
    lam, _, info, factored = rr._modes(K, M, 6, sigma)
    assert factored is not None and info["sigma_rad2_s2"] == sigma
    rate = abs(sigma) / (lam[0] - sigma)
    u, how = rr._static(K, f, sigma, factored)
    assert "K - sigma M" in how
    steps = int(how.split(",")[1].split()[0])
    assert steps <= math.ceil(math.log(1e-13) / math.log(rate)) + 1
    ref = _thomas(K, f)
    direct = max(_err(rr._factor(K)[0](f), ref), _err(sp.linalg.spsolve(K, f), ref))
    # the stiff springs make K ill-conditioned: every double-precision solve is off by ~1e-8
    assert 1e-10 < direct < 1e-6
    assert _err(u, ref) <= 2 * direct


def test_static_solve_factorises_K_when_the_shift_contracts_slowly():
    from fea_reference import release_response as rr

    K, M, f = _chain()
    sigma = -1e-6 * np.abs(K.diagonal()).mean() / np.abs(M.diagonal()).mean()  # the scaled shift
    lam, _, _, factored = rr._modes(K, M, 6, sigma)
    assert abs(sigma) / (lam[0] - sigma) > rr.REFINE_RATE
    u, how = rr._static(K, f, sigma, factored)
    assert "K - sigma M" not in how
    assert _err(u, _thomas(K, f)) < 1e-6


# --- (2) generalised-alpha ---------------------------------------------------------------------


def _oscillator(dt, rho_inf=0.75, record_s=0.512, zeta=0.0):
    o = ReleaseOptions(
        record_s=record_s, dt_s=dt, n_modes=1, method="generalized-alpha", rho_inf=rho_inf,
        rayleigh_alpha_per_s=2 * zeta * W1,
    )  # fmt: skip
    return release_response(sp.csc_matrix([[W1**2]]), sp.csc_matrix([[1.0]]), [1.0], [0], o)


def test_generalized_alpha_converges_at_second_order():
    steps = np.array([4e-3, 2e-3, 1e-3])
    errors = []
    for dt in steps:
        t, x, _ = _oscillator(float(dt))
        every = int(round(steps[0] / dt))
        exact = (1 - np.cos(W1 * t)) / W1**2
        errors.append(np.max(np.abs(x[::every, 0] - exact[::every])))
    order = np.polyfit(np.log(steps), np.log(errors), 1)[0]
    assert 1.8 <= order <= 2.2, (order, errors)


def test_generalized_alpha_reports_its_own_period_error():
    """The record's refined frequency is the recursion's discrete frequency (not the eigenvalue)."""
    from vp_model.dynamics.spectrum import fft_peak

    t, x, modes = _oscillator(1e-3, record_s=2.56)
    f_discrete = modes.info["discrete_frequency_hz"][0]
    assert f_discrete < W1 / (2 * math.pi) * (1 - 1e-4)  # a period elongation, 3e-4 at 1 ms
    assert fft_peak(t, x[:, 0]).refined_hz == pytest.approx(f_discrete, rel=2e-6)


def test_rho_inf_one_conserves_the_amplitude_and_smaller_dissipates():
    def energy(modes):
        q, v = modes.modal_t[:, 0] - modes.static_modal[0], modes.modal_rate[:, 0]
        return v**2 + W1**2 * q**2

    _, _, m1 = _oscillator(2e-3, rho_inf=1.0, record_s=2.56)
    e = energy(m1)
    assert np.max(np.abs(e / e[0] - 1)) < 1e-11
    _, _, m2 = _oscillator(2e-2, rho_inf=0.5, record_s=2.56)  # w h = 1.2: visibly dissipative
    e = energy(m2)
    assert e[-1] < 0.5 * e[0]


# --- (3) the beam model of the prototype ---------------------------------------------------------


@pytest.fixture(scope="module")
def prototype():
    from vp_model.design import prototype

    return prototype()


@pytest.fixture(scope="module")
def beam_run(prototype):
    return beam_release(prototype)


def test_beam_release_centres_on_the_static_sag(prototype, beam_run):
    from fea_reference.beam import solve_static

    sag = solve_static(prototype).details["tip_deflection_m"][0]
    assert beam_run.static_disk_displacements_m[-1, 0] == pytest.approx(sag, rel=1e-6)
    # the finite record's mean sits within the leakage of the cosine, |x_s| / (omega_1 T)
    mean = np.mean(beam_run.disk_displacements_m[:-1, -1, 0])
    assert abs(mean - sag) <= abs(sag) / (2 * math.pi * beam_run.f1_x_hz * 2.56)
    # damped out (alpha = omega_1: every mode decays as e^{-alpha t / 2}), the record ends at the sag
    damped = beam_release(prototype, release=ReleaseOptions(rayleigh_alpha_per_s=2 * math.pi * beam_run.f1_x_hz))
    assert damped.disk_displacements_m[-1, -1, 0] == pytest.approx(sag, rel=1e-6)


def test_beam_fft_peak_is_the_bin_of_its_eigenvalue(prototype, beam_run):
    from fea_reference.beam import solve_modes

    f1 = solve_modes(prototype, None, 2).frequencies_hz[0]
    assert beam_run.f1_x_hz == pytest.approx(f1, rel=1e-8)
    tip = beam_run.peak(8)
    assert tip.bin_hz == pytest.approx(1 / 2.56) and tip.n_samples == 2560
    assert tip.bin_index == int(round(f1 * 2.56))
    assert tip.refined_hz == pytest.approx(f1, rel=5e-3)
    assert beam_run.peak(1).bin_index == tip.bin_index
    assert beam_run.peak(-1) is tip
    rows = beam_run.to_rows()
    assert [r["disk"] for r in rows] == list(range(1, 9))
    assert all(abs(r["refined_minus_eigen_pct"]) < 0.5 for r in rows)
    s = beam_run.summary()
    assert s["eigen_f1_bin_index"] == tip.bin_index and s["samples"] == 2561


# --- (4) Rayleigh damping ---------------------------------------------------------------------------


@pytest.mark.parametrize("zeta", [0.3, 1.0, 2.5])
def test_damped_oscillator_matches_matrix_exponential(zeta):
    """Under-, critically and over-damped closed forms (alpha and beta both active)."""
    alpha, beta = zeta * W1, zeta / W1  # zeta = alpha / (2 w) + beta w / 2
    o = ReleaseOptions(record_s=0.5, n_modes=1, rayleigh_alpha_per_s=alpha, rayleigh_beta_s=beta)
    t, x, modes = release_response(sp.csc_matrix([[W1**2]]), sp.csc_matrix([[1.0]]), [1.0], [0], o)
    assert modes.damping_ratios[0] == pytest.approx(zeta, rel=1e-12)
    ref = _exact_step([[W1**2]], [[1.0]], [[alpha + beta * W1**2]], np.array([1.0]), t)
    np.testing.assert_allclose(x, ref, rtol=0, atol=1e-11 / W1**2)


def test_beam_rayleigh_damping_shifts_and_decays_as_predicted(prototype, beam_run):
    zeta = 0.05
    w1 = 2 * math.pi * beam_run.f1_x_hz
    run = beam_release(prototype, release=ReleaseOptions(rayleigh_alpha_per_s=2 * zeta * w1))
    ratio = run.peak(8).refined_hz / beam_run.peak(8).refined_hz
    # predicted shift sqrt(1 - zeta^2) - 1 = -1.25e-3, checked to 1e-4
    assert ratio == pytest.approx(math.sqrt(1 - zeta**2), abs=1e-4)
    x = run.disk_displacements_m[:, -1, 0] - run.static_disk_displacements_m[-1, 0]
    k = np.flatnonzero((np.abs(x[1:-1]) >= np.abs(x[:-2])) & (np.abs(x[1:-1]) > np.abs(x[2:]))) + 1
    decay = -np.polyfit(run.t_s[k], np.log(np.abs(x[k])), 1)[0]
    assert decay == pytest.approx(zeta * w1, rel=1e-2)
    assert "Rayleigh" in run.damping and beam_run.damping == "undamped"


# --- (5) inputs -----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kw, name",
    [
        ({"record_s": 0.0}, "record_s"),
        ({"record_s": float("nan")}, "record_s"),
        ({"dt_s": -1e-3}, "dt_s"),
        ({"dt_s": 3e-3}, "dt_s"),  # 2.56 s is not a whole number of 3 ms steps
        ({"dt_s": 1.0}, "dt_s"),
        ({"n_modes": 0}, "n_modes"),
        ({"n_modes": 2.5}, "n_modes"),
        ({"method": "newmark"}, "method"),
        ({"rho_inf": 1.5}, "rho_inf"),
        ({"rayleigh_alpha_per_s": -1.0}, "rayleigh_alpha_per_s"),
        ({"rayleigh_beta_s": float("inf")}, "rayleigh_beta_s"),
    ],
)
def test_bad_options_name_the_field(kw, name):
    with pytest.raises(InputError, match=name) as err:
        ReleaseOptions(**kw)
    assert err.value.field == name


def test_bad_inputs_of_release_response():
    K, M = sp.csc_matrix(np.eye(2)), sp.csc_matrix(np.eye(2))
    with pytest.raises(InputError) as err:
        release_response(K, M, [1.0, 0.0], [0], ReleaseOptions(n_modes=3))
    assert err.value.field == "n_modes"
    with pytest.raises(InputError) as err:
        release_response(K, M, [1.0], [0])
    assert err.value.field == "f"
    with pytest.raises(InputError) as err:
        release_response(K, M, [1.0, 0.0], [2], ReleaseOptions(n_modes=1))
    assert err.value.field == "sample_dofs"


def test_beam_release_refuses_tensions(prototype):
    from vp_model.loadcase import LoadCase

    with pytest.raises(InputError) as err:
        beam_release(prototype, LoadCase(tensions_n={"1-1": 5.0}))
    assert err.value.field == "load"


# --- (6) a coarse solid mesh -------------------------------------------------------------------------


def _short_prototype(n_disks: int = 2):
    """Both segments of the prototype with ``n_disks`` each (same wires, disks, spacing)."""
    import dataclasses

    from vp_model.design import RobotDesign, prototype

    segs = tuple(dataclasses.replace(seg, n_disks=n_disks) for seg in prototype().segments)
    return RobotDesign(segments=segs, name=f"prototype, {n_disks} disks per segment")


def _full_prototype():
    from vp_model.design import prototype

    return prototype()


@pytest.mark.parametrize(
    "make_design",
    [
        pytest.param(_full_prototype, id="prototype", marks=pytest.mark.slow),
        pytest.param(_short_prototype, id="2+2 disks"),
    ],
)
def test_solid_fft_peak_is_the_bin_of_its_eigenvalue(make_design):
    """The full prototype (f1 9.40 Hz: 24.07 bins, refined -1.8e-3) is the slow case; the default run
    takes the 2 + 2 disk prototype (120 mm, f1 34.46 Hz: 88.23 bins, refined -1.3e-4), half the mesh."""
    from fea_reference.release import solid_release
    from fea_reference.solid import SolidOptions
    from meshes.params import MeshParams

    design = make_design()
    n = design.n_disks
    mesh = MeshParams(route="free", order=2, circumferential=4, element_length_m=6e-3, disk_size_m=8e-3)
    run = solid_release(design, options=SolidOptions(mesh=mesh))
    tip = run.peak(n)
    assert tip.bin_index == run.eigen_bin_index() == int(round(run.f1_x_hz * 2.56))
    assert tip.refined_hz == pytest.approx(run.f1_x_hz, rel=5e-3)
    assert run.peak(1).bin_index == tip.bin_index
    assert run.model == "solid" and run.disk_displacements_m.shape == (2561, n, 3)
