"""A study's figures reused when they would be drawn from the same inputs: :class:`FigureCache`.

Drawing the quick report's figures (matplotlib's constrained layout, the tick-label sizing, the Agg
raster, the PNG encoding, the VTK renders) is most of a report whose grid points all come from the
cache.  :func:`validation.report_figures.study_figures` is a function of the study's name, its
result's ``tables`` and ``data``, the design, the results of the studies it reads
(:data:`~validation.report_figures.FIGURE_NEEDS`), the render switch, the drawing code and the
plotting libraries: nothing else (no clock, no other file: a study whose ``data`` names a file to
copy, the solid's VTU, is never cached).  :meth:`FigureCache.key` hashes all of these; a key seen
before gives back the PNGs drawn then (copied byte for byte) and the figure notes, and the report
says so in a figure note.  A key is never reused for other inputs; inputs whose pickle differs
from one run to the next (a set of strings, in another hash order) only miss.  What keys a key:

* the pickle of (name, render, tables, data, design, the needed studies' tables and data),
  without pickle's memo (:func:`_canonical_pickle`: the bytes do not depend on which equal
  objects happen to be one object);
* the source text of ``validation/**/*.py`` (but the benchmarks, ``validation/bench``) and of the model packages
  (:data:`~validation.execution.cache.FINGERPRINT_PACKAGES`): the drawing code and what it calls;
* the versions of matplotlib, numpy, Pillow, pyvista and VTK, the VTK window class and display
  variables (a render off-screen or on a display), and matplotlib's rcParams at the key's making
  as a drawing sees them (:func:`_rc_drawn`: the rc files a first import reads, and any value this
  process changed from them, the suite's style set on top as every chart does).

Entries live in ``<grid cache>/_figures/<key>/`` (``manifest.json`` and the PNGs), written into a
temporary directory and renamed, so an interrupted run leaves whole entries only; a drawing whose
notes report a failure (a render that failed) is not stored.  Off: ``VPFEA_FIGURE_CACHE=0`` or
``build_report(figure_cache=False)`` (the previous path: every figure drawn).
"""

from __future__ import annotations

import hashlib
import json
import os
import pickle
import shutil
import tempfile
import time
from pathlib import Path

__all__ = ["FigureCache", "figure_cache_default", "REUSED_NOTE"]

#: layout version of an entry (part of every key)
ENTRY_VERSION = 1
#: the most entries kept (the oldest beyond it removed at each store): a study's entry is
#: ~0.1-1 MB of PNGs, and a run whose timings changed (any cold grid point) stores new entries
MAX_ENTRIES = 200
#: the figure note of a study whose figures came from the cache
REUSED_NOTE = (
    "figures: the PNGs drawn by an earlier run from the same inputs (the study's tables and data, the "
    "design, the drawing code and the plotting libraries; the figure cache, VPFEA_FIGURE_CACHE=0 redraws)"
)


def figure_cache_default() -> bool:
    """Whether the report reuses figures: the environment variable ``VPFEA_FIGURE_CACHE`` not ``0``."""
    return os.environ.get("VPFEA_FIGURE_CACHE", "").strip() != "0"


def _versions() -> list[str]:
    from importlib import metadata

    out = []
    for dist in ("matplotlib", "numpy", "pillow", "pyvista", "vtk"):
        try:
            out.append(f"{dist}={metadata.version(dist)}")
        except metadata.PackageNotFoundError:
            out.append(f"{dist}=none")
    return out


def _vtk_window() -> str | None:
    """The VTK window class a render will use: :func:`validation.render.offscreen_backend`'s rule
    without setting it (the variable, else EGL on a Linux without a display)."""
    import sys

    v = os.environ.get("VTK_DEFAULT_OPENGL_WINDOW")
    if v or not sys.platform.startswith("linux") or os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"):
        return v
    return "vtkEGLRenderWindow"


def _rc_files() -> dict[str, str]:
    """What a first ``import matplotlib`` here (or in the figure worker, spawned with this
    environment) reads its rcParams from, without importing it (0.5 s): the content of every rc
    file it may read (``$MATPLOTLIBRC``, ``./matplotlibrc``, the config directory's, the package's
    own; more files than it reads, never fewer) and the ``MPL*``/``MATPLOTLIB*`` variables."""
    import importlib.util

    home = Path(os.path.expanduser("~"))
    xdg = Path(os.environ.get("XDG_CONFIG_HOME") or home / ".config")
    cands = [Path.cwd() / "matplotlibrc", xdg / "matplotlib" / "matplotlibrc", home / ".matplotlib" / "matplotlibrc"]
    for var in ("MATPLOTLIBRC", "MPLCONFIGDIR"):
        if os.environ.get(var):
            cands += [Path(os.environ[var]), Path(os.environ[var]) / "matplotlibrc"]
    spec = importlib.util.find_spec("matplotlib")
    if spec is not None and spec.origin:
        cands.append(Path(spec.origin).parent / "mpl-data" / "matplotlibrc")
    out = {k: v for k, v in os.environ.items() if k.startswith(("MPL", "MATPLOTLIB"))}
    for f in cands:
        if f.is_file():
            out[f"file {f}"] = hashlib.sha256(f.read_bytes()).hexdigest()
    return out


def _styled(rc) -> dict[str, str]:
    """``rc`` with the suite's style on top (:func:`validation.figstyle.apply`, which every chart
    calls), as reprs (dict.items: the raw values; reading rcParams["backend"] would resolve it,
    importing pyplot)."""
    from validation import figstyle

    out = {k: repr(v) for k, v in dict.items(rc) if k not in ("backend", "backend_fallback")}
    out.update({k: repr(v) for k, v in figstyle._RC.items() if k != "axes.prop_cycle"})
    out["axes.prop_cycle"] = repr(list(figstyle.PALETTE))
    return out


def _rc_drawn() -> dict[str, str]:
    """What keys matplotlib's rcParams as a drawing sees them: the rc files a first import reads
    (:func:`_rc_files`: the figure worker is a fresh process), and, if this process changed its
    rcParams from what it read (``rcParams`` against ``rcParamsOrig``, both with the suite's style
    on top, so a first drawing setting the style changes nothing), the changed values too."""
    import sys

    files = _rc_files()
    mpl = sys.modules.get("matplotlib")
    if mpl is None or not hasattr(mpl, "rcParamsOrig"):
        return files
    live = _styled(mpl.rcParams)
    return files if live == _styled(mpl.rcParamsOrig) else {**files, **live}


def environment_key(root: str | Path | None = None) -> str:
    """sha256 over the drawing code, the model packages, the libraries' versions, the render
    window's environment and matplotlib's rcParams (module text)."""
    from .cache import FINGERPRINT_PACKAGES, code_fingerprint

    root = Path(root) if root else Path(__file__).resolve().parents[2]
    drawing = [  # validation/ but the benchmarks (no drawing imports them)
        str(p.relative_to(root))
        for p in sorted((root / "validation").iterdir())
        if p.name != "bench" and (p.is_dir() or p.suffix == ".py")
    ]
    packages = drawing + [p for p in FINGERPRINT_PACKAGES if not p.startswith("validation/")]
    h = hashlib.sha256(f"figure-cache-{ENTRY_VERSION}".encode())
    h.update(code_fingerprint(root, packages).encode())
    h.update(repr(_versions()).encode())
    for var in ("DISPLAY", "WAYLAND_DISPLAY", "MPLBACKEND"):
        h.update(f"{var}={os.environ.get(var)}".encode())
    h.update(f"vtk window={_vtk_window()}".encode())
    h.update(repr(sorted(_rc_drawn().items())).encode())
    return h.hexdigest()


def _canonical_pickle(obj) -> bytes:
    """The pickle of ``obj`` without the memo (``Pickler.fast``): every object written out in
    full wherever it occurs, so equal inputs give equal bytes whatever objects they share (a
    string interned in one run and read from JSON in another; a self-referencing input raises)."""
    import io

    buf = io.BytesIO()
    p = pickle.Pickler(buf, protocol=4)
    p.fast = True
    p.dump(obj)
    return buf.getvalue()


class FigureCache:
    """The figures of earlier drawings under ``root``, keyed by :meth:`key` (module text)."""

    def __init__(self, root: str | Path):
        self.root = Path(root)
        self._env: str | None = None
        self.hits: list[str] = []
        self.stored: list[str] = []

    def key(self, name: str, res, design, needs: dict, render: bool) -> str | None:
        """The key of study ``name``'s drawing (None: not cacheable: a file to copy, or inputs
        that do not pickle).  ``needs``: name -> result of the studies its figures read."""
        if getattr(res.data, "solid_vtu", None):
            return None  # the drawing copies a file into the report's tables: not a pure function
        try:
            blob = _canonical_pickle(
                (
                    name,
                    bool(render),
                    res.tables,
                    res.data,
                    design,
                    [(k, v.tables, v.data) for k, v in sorted(needs.items())],
                )
            )
        except Exception:  # noqa: BLE001 -- what does not pickle is drawn
            return None
        if self._env is None:
            self._env = environment_key()
        return hashlib.sha256(self._env.encode() + blob).hexdigest()[:32]

    def load(self, key: str | None, figdir: Path) -> tuple[list[str], list[str], float] | None:
        """(figure files, figure notes, seconds) copied into ``figdir`` from entry ``key``, or None."""
        if key is None:
            return None
        t0 = time.perf_counter()
        entry = self.root / key
        try:
            man = json.loads((entry / "manifest.json").read_text())
            names, notes = list(man["files"]), list(man["notes"])
            if not all((entry / n).is_file() for n in names):
                return None
        except (OSError, ValueError, KeyError, TypeError):
            return None
        figdir = Path(figdir)
        files = []
        for n in names:
            shutil.copyfile(entry / n, figdir / n)
            files.append(str(figdir / n))
        self.hits.append(key)
        return files, notes + ([REUSED_NOTE] if files else []), time.perf_counter() - t0

    def store(self, key: str | None, figdir: Path, files: list[str], notes: list[str]) -> bool:
        """Keep the drawing's ``files`` (all in ``figdir``) and ``notes`` under ``key``; False
        (nothing stored) for a note reporting a failure, a file elsewhere, or an entry there."""
        if key is None or any("failed" in n for n in notes):
            return False
        figdir = Path(figdir).resolve()
        paths = [Path(f) for f in files]
        if any(p.resolve().parent != figdir or not p.is_file() for p in paths):
            return False
        entry = self.root / key
        if entry.exists():
            return False
        try:
            self.root.mkdir(parents=True, exist_ok=True)
            tmp = Path(tempfile.mkdtemp(prefix=f".{key}-", dir=self.root))
            for p in paths:
                shutil.copyfile(p, tmp / p.name)
            (tmp / "manifest.json").write_text(json.dumps({"files": [p.name for p in paths], "notes": notes}))
            os.replace(tmp, entry)
        except OSError:
            shutil.rmtree(tmp, ignore_errors=True) if "tmp" in locals() else None
            return False
        self.stored.append(key)
        self.prune()
        return True

    def prune(self, max_entries: int | None = None) -> list[str]:
        """Remove the oldest entries (by their manifest's modification time) beyond
        ``max_entries`` (default :data:`MAX_ENTRIES`), never one this process stored or read;
        returns the keys removed."""
        limit = MAX_ENTRIES if max_entries is None else int(max_entries)
        try:
            entries = [e for e in self.root.iterdir() if e.is_dir() and not e.name.startswith(".")]
        except OSError:
            return []
        if len(entries) <= limit:
            return []
        keep = set(self.stored) | set(self.hits)

        def age(e):
            try:
                return (e / "manifest.json").stat().st_mtime
            except OSError:
                return 0.0

        removed = []
        for e in sorted(entries, key=age)[: len(entries) - limit]:
            if e.name not in keep:
                shutil.rmtree(e, ignore_errors=True)
                removed.append(e.name)
        return removed
