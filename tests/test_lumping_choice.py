"""The lumping presets (issue 22) and the consistent-lumping proxy of validation.studies.lumping_choice."""

from __future__ import annotations

import numpy as np
import pytest

from vp_model import LoadCase, Lumping, VPOptions, disk_rigid_bodies, prototype, solve_modes, solve_static
from vp_model.lumping import LUMPINGS, build_frames
from vp_model.results import InputError

from validation.studies.lumping_choice import TRIBUTARY, constraint_matrix, proxy_modes, proxy_static

ZERO = LoadCase(tensions_n={}, name="zero")


# --- presets ---------------------------------------------------------------------------------------


def test_default_is_tributary_with_geometry_masses():
    assert Lumping() == Lumping(mass="geometry", inertia="geometry", wire="tributary") == TRIBUTARY
    assert Lumping.named("tributary") == Lumping() and VPOptions().lumping == Lumping()
    assert Lumping().describe() == {"name": "tributary", "mass": "geometry", "inertia": "geometry", "wire": "tributary"}


def test_paper_preset_is_table1():
    p = Lumping.paper()
    assert (p.mass, p.inertia, p.wire) == ("table1", "geometry", "paper")
    assert Lumping.named("paper") == p and LUMPINGS["paper"] == p and p.name == "paper"
    assert Lumping(mass="table1", wire="tributary").name == "custom"
    assert Lumping("table1", "table1", "paper").label == "table1/table1/paper"
    with pytest.raises(InputError, match="tributary, paper"):
        Lumping.named("consistent")


def test_paper_preset_keeps_table1_masses_and_default_does_not():
    """Table 1's lumped disk masses (2.869 g / 2.269 g) only under the paper's preset."""
    d = prototype()
    paper = build_frames(d, 1, Lumping.paper())
    geo = build_frames(d, 1)
    assert paper.mass_kg[0] == pytest.approx(d.segments[0].published_disk_mass_kg, rel=1e-12)
    assert paper.mass_kg[-1] == pytest.approx(d.segments[1].published_disk_mass_kg, rel=1e-12)
    assert abs(geo.mass_kg[0] - paper.mass_kg[0]) > 1e-5  # kg: the geometry is not Table 1
    # tributary: every disk body and all the core and rods present, less the half of arc 1 the clamp holds
    body_m, _ = disk_rigid_bodies(d)
    wire = []
    for k, L0 in enumerate(d.disk_spacings_m):
        seg = d.segments[d.disk_segment[k]]
        rods = sum(r.wire.line_density_kg_m for r in d.rods if r.termination_disk >= k + 1)
        wire.append(L0 * (seg.core.line_density_kg_m + rods))
    for n in (1, 4):
        fr = build_frames(d, n)
        assert fr.mass_kg.sum() == pytest.approx(body_m.sum() + sum(wire) - wire[0] / (2 * n), rel=1e-12)


def test_options_take_a_preset_by_name(tmp_path):
    assert VPOptions(lumping="paper").lumping == Lumping.paper()
    f = tmp_path / "o.toml"
    f.write_text('[vp]\nlumping = "paper"\n')
    assert VPOptions.from_toml(f).lumping == Lumping.paper()
    f.write_text('[vp]\n[vp.lumping]\nwire = "paper"\n')  # a sub-table: fields over the default
    assert VPOptions.from_toml(f).lumping == Lumping(mass="geometry", inertia="geometry", wire="paper")
    f.write_text('[vp]\nlumping = "lumped"\n')
    with pytest.raises(InputError) as exc:
        VPOptions.from_toml(f)
    assert exc.value.field == "lumping"
    o = VPOptions(lumping=Lumping.paper())
    f.write_text(o.to_toml())
    assert VPOptions.from_toml(f) == o


# --- the consistent proxy -----------------------------------------------------------------------------


def test_constraint_matrix():
    T = constraint_matrix(3, 2, 8)
    assert T.shape == (24, 6)
    assert np.all(T.sum(axis=1) == 1)  # each fine arc follows one coarse arc
    np.testing.assert_array_equal(T.T @ T, 4 * np.eye(6))
    assert T[3, 0] == 1 and T[4, 1] == 1 and T[8, 2] == 1  # arcs in order from the base
    np.testing.assert_array_equal(constraint_matrix(2, 1, 1), np.eye(2))
    with pytest.raises(InputError) as exc:
        constraint_matrix(3, 3, 8)
    assert exc.value.field == "fine"


@pytest.mark.parametrize("n", [1, 2])
def test_proxy_without_constraint_is_the_plain_vp(n):
    """N_f = n: T = I, the proxy is the tributary VP at n subsegments: same rest state and modes."""
    d = prototype()
    st = proxy_static(d, ZERO, coarse=n, fine=n)
    assert st.converged and st.residual < 1e-9
    ref = solve_static(d, ZERO, contact="paper", subsegments=n, lumping=TRIBUTARY, backend="numpy")
    np.testing.assert_allclose(st.disk_positions_m, ref.disk_positions_m, rtol=0, atol=1e-12)  # m
    np.testing.assert_allclose(st.q_coarse, ref.curvatures_per_m, rtol=0, atol=1e-8)  # 1/m
    f = proxy_modes(st, ZERO, 3)
    # the proxy is the paper's two-curvature model: compared with the torsion-free VP
    fm = solve_modes(d, ZERO, 3, contact="paper", subsegments=n, lumping=TRIBUTARY, backend="numpy", torsion=False)
    np.testing.assert_allclose(f, np.real(fm.frequencies_hz[:3]), rtol=1e-9)


def test_proxy_spreads_the_mass_and_converges_in_the_fine_level():
    """Constrained arcs are stiffer than free ones: the proxy sags less than the free fine model,
    and N_f = 8 and 16 agree to far better than the n = 1 lumping difference (a converged proxy)."""
    d = prototype()
    sag = {}
    for nf in (1, 8, 16):
        st = proxy_static(d, ZERO, coarse=1, fine=nf)
        assert st.converged
        sag[nf] = np.linalg.norm(st.disk_positions_m[-1] - [0.0, 0.0, d.length_m])
    free8 = solve_static(d, ZERO, contact="paper", subsegments=8, lumping=TRIBUTARY, backend="numpy")
    assert sag[8] < np.linalg.norm(free8.disk_positions_m[-1] - [0.0, 0.0, d.length_m])
    assert abs(sag[16] - sag[8]) < 0.02 * abs(sag[8] - sag[1])


def test_proxy_refuses_tension():
    with pytest.raises(InputError) as exc:
        proxy_static(prototype(), LoadCase(tensions_n={"1-1": 1.0}), coarse=1, fine=2)
    assert exc.value.field == "load"
