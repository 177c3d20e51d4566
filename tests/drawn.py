"""What a Matplotlib figure drew, read back for the figure tests (``from drawn import legend_texts``); the figures
themselves come from conftest's ``keep_figures``."""

from __future__ import annotations

from matplotlib.axes import Axes


def legend_texts(ax: Axes) -> list[str]:
    """The texts of ``ax``'s legend, in order (AssertionError if it has none)."""
    legend = ax.get_legend()
    assert legend is not None, "the axes have no legend"
    return [t.get_text() for t in legend.get_texts()]
