"""The scikit-fem beam line assembly is kept per (nodes, sections): the same matrices, copies."""

from __future__ import annotations

import numpy as np

from fea_reference import beam_elements as be


def _section(scale=1.0):
    return be.FrameSection(
        axial_stiffness_n=1e4 * scale,
        bending_stiffness_n_m2=0.02 * scale,
        torsional_stiffness_n_m2=0.015,
        shear_stiffness_n=3e3,
        line_density_kg_m=0.05,
        rotary_inertia_kg_m=1e-7,
        polar_inertia_kg_m=2e-7,
    )


def test_kept_line_equals_a_fresh_assembly_and_callers_get_copies():
    z = np.linspace(0.0, 0.2, 7)
    secs = [_section()] * 6
    K0, M0 = be._assemble_line_skfem(z, secs, True)
    K1, M1 = be.assemble_line(z, secs)
    assert abs(K1 - K0).max() == 0.0 and abs(M1 - M0).max() == 0.0
    K1.data[:] = 0.0  # a caller changing its copy leaves the kept matrices as they were
    K2, _ = be.assemble_line(z, secs)
    assert abs(K2 - K0).max() == 0.0
    # another section, other nodes or no rotary inertia: another assembly
    K3, _ = be.assemble_line(z, [_section(2.0)] * 6)
    assert abs(K3 - K0).max() > 0.1 * abs(K0).max()
    _, M4 = be.assemble_line(z, secs, rotary_inertia=False)
    assert abs(M4 - M0).max() > 0.0
    K5, _ = be.assemble_line(z * 1.5, secs)
    assert abs(K5 - K0).max() > 0.0
