"""Shared fixtures: the paper's prototype and the in-process ``vpfea ... --json`` runner."""

from __future__ import annotations

import json
import os

# One BLAS thread per test process (before numpy is imported): the suite's linear algebra is small
# dense blocks, and two pytest-xdist workers each running OpenBLAS's threads on a 2-core machine
# oversubscribe it (a batched 6 x 320 x 320 solve measured 254 ms against 8 ms single-threaded on a
# loaded 2-core machine).  A value set by the user wins.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import pytest  # noqa: E402

from vp_model import prototype as _prototype  # noqa: E402

#: tests that share the session's ``vpfea validate --quick`` report (:func:`quick_report`) run in one
#: pytest-xdist worker, so the report is built once per test run and not once per worker
QUICK_REPORT_GROUP = "quick-report"


def pytest_collection_modifyitems(config, items):
    """Scheduling for ``pytest -n N --dist loadgroup`` (pyproject's default): a test file's tests run in
    one worker (its module fixtures are built once), except that every test using the session's quick
    report joins one group across files (the report is built once).  Without xdist the marks are inert."""
    for item in items:
        if item.get_closest_marker("xdist_group") is not None:
            continue
        name = QUICK_REPORT_GROUP if "quick_report" in getattr(item, "fixturenames", ()) else item.nodeid.split("::")[0]
        item.add_marker(pytest.mark.xdist_group(name))


@pytest.fixture(scope="session", autouse=True)
def _private_cache(tmp_path_factory):
    """Every cache (meshes, validation grid points) in a per-session folder, never the user's."""
    old = os.environ.get("VPFEA_CACHE")
    os.environ["VPFEA_CACHE"] = str(tmp_path_factory.mktemp("vpfea-cache"))
    yield
    if old is None:
        os.environ.pop("VPFEA_CACHE", None)
    else:
        os.environ["VPFEA_CACHE"] = old


@pytest.fixture(autouse=True)
def _close_figures():
    """Figures a test leaves open are closed after it (they piled up per xdist worker: matplotlib's
    "more than 20 figures" warning); matplotlib is not imported for a test that did not."""
    yield
    import sys

    plt = sys.modules.get("matplotlib.pyplot")
    if plt is not None:
        plt.close("all")


@pytest.fixture(scope="session")
def prototype():
    """The paper's prototype design (frozen, so one instance serves every test)."""
    return _prototype()


@pytest.fixture(scope="session")
def quick_report(tmp_path_factory):
    """``vpfea validate --quick --out DIR --json`` once per session: (DIR, the printed summary).

    Shared by every test that reads the full quick report (test_rel24_strength.py; a module that
    defines its own ``quick_report`` builds another one)."""
    import contextlib
    import io

    from validation.cli import main

    out = tmp_path_factory.mktemp("report")
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(["validate", "--quick", "--out", str(out), "--json"])
    assert rc == 0
    return out, json.loads(buf.getvalue())


def run_cli_json(capsys, *argv, expect: int | None = 0):
    """Run ``vpfea ARGV --json`` in-process; return (exit code, the parsed JSON object).

    ``expect`` (default 0) asserts the exit code; None accepts any.  The JSON is parsed
    strictly: ``NaN``/``Infinity`` tokens are refused, stdout must hold one object only.
    """
    from validation.cli import main

    argv = list(argv)
    if "--json" not in argv:
        argv.append("--json")
    code = main(argv)
    out = capsys.readouterr().out

    def refuse(token):
        raise ValueError(f"non-standard JSON token {token} in the output of vpfea {' '.join(argv)}")

    data = json.loads(out, parse_constant=refuse)
    if expect is not None:
        assert code == expect, f"vpfea {' '.join(argv)} exited {code}, expected {expect}"
    return code, data


@pytest.fixture
def cli_json(capsys):
    """``cli_json(*argv, expect=0) -> (code, data)``: see :func:`run_cli_json`."""

    def run(*argv, expect: int | None = 0):
        return run_cli_json(capsys, *argv, expect=expect)

    return run


def cheap_design_params(**kw) -> dict:
    """Parameters of a small, fast sweep design (validation.sweep.space), overridden by ``kw``."""
    p = {
        "n_segments": 1,
        "disks_per_segment": 2,
        "spacing_m": 0.03,
        "hole_radius_m": 0.0125,
        "core_diameter_m": 1.04e-3,
        "rod_diameter_m": 1.04e-3,
        "tension_fraction": 0.3,
    }
    p.update(kw)
    return p


def cantilever_sag_m(design, g_m_s2: float = 9.81) -> float:
    """Closed-form small-deflection tip sag (m) of a design as one stepped Euler-Bernoulli
    cantilever: at every station the bending stiffness and weight per length of the core plus the
    rods passing there (they share the core's deflection and slope at every disk, the beam
    reference's "sliding" coupling), the bare disks (geometry masses) as point loads.  Unit-load
    method, integrated exactly (Gauss-Legendre on each span, the integrand a polynomial there)."""
    import numpy as np

    from vp_model.design_derived import disk_rigid_bodies

    mass, _ = disk_rigid_bodies(design)
    z_d = np.cumsum(design.disk_spacings_m)
    length = z_d[-1]
    bounds = np.concatenate([[0.0], z_d])
    core = [s.core for s in design.segments for _ in range(s.n_disks)]

    def span_props(k: int) -> tuple[float, float]:  # (EI, weight per length) of span k (0-based)
        wires = [core[k]] + [r.wire for r in design.rods if r.termination_disk >= k + 1]
        return sum(w.bending_stiffness_n_m2 for w in wires), sum(w.line_density_kg_m * g_m_s2 for w in wires)

    props = [span_props(k) for k in range(len(z_d))]

    def moment(z: float) -> float:  # bending moment at z from every load beyond it
        m = sum(mass[k] * g_m_s2 * (z_d[k] - z) for k in range(len(z_d)) if z_d[k] > z)
        for k, (a, b) in enumerate(zip(bounds[:-1], bounds[1:])):
            lo = max(a, z)
            if b > lo:
                m += props[k][1] * ((b - z) ** 2 - (lo - z) ** 2) / 2
        return m

    xg, wg = np.polynomial.legendre.leggauss(8)
    sag = 0.0
    for k, (a, b) in enumerate(zip(bounds[:-1], bounds[1:])):
        zz = 0.5 * (b - a) * xg + 0.5 * (a + b)
        sag += 0.5 * (b - a) * sum(w * moment(z) * (length - z) for z, w in zip(zz, wg)) / props[k][0]
    return float(sag)


def assert_png(path, min_px: int = 50) -> None:
    """``path`` is a readable PNG of at least ``min_px`` pixels a side that is not one flat colour."""
    import matplotlib.image as mpimg
    import numpy as np

    with open(path, "rb") as fh:
        assert fh.read(8) == b"\x89PNG\r\n\x1a\n", path
    img = mpimg.imread(path)
    assert img.ndim == 3 and min(img.shape[:2]) >= min_px, (path, img.shape)
    assert float(np.std(img[..., :3])) > 0.01, f"{path}: a blank image"


def stub_rasterisation(monkeypatch) -> None:
    """Figures and renders are built as usual (every artist from its data, so whatever a figure
    computes or reads still runs), but not rasterised: matplotlib's ``Figure.savefig`` and
    pyvista's ``Plotter.screenshot`` write a 1 x 1 PNG at the path instead.  For tests whose
    assertions are about what a report computes, not its pixels (those are checked on the
    session's quick report, test_validation_report.py and test_rel24_strength.py)."""
    import matplotlib.figure
    from PIL import Image

    def tiny_png(path):  # a path or a binary file object, as savefig takes
        Image.new("RGB", (1, 1)).save(path if hasattr(path, "write") else str(path), format="PNG")

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", lambda self, fname, *a, **k: tiny_png(fname))
    try:
        import pyvista as pv
    except ImportError:  # no renders then
        return

    def screenshot(self, filename=None, *a, **k):
        if filename is not None:
            tiny_png(filename)
        import numpy as np

        return np.zeros((1, 1, 3), dtype=np.uint8)

    monkeypatch.setattr(pv.Plotter, "screenshot", screenshot)
