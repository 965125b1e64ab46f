"""Beam model against closed forms: bare cantilever, tip mass + rotary inertia, convergence order.

References are computed here from their formulas (Euler-Bernoulli frequency equations
solved with brentq, w L^4 / 8 E I), never pinned from a model run.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from fea_reference.beam import BeamOptions, build_beam_model, solve_modes, solve_static, wire_section
from fea_reference.beam_elements import assemble_line, bending_plane_matrices, circular_section, frame_element_matrices
from vp_model.design import ABS, STEEL_A228, Disk, RobotDesign, Segment, Wire, bare_wire, disk_rigid_bodies
from vp_model.loadcase import LoadCase

#: Accuracy demanded of a frequency against the closed form (relative): the Hermite elements'
#: discretisation and the section's Rayleigh rotary inertia (on by default), measured <= 1.4e-5.
REL_TOL_FREQUENCY = 5e-5
#: Accuracy demanded where the elements are exact (static tip under a uniform load, a tip mass on
#: a short wire): round-off only, measured <= 4e-12 relative.
REL_TOL_EXACT = 1e-9
#: How much a left-out term must move the answer for a test of it to mean something (relative).
REL_MEANINGFUL = 1e-2
#: Agreement of two assemblies of the same matrices (relative to the largest entry).  Round-off
#: only: scikit-fem's ElementGlobal (Hermite) builds its basis by inverting a per-element
#: Vandermonde matrix, so it loses a few digits on short elements; a formula error is O(1).
REL_TOL_SAME_MATRIX = 1e-9

L_WIRE = 0.24
#: beta_n L of the clamped-free Euler-Bernoulli beam (Blevins, Table 8-1), 5 digits: the tests
#: use the roots of 1 + cos x cosh x (``_cantilever_roots``), checked against these.
BETA_L_PRINTED = (1.8751, 4.6941, 7.8548)


def _ebl_frequency_hz(beta_l: float, wire: Wire, length: float) -> float:
    return beta_l**2 / (2 * math.pi * length**2) * math.sqrt(wire.bending_stiffness_n_m2 / wire.line_density_kg_m)


def _cantilever_roots(n: int) -> list[float]:
    f = lambda x: 1.0 + math.cos(x) * math.cosh(x)
    return [brentq(f, (k + 0.5) * math.pi - 1.0, (k + 0.5) * math.pi + 1.0, xtol=1e-14) for k in range(n)]


def test_bare_cantilever_first_three_bending_frequencies():
    design = bare_wire(length_m=L_WIRE)
    wire = design.segments[0].core
    res = solve_modes(design, n_modes=6)  # model defaults (Rayleigh rotary inertia on)
    # round wire: each bending frequency is a pair (x and y)
    assert res.labels == ("bending-x", "bending-y") * 3
    f = res.frequencies_hz
    roots = _cantilever_roots(3)
    assert roots == pytest.approx(BETA_L_PRINTED, abs=5e-5)  # the printed table, to its digits
    for n, beta_l in enumerate(roots):
        exact = _ebl_frequency_hz(beta_l, wire, L_WIRE)
        assert f[2 * n] == pytest.approx(exact, rel=REL_TOL_FREQUENCY)  # measured 2.6e-6, 1.4e-5, 5.6e-6
        assert f[2 * n + 1] == pytest.approx(f[2 * n], rel=1e-9)  # the x/y pair of a round wire
    assert res.dofs == 6 * 8 * BeamOptions().elements_per_spacing  # core nodes x 6, clamp removed


@pytest.mark.parametrize("beam", ["euler", "timoshenko"])
def test_bare_cantilever_tip_deflection_under_self_weight(beam):
    design = bare_wire(length_m=L_WIRE)
    wire = design.segments[0].core
    res = solve_static(design, LoadCase(), BeamOptions(beam=beam))
    w = wire.line_density_kg_m * 9.81
    exact = w * L_WIRE**4 / (8 * wire.bending_stiffness_n_m2)
    if beam == "timoshenko":  # plus the shear deflection w L^2 / (2 kappa G A): 1.4e-5 of the sag here
        exact += w * L_WIRE**2 / (2 * wire_section(wire).shear_stiffness_n)
    tip = res.tip_position_m
    assert -tip[0] == pytest.approx(exact, rel=REL_TOL_EXACT)  # measured 3.7e-12 (Euler)
    assert abs(tip[1]) < 1e-9 * exact
    assert tip[2] == pytest.approx(L_WIRE, abs=1e-12)
    assert res.converged and res.residual < 1e-8


def test_timoshenko_thick_cantilever_includes_shear_deflection():
    """A stubby wire (L/d = 2.4): tip sag = w L^4 / 8EI + w L^2 / (2 kappa G A)."""
    d = 0.1
    design = bare_wire(length_m=L_WIRE, diameter_m=d, stations=4)
    wire = design.segments[0].core
    sec = wire_section(wire)
    w = wire.line_density_kg_m * 9.81
    bending = w * L_WIRE**4 / (8 * sec.bending_stiffness_n_m2)
    shear = w * L_WIRE**2 / (2 * sec.shear_stiffness_n)
    assert shear > 0.05 * bending  # the check is meaningful
    tim = -solve_static(design, options=BeamOptions(beam="timoshenko")).tip_position_m[0]
    eb = -solve_static(design, options=BeamOptions(beam="euler")).tip_position_m[0]
    assert tim == pytest.approx(bending + shear, rel=REL_TOL_EXACT)  # measured 6e-15
    assert eb == pytest.approx(bending, rel=REL_TOL_EXACT)


#: A short wire with a disk of the prototype's size at its tip: the disk's rotary inertia
#: (j/m = (R^2/4 + t^2/12) / L^2) matters for a short span.
L_TIP = 0.06


def _tip_disk_design(n_bare: int = 7) -> RobotDesign:
    """A wire of length L_TIP with one disk (tip mass with rotary inertia) at its end."""
    w = Wire(diameter_m=1.04e-3, material=STEEL_A228)
    h = L_TIP / (n_bare + 1)
    disk = Disk(diameter_m=0.06, thickness_m=0.004, material=ABS)
    return RobotDesign(
        segments=(
            Segment(n_disks=n_bare, disk_spacing_m=h, core=w, rod=w, disk=None, n_rods=0),
            Segment(n_disks=1, disk_spacing_m=h, core=w, rod=w, disk=disk, n_rods=0),
        ),
        name="tip mass",
    )


def test_cantilever_with_tip_mass_and_rotary_inertia():
    design = _tip_disk_design()
    wire = design.segments[0].core
    mass, inertia = disk_rigid_bodies(design)
    rho_a_l = wire.line_density_kg_m * L_TIP
    m = mass[-1] / rho_a_l
    j = inertia[-1, 1] / (rho_a_l * L_TIP**2)  # I_yy for bending in the x-z plane
    assert m > 5 and j > 0.5  # both terms matter

    def freq_eq(l):
        c, s, ch, sh = math.cos(l), math.sin(l), math.cosh(l), math.sinh(l)
        return 1 + c * ch + m * l * (c * sh - s * ch) - j * l**3 * (c * sh + s * ch) + m * j * l**4 * (1 - c * ch)

    grid = np.linspace(1e-3, 3.0, 3001)
    vals = [freq_eq(x) for x in grid]
    k = next(i for i in range(len(grid) - 1) if vals[i] * vals[i + 1] < 0)
    beta_l = brentq(freq_eq, grid[k], grid[k + 1], xtol=1e-14)
    exact = _ebl_frequency_hz(beta_l, wire, L_TIP)
    res = solve_modes(design, n_modes=2, options=BeamOptions(section_rotary_inertia=False))
    # a short wire under a heavy disk: the discretisation error is tiny (measured 1.1e-12)
    assert res.frequencies_hz[0] == pytest.approx(exact, rel=REL_TOL_EXACT)
    # without the rotary inertia the answer is measurably different: the test sees J
    j0 = lambda l: 1 + math.cos(l) * math.cosh(l) + m * l * (math.cos(l) * math.sinh(l) - math.sin(l) * math.cosh(l))
    f_no_j = _ebl_frequency_hz(brentq(j0, 0.3, 1.8), wire, L_TIP)
    assert abs(f_no_j - exact) > REL_MEANINGFUL * exact


def test_hermite_frequency_error_converges_with_order_four():
    design = bare_wire(length_m=L_WIRE, stations=1)
    wire = design.segments[0].core
    beta = _cantilever_roots(3)
    exact = np.array([_ebl_frequency_hz(b, wire, L_WIRE) for b in beta])
    ns = np.array([4, 8, 16])
    errs = []
    for n in ns:
        res = solve_modes(
            design, n_modes=6, options=BeamOptions(elements_per_spacing=int(n), section_rotary_inertia=False)
        )
        errs.append(np.abs(res.frequencies_hz[::2] - exact) / exact)
    errs = np.array(errs)  # (refinements, modes)
    for mode in range(3):
        slope = np.polyfit(np.log(1.0 / ns), np.log(errs[:, mode]), 1)[0]
        assert abs(slope - 4.0) < 0.25, f"mode {mode + 1}: order {slope:.2f}"  # measured 3.98, 3.92, 3.80


def test_lumped_mass_converges_with_order_two_to_closed_form():
    design = bare_wire(length_m=L_WIRE, stations=1)
    wire = design.segments[0].core
    exact = _ebl_frequency_hz(_cantilever_roots(1)[0], wire, L_WIRE)
    ns = np.array([8, 16, 32])
    errs = [
        abs(
            solve_modes(
                design, None, 2, BeamOptions(elements_per_spacing=int(n), mass="lumped", section_rotary_inertia=False)
            ).frequencies_hz[0]
            - exact
        )
        / exact
        for n in ns
    ]
    slope = np.polyfit(np.log(1.0 / ns), np.log(errs), 1)[0]
    assert abs(slope - 2.0) < 0.05  # measured 1.994 (errors 8.0e-3, 2.0e-3, 5.1e-4)
    assert errs[-1] < 1e-3


def test_skfem_assembly_equals_native_hermite_matrices():
    """The scikit-fem Euler-Bernoulli path and the native frame element give the same K and M."""
    sec_a = circular_section(2.1e11, 8.0e10, 7850.0, 1.04e-3)
    sec_b = sec_a + circular_section(2.1e11, 8.0e10, 7850.0, 1.04e-3)
    z = np.array([0.0, 0.004, 0.011, 0.03, 0.031])
    secs = [sec_a, sec_b, sec_a, sec_b]
    Ks, Ms = assemble_line(z, secs, backend="skfem")
    Kn, Mn = assemble_line(z, secs, backend="native")
    assert abs(Ks - Kn).max() <= REL_TOL_SAME_MATRIX * abs(Kn).max()
    assert abs(Ms - Mn).max() <= REL_TOL_SAME_MATRIX * abs(Mn).max()
    # and the native element is the textbook one: K_11 = 12 EI / L^3, M_11 = 156 rho A L / 420
    L = 0.011
    K, M = frame_element_matrices(L, sec_a, rotary_inertia=False)
    assert K[0, 0] == pytest.approx(12 * sec_a.bending_stiffness_n_m2 / L**3, rel=1e-13)
    assert K[1, 5 + 6] == pytest.approx(0.0, abs=1e-20)
    assert M[0, 0] == pytest.approx(156 * sec_a.line_density_kg_m * L / 420, rel=1e-13)
    assert K[2, 2] == pytest.approx(sec_a.axial_stiffness_n / L, rel=1e-13)
    assert K[5, 5] == pytest.approx(sec_a.torsional_stiffness_n_m2 / L, rel=1e-13)


def test_timoshenko_element_stiffness_is_the_closed_form():
    sec = circular_section(2.1e11, 8.0e10, 7850.0, 1.04e-3)
    L = 2e-3
    EI = sec.bending_stiffness_n_m2
    phi = 12 * EI / (sec.shear_stiffness_n * L**2)
    K, _ = bending_plane_matrices(L, sec, "timoshenko")
    ref = (
        EI
        / ((1 + phi) * L**3)
        * np.array(
            [
                [12, 6 * L, -12, 6 * L],
                [6 * L, (4 + phi) * L**2, -6 * L, (2 - phi) * L**2],
                [-12, -6 * L, 12, -6 * L],
                [6 * L, (2 - phi) * L**2, -6 * L, (4 + phi) * L**2],
            ]
        )
    )
    assert phi > 0.05
    assert np.abs(K - ref).max() <= 1e-12 * np.abs(ref).max()


def test_shear_is_negligible_for_the_wire():
    """Timoshenko lowers f1 of a 1.04 mm wire by a tiny amount: Rayleigh's first-order estimate
    with the Euler-Bernoulli mode, df/f = (1/2) int V^2 / (kappa G A) / int M^2 / (E I) = 8.0e-6
    (measured 7.993e-6: 9e-4 apart, the second-order shear terms and the discretisation)."""
    design = bare_wire(length_m=L_WIRE)
    eb = solve_modes(design, None, 2, BeamOptions(beam="euler")).frequencies_hz[0]
    ti = solve_modes(design, None, 2, BeamOptions(beam="timoshenko")).frequencies_hz[0]
    sec = wire_section(design.segments[0].core)
    b = _cantilever_roots(1)[0] / L_WIRE
    x = np.linspace(0.0, L_WIRE, 20001) * b
    s = (math.cosh(b * L_WIRE) + math.cos(b * L_WIRE)) / (math.sinh(b * L_WIRE) + math.sin(b * L_WIRE))
    curvature = np.cosh(x) + np.cos(x) - s * (np.sinh(x) + np.sin(x))  # the mode's 2nd derivative / b^2
    shear = np.sinh(x) - np.sin(x) - s * (np.cosh(x) + np.cos(x))  # its 3rd derivative / b^3
    rayleigh = 0.5 * b**2 * sec.bending_stiffness_n_m2 / sec.shear_stiffness_n
    rayleigh *= np.trapezoid(shear**2, x) / np.trapezoid(curvature**2, x)
    assert (eb - ti) / eb == pytest.approx(rayleigh, rel=5e-3)


def test_model_counts_every_mass_once():
    design = bare_wire(length_m=L_WIRE)
    wire = design.segments[0].core
    model = build_beam_model(design)
    assert model.total_mass_kg == pytest.approx(wire.line_density_kg_m * L_WIRE, rel=1e-12)
