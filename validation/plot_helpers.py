"""Helpers shared by the study charts (:mod:`validation.plots`): axes in the suite's style
(:mod:`validation.figstyle`), model names and series styles."""

from __future__ import annotations

from . import figstyle

_FAMILY_STYLE = {
    "vp": ("C0", "o"),
    "vp-paper": ("C1", "s"),
    "beam-sliding": ("C2", "^"),
    "beam-smeared": ("C3", "v"),
    "solid": ("C4", "D"),
}


def _axes(ax, figsize=(6.4, 4.2)):
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    if ax is None:
        fig, ax = plt.subplots(figsize=figsize, constrained_layout=True)
        return fig, ax
    return ax.figure, ax


def save(fig, path) -> str:
    """Save at the suite's resolution (:func:`validation.figstyle.save`)."""
    return figstyle.save(fig, path)


def _style_axes(ax, figsize=(6.4, 4.2)):
    """(fig, ax) in the suite's style (:mod:`validation.figstyle`); ``ax`` reused when given."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    if ax is None:
        return figstyle.figure(width_in=figsize[0], height_in=figsize[1])
    figstyle.apply()
    return ax.figure, ax


def _vp_paper_model(mu=None) -> str:
    """The name of the stability study's model: VP static, the paper's contact, the suite's mu."""
    if mu is None:
        from validation.cases import PAPER_MU_ESTIMATE as mu
    return f"VP static (paper contact, mu = {mu:g})"


def _series(i: int) -> dict:
    """:func:`figstyle.series` without the failed marker "X" (kept for failed points)."""
    st = dict(figstyle.series(i))
    if st["marker"] == "X":
        st["marker"] = "p"
    return st


_QUANTITY_NAMES = {
    "f1_hz": ("first bending frequency f1", "Hz"),
    "f2_hz": ("second bending frequency f2", "Hz"),
    "f3_hz": ("third bending frequency f3", "Hz"),
    "tip_sag_mm": ("tip sag", "mm"),
}
