"""Studies read the design they are given (no prototype numbers baked in)."""

import pytest

from vp_model import prototype


def test_convergence_lengths_follow_the_design_spacing(tmp_path):
    """h = L_0 / n from the design: a 20 mm spacing gives h = 20, 10, 5 mm (not the prototype's 30 mm)."""
    from validation.studies import Context

    d = prototype().with_segments(disk_spacing_m=0.02, n_disks=3)
    assert d.disk_spacings_m[0] == pytest.approx(0.02)
    conv = Context(quick=True, cache_dir=tmp_path, design=d).need("convergence")
    for p in conv.tables["points"]:
        if p["family"].startswith(("vp", "beam")):
            assert p["h_mm"] == pytest.approx(20.0 / p["level"], rel=1e-12)
    vp = sorted((p for p in conv.tables["points"] if p["family"] == "vp"), key=lambda p: p["level"])
    # shorter robot (6 disks of 20 mm), stiffer: sag well below the prototype's 4.4 mm
    assert 0 < vp[-1]["tip_sag_mm"] < 2.0
