"""Charts of the discrepancy study (issue 21): the inverse budget of the published 9.76 Hz and the
paper's Fig. 14 spectra.  Computation-free: both functions only draw the rows they are given.

* :func:`inverse_budget_chart`: f1 of every modelling choice of
  :mod:`validation.studies.discrepancy_budget` (its ``discrepancy_inverse_budget`` rows) against
  the published COMSOL bin, bin 25 of the 2.56 s record's 0.390625 Hz grid, [9.5703, 9.9609) Hz
  (Sec. 6.5; 9.765625 Hz = 25 / 2.56 s);
* :func:`fft_spectra_chart`: the amplitude spectra of the x displacement of the first and the last
  disk, one line per source (Sec. 6.5, Fig. 14: "frequency response of the x displacements of
  disk 1 and disk 8, VP and FEA").
"""

from __future__ import annotations

import math
import textwrap
from typing import TYPE_CHECKING

import numpy as np

from vp_model.results import InputError

from . import figstyle
from .cases import PAPER_FFT_RECORD_S, published
from .plot_helpers import _series
from .studies.discrepancy_budget import PUBLISHED_BIN

if TYPE_CHECKING:  # matplotlib is imported lazily, when a chart is drawn
    from matplotlib.figure import Figure

__all__ = [
    "inverse_budget_chart",
    "fft_spectra_chart",
    "BIN_HZ",
    "PUBLISHED_FEA_HZ",
    "PUBLISHED_VP_HZ",
    "PUBLISHED_BIN_HZ",
    "BUDGET_XLIM_HZ",
]

#: width of one bin of the paper's 2.56 s FFT record (Hz)
BIN_HZ = 1.0 / PAPER_FFT_RECORD_S


def _hz_to_bin(f):  # frequency (Hz) -> the paper's FFT bin index (-)
    return f / BIN_HZ


def _bin_to_hz(k):  # the paper's FFT bin index (-) -> frequency (Hz)
    return k * BIN_HZ


#: the published FEA (COMSOL) frequency, 25 bins (Hz; Sec. 6.5)
PUBLISHED_FEA_HZ = PUBLISHED_BIN * BIN_HZ
#: the published VP frequency, 20 bins (Hz; Sec. 6.5)
PUBLISHED_VP_BIN = 20
PUBLISHED_VP_HZ = PUBLISHED_VP_BIN * BIN_HZ
#: the frequencies as the paper prints them (Hz; 9.765625 is printed 9.76, 7.8125 is 7.81)
_VP_PRINTED = published("sec65-f1-vp").value
_FEA_PRINTED = published("sec65-f1-fea").value
#: the published FEA frequency's bin [low, high) (Hz): the tones an FFT of 2.56 s puts in bin 25
PUBLISHED_BIN_HZ = ((PUBLISHED_BIN - 0.5) * BIN_HZ, (PUBLISHED_BIN + 0.5) * BIN_HZ)
#: the budget chart's fixed frequency range (Hz): bins 22..27; rows outside are clipped to its edges
BUDGET_XLIM_HZ = (8.6, 10.6)
#: neighbouring bins whose edges are drawn
_EDGE_BINS = range(PUBLISHED_BIN - 3, PUBLISHED_BIN + 3)

_REQUIRED = ("choice", "kind", "model", "f1_hz", "in_published_bin", "reproduces_static")
_KINDS = ("baseline", "single", "pair")
_KIND_NAMES = {"baseline": "baseline", "single": "single choices", "pair": "pairs of choices"}
_KIND_MARKERS = {"baseline": "D", "single": "o", "pair": "s"}
_MODELS = ("solid", "beam")
_MODEL_COLORS = {"solid": figstyle.PALETTE[0], "beam": figstyle.PALETTE[1]}
#: characters per line of a row's label (wrapped beyond)
_LABEL_CHARS = 72
#: heights on the budget chart's y axis (inches at the saved size): a group's header, one line of
#: a row's label, and the padding of a row
_HEADER_IN, _LINE_IN, _ROW_PAD_IN = 0.2, 0.14, 0.1


def _check_rows(rows, xlim_hz, pair_window_hz, max_pairs) -> None:
    if not isinstance(rows, (list, tuple)) or not rows:
        raise InputError("rows must be a non-empty list of inverse-budget rows (dicts)", field="rows")
    for i, r in enumerate(rows):
        if not isinstance(r, dict):
            raise InputError(f"rows[{i}] is a {type(r).__name__}, not a dict", field="rows")
        missing = [k for k in _REQUIRED if k not in r]
        if missing:
            raise InputError(f"rows[{i}] lacks the keys {missing} (needs {list(_REQUIRED)})", field="rows")
        if r["kind"] not in _KINDS:
            raise InputError(f"rows[{i}]['kind'] = {r['kind']!r}; allowed: {list(_KINDS)}", field="kind")
        if r["model"] not in _MODELS:
            raise InputError(f"rows[{i}]['model'] = {r['model']!r}; allowed: {list(_MODELS)}", field="model")
        try:
            float(r["f1_hz"])
        except (TypeError, ValueError):
            raise InputError(
                f"rows[{i}]['f1_hz'] = {r['f1_hz']!r} is not a number (NaN allowed)", field="f1_hz"
            ) from None
    lo, hi = (float(v) for v in xlim_hz)
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < PUBLISHED_BIN_HZ[0] and hi > PUBLISHED_BIN_HZ[1]):
        raise InputError(
            f"xlim_hz = {xlim_hz!r} must be finite and contain the published bin "
            f"[{PUBLISHED_BIN_HZ[0]:.4f}, {PUBLISHED_BIN_HZ[1]:.4f}) Hz",
            field="xlim_hz",
        )
    if not (math.isfinite(pair_window_hz) and pair_window_hz >= 0):
        raise InputError(f"pair_window_hz = {pair_window_hz!r} must be finite and >= 0 Hz", field="pair_window_hz")
    if int(max_pairs) != max_pairs or max_pairs < 0:
        raise InputError(f"max_pairs = {max_pairs!r} must be an integer >= 0", field="max_pairs")


def _distance_to_bin_hz(f_hz: float) -> float:
    """How far ``f_hz`` lies outside the published bin (Hz): 0 inside, NaN for NaN."""
    if not math.isfinite(f_hz):
        return math.nan
    lo, hi = PUBLISHED_BIN_HZ
    return max(lo - f_hz, f_hz - hi, 0.0)


def _select(rows, pair_window_hz: float, max_pairs: int):
    """(groups, pairs left out, pairs not computed among them): the rows in the chart's order,
    grouped by (model, kind); within a group by f1 (NaN last)."""
    pairs = [r for r in rows if r["kind"] == "pair"]
    kept = pairs
    if len(pairs) > max_pairs:
        kept = [
            r for r in pairs if bool(r["in_published_bin"]) or _distance_to_bin_hz(float(r["f1_hz"])) <= pair_window_hz
        ]
    kept_ids = {id(r) for r in kept}
    dropped = [r for r in pairs if id(r) not in kept_ids]
    n_failed = sum(1 for r in dropped if not math.isfinite(float(r["f1_hz"])))
    groups = []
    for m in _MODELS:
        for k in _KINDS:
            g = [r for r in rows if r["model"] == m and r["kind"] == k and (k != "pair" or id(r) in kept_ids)]
            g.sort(key=lambda r: (not math.isfinite(float(r["f1_hz"])), np.nan_to_num(float(r["f1_hz"]))))
            if g:
                groups.append((m, k, g))
    return groups, len(dropped), n_failed


def _row_label(r) -> str:
    """``model: choice``, wrapped at :data:`_LABEL_CHARS`, a pair broken at its " + " first."""
    text = f"{r['model']}: {r['choice']}"
    if len(text) <= _LABEL_CHARS:
        return text
    parts = text.split(" + ")
    lines = [textwrap.fill(p + (" +" if i < len(parts) - 1 else ""), _LABEL_CHARS) for i, p in enumerate(parts)]
    return "\n".join(lines)


def _subtitle(groups, n_pairs_total: int, n_dropped: int, n_failed: int, pair_window_hz: float) -> str:
    n = sum(len(g) for _, _, g in groups)
    per_model = ", ".join(f"{m} {sum(len(g) for mm, _, g in groups if mm == m)}" for m in _MODELS)
    if n_pairs_total == 0:
        pairs = "no pair rows"
    elif n_dropped == 0:
        pairs = f"all {n_pairs_total} pairs shown"
    else:
        pairs = f"{n_dropped} of {n_pairs_total} pairs left out (f1 more than {pair_window_hz:g} Hz outside the bin" + (
            f"; {n_failed} of them not computed)" if n_failed else ")"
        )
    return (
        f"Zero actuation; dot = eigenvalue f1, fill = the release FFT's peak bin: {n} rows ({per_model}); {pairs}. "
        f"Bins of the 2.56 s record: {BIN_HZ:.6f} Hz."
    )


def inverse_budget_chart(
    rows: list[dict],
    *,
    xlim_hz: tuple[float, float] = BUDGET_XLIM_HZ,
    pair_window_hz: float = 0.5,
    max_pairs: int = 12,
) -> Figure:
    """The inverse budget of the published 9.76 Hz (Sec. 6.5): one dot per modelling choice at its f1.

    ``rows``: the ``discrepancy_inverse_budget`` rows (:func:`validation.studies.discrepancy_budget.
    budget_table`; keys used: ``choice``, ``kind`` in {"baseline", "single", "pair"}, ``model`` in
    {"solid", "beam"}, ``f1_hz`` (Hz, NaN when not computed), ``in_published_bin``,
    ``reproduces_static``).  Rows are grouped by model, then kind (baseline, singles, pairs), and
    sorted by f1 within a group.  When there are more than ``max_pairs`` pair rows, only the pairs
    in the published bin or within ``pair_window_hz`` (Hz) of it are drawn; the subtitle says how
    many were left out.

    Drawn: the published bin [9.5703, 9.9609) Hz shaded; the edges of bins 22..27 as thin lines
    (and the bin index on the top axis); a filled marker for a row whose FFT peak bin (the
    row's ``in_published_bin``: the release transient's, or the eigenvalue's nearest) is the published one, an open one
    outside; a black ring where the row reproduces the static 0.2958 %; each f1 printed to 3
    decimals.  The frequency axis is fixed to ``xlim_hz``: rows outside it sit at its edge with an
    arrow and their value printed; rows without f1 are drawn as failed points (:func:`figstyle.failed`)
    at the left edge.  Returns the figure (one axes)."""
    _check_rows(rows, xlim_hz, pair_window_hz, max_pairs)
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.lines import Line2D

    groups, n_dropped, n_failed = _select(rows, float(pair_window_hz), int(max_pairs))
    n_pairs = sum(1 for r in rows if r["kind"] == "pair")
    lo, hi = (float(v) for v in xlim_hz)
    span = hi - lo

    # y layout in inches: one slot per row (taller for wrapped labels), a header slot per group
    ys, labels, items, headers = [], [], [], []
    y = 0.0
    for m, k, g in groups:
        headers.append((y, f"{m}, {_KIND_NAMES[k]} ({len(g)})"))
        y += _HEADER_IN
        for r in g:
            lab = _row_label(r)
            h = _ROW_PAD_IN + _LINE_IN * (lab.count("\n") + 1)
            ys.append(y + h / 2)
            labels.append(lab)
            items.append(r)
            y += h
        y += 0.04
    subtitle = textwrap.fill(_subtitle(groups, n_pairs, n_dropped, n_failed, float(pair_window_hz)), 90)
    fig, ax = figstyle.figure(width_in=10.5, height_in=2.3 + 0.15 * subtitle.count("\n") + y)

    bin_patch = ax.axvspan(
        *PUBLISHED_BIN_HZ,
        color=figstyle.PALETTE[2],
        alpha=0.18,
        lw=0,
        label=f"published COMSOL bin ({_FEA_PRINTED:.2f} Hz)",
    )
    for kb in _EDGE_BINS:
        for e in ((kb - 0.5) * BIN_HZ, (kb + 0.5) * BIN_HZ):
            if lo < e < hi:
                ax.axvline(e, color=figstyle.GREY, lw=0.6, ls="-", zorder=1)
    ax.axvline(PUBLISHED_FEA_HZ, color=figstyle.PALETTE[2], lw=0.8, ls=":", zorder=1)

    clipped_texts = []
    failed_y = []
    for yi, r in zip(ys, items):
        f = float(r["f1_hz"])
        color = _MODEL_COLORS[r["model"]]
        marker = _KIND_MARKERS[r["kind"]]
        in_bin = bool(r["in_published_bin"])
        if not math.isfinite(f):
            failed_y.append(yi)
            ax.annotate(
                "f1 not computed",
                (lo, yi),
                xytext=(14, 0),
                textcoords="offset points",
                va="center",
                fontsize=8,
                style="italic",
            )
            continue
        if f < lo or f > hi:
            edge, sign = (lo, 1) if f < lo else (hi, -1)
            t = ax.annotate(
                f"{f:.3f} Hz (off scale)",
                (edge, yi),
                xytext=(sign * 26, 0),
                textcoords="offset points",
                ha="left" if sign > 0 else "right",
                va="center",
                fontsize=8,
                color=color,
                arrowprops={"arrowstyle": "-|>", "color": color, "lw": 1.0, "shrinkA": 1, "shrinkB": 0},
            )
            clipped_texts.append(t)
            continue
        ax.plot(
            [f],
            [yi],
            linestyle="none",
            marker=marker,
            ms=6,
            color=color,
            mfc=color if in_bin else "white",
            mew=1.3,
            zorder=4,
        )
        if bool(r["reproduces_static"]):
            ax.plot([f], [yi], linestyle="none", marker="o", ms=12, mfc="none", mec="k", mew=0.9, zorder=3)
        right = f < hi - 0.1 * span
        ax.annotate(
            f"{f:.3f}",
            (f, yi),
            xytext=(9 if right else -9, 0),
            textcoords="offset points",
            ha="left" if right else "right",
            va="center",
            fontsize=8,
        )
    if failed_y:
        figstyle.failed(ax, [lo + 0.012 * span] * len(failed_y), failed_y, label="f1 not computed")

    ax.set_xlim(lo, hi)
    ax.set_ylim(y, 0.0)
    ax.set_yticks(ys, labels)
    ax.tick_params(axis="y", length=0)
    ax.grid(axis="y", visible=False)
    for yh, text in headers:
        ax.axhline(yh + 0.01, color=figstyle.GREY, lw=0.6)
        ax.text(
            lo + 0.005 * span,
            yh + _HEADER_IN / 2 + 0.01,
            text,
            va="center",
            ha="left",
            fontsize=8,
            fontweight="bold",
            color=figstyle.GREY,
        )
    ax.set_xlabel(figstyle.label("first bending frequency f1 (eigenvalue)", "Hz"))
    top = ax.secondary_xaxis("top", functions=(_hz_to_bin, _bin_to_hz))  # functions, not lambdas: it pickles
    top.set_xticks(list(_EDGE_BINS))
    top.set_xlabel(figstyle.label("FFT bin of the 2.56 s record", "-"), fontsize=8)
    top.tick_params(labelsize=8)

    handles = [bin_patch]
    handles += [
        Line2D([], [], ls="none", marker="o", ms=6, color=_MODEL_COLORS[m], label=f"{m} model") for m in _MODELS
    ]
    handles += [Line2D([], [], ls="none", marker=_KIND_MARKERS[k], ms=6, color="k", mfc="k", label=k) for k in _KINDS]
    handles += [
        Line2D([], [], ls="none", marker="o", ms=6, color="k", mfc="k", label="FFT peak in the published bin"),
        Line2D([], [], ls="none", marker="o", ms=6, color="k", mfc="white", label="FFT peak outside it"),
        Line2D(
            [], [], ls="none", marker="o", ms=12, mfc="none", mec="k", mew=0.9, label="reproduces the static 0.2958 %"
        ),
        Line2D([], [], color=figstyle.GREY, lw=0.6, label="FFT bin edges (bins 22-27)"),
    ]
    if clipped_texts:
        handles.append(Line2D([], [], color="k", marker=">", ms=5, lw=1.0, label="off scale: value printed"))
    if failed_y:
        handles.append(
            Line2D(
                [],
                [],
                ls="none",
                marker="X",
                ms=8,
                mfc="none",
                mew=1.5,
                color=figstyle.PALETTE[3],
                label="f1 not computed",
            )
        )
    fig.legend(handles=handles, loc="outside lower center", ncol=4, frameon=False)
    fig.suptitle("Inverse budget: f1 of each modelling choice against the published bin")
    ax.set_title(subtitle, fontsize=8)
    return fig


# --- Fig. 14: spectra -----------------------------------------------------------------------------


def _check_spectra(spectra, f_max_hz) -> list[int]:
    if not isinstance(spectra, dict) or not spectra:
        raise InputError("spectra must be a non-empty dict {source label: {disk: spectrum}}", field="spectra")
    if not (math.isfinite(f_max_hz) and f_max_hz > 0):
        raise InputError(f"f_max_hz = {f_max_hz!r} must be finite and > 0 Hz", field="f_max_hz")
    disks = set()
    for src, per_disk in spectra.items():
        if not isinstance(per_disk, dict) or not per_disk:
            raise InputError(f"spectra[{src!r}] must be a non-empty dict {{'1': {{...}}, ...}}", field="spectra")
        for d, s in per_disk.items():
            try:
                disks.add(int(d))
            except (TypeError, ValueError):
                raise InputError(f"spectra[{src!r}] key {d!r} is not a disk number", field="spectra") from None
            if not isinstance(s, dict) or "f_hz" not in s or "amplitude_m" not in s:
                raise InputError(f"spectra[{src!r}][{d!r}] needs 'f_hz' and 'amplitude_m' arrays", field="spectra")
            f = np.asarray(s["f_hz"], dtype=float)
            a = np.asarray(s["amplitude_m"], dtype=float)
            if f.ndim != 1 or f.shape != a.shape or f.size < 2:
                raise InputError(
                    f"spectra[{src!r}][{d!r}]: f_hz {f.shape} and amplitude_m {a.shape} must be 1-D of equal "
                    "length >= 2",
                    field="spectra",
                )
            if not (np.all(np.isfinite(f)) and np.all(np.isfinite(a)) and np.all(a >= 0)):
                raise InputError(f"spectra[{src!r}][{d!r}]: values must be finite, amplitudes >= 0 m", field="spectra")
    return sorted({min(disks), max(disks)})


def fft_spectra_chart(spectra: dict, *, f_max_hz: float = 30.0, log_y: bool = False) -> Figure:
    """The paper's Fig. 14 (Sec. 6.5): amplitude spectra of the x displacement of the first and the
    last disk, one panel each, one line per source with a marker at each FFT bin.

    ``spectra``: {source label: {disk number as a string: {"f_hz": array (Hz), "amplitude_m":
    array (m)}}}; the panels are the smallest and the largest disk present (one panel if only one
    is; a source without that disk is left out of its panel and named in a note in that panel).  Dashed lines
    mark the published VP 7.8125 Hz and FEA 9.765625 Hz.  Amplitudes are drawn in mm, on a linear
    axis (``log_y``: logarithmic, zero amplitudes left out), frequencies 0..``f_max_hz``.
    Returns the figure."""
    disks = _check_spectra(spectra, float(f_max_hz))
    import matplotlib

    matplotlib.use("Agg", force=False)
    n = len(disks)
    fig, axes = figstyle.figure(1, n, width_in=4.6 * n + 0.6, height_in=4.3, squeeze=False)
    axes = list(axes[0])
    for ax, disk in zip(axes, disks):
        amax, missing = 0.0, []
        for i, (src, per_disk) in enumerate(spectra.items()):
            s = {int(k): v for k, v in per_disk.items()}.get(disk)
            if s is None:
                missing.append(src)
                continue
            f = np.asarray(s["f_hz"], dtype=float)
            a = np.asarray(s["amplitude_m"], dtype=float) * 1e3
            keep = f <= f_max_hz * (1 + 1e-12)
            f, a = f[keep], a[keep]
            if log_y:
                a = figstyle.positive(a)
            st = _series(i)
            ax.plot(f, a, ms=3.5, lw=1.1, label=src, **st)
            if np.any(np.isfinite(a)):
                amax = max(amax, float(np.nanmax(a)))
        for fr, name, color in (
            (PUBLISHED_VP_HZ, f"published VP {_VP_PRINTED:.2f} Hz (bin {PUBLISHED_VP_BIN})", figstyle.GREY),
            (PUBLISHED_FEA_HZ, f"published FEA {_FEA_PRINTED:.2f} Hz (bin {PUBLISHED_BIN})", figstyle.REFERENCE_COLOR),
        ):
            ax.axvline(fr, color=color, ls="--", lw=0.9, label=name, zorder=1)
        ax.set_xlim(0.0, f_max_hz)
        if log_y:
            ax.set_yscale("log")
        else:
            ax.set_ylim(0.0, 1.08 * amax if amax > 0 else 1.0)
        ax.set_title(f"disk {disk}")
        if missing:
            note = textwrap.fill(f"no disk {disk} data, left out: " + "; ".join(missing), 40)
            ax.text(0.97, 0.95, note, transform=ax.transAxes, ha="right", va="top", fontsize=8, style="italic")
        ax.set_xlabel(figstyle.label("frequency", "Hz"))
        ax.set_ylabel(figstyle.label("x amplitude", "mm"))
    handles, names = axes[0].get_legend_handles_labels()
    for ax in axes[1:]:
        for h, nm in zip(*ax.get_legend_handles_labels()):
            if nm not in names:
                handles.append(h)
                names.append(nm)
    fig.legend(handles, names, loc="outside lower center", ncol=2, frameon=False)
    fig.suptitle(
        textwrap.fill(
            "Frequency response of the x displacement of disk "
            + " and disk ".join(str(d) for d in disks)
            + ", zero-actuation release: VP and FEA (cf. the paper's Fig. 14, Sec. 6.5)",
            100,
        )
    )
    return fig
