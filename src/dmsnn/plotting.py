"""Stand-alone Matplotlib figures, saved atomically: the helpers every figure shares (each experiment's plots in its
module, the network figures several draw in :mod:`dmsnn.experiments.network_figures`, the neuron analysis plots in
:mod:`dmsnn.tuning.plots`).

No pyplot and no global state: each figure has its own Agg canvas, so figures can be drawn from worker
processes and threads alike. Also the GIF of a run's frames (:func:`save_gif`, through Pillow).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from PIL import Image

from .outputs import atomic_write

DPI = 120
LINESTYLES = ("-", ":", "--", "-.")  # the line styles that tell apart the series of one plot, in order


def new_figure(width_in: float, height_in: float) -> Figure:
    """A stand-alone Agg figure (no pyplot state), size in inches."""
    fig = Figure(figsize=(width_in, height_in), dpi=DPI)
    FigureCanvasAgg(fig)
    return fig


def save_figure(fig: Figure, out: Path | str) -> Path:
    """Save ``fig`` as PNG (dpi 120) to ``out`` atomically and release it; returns the path."""
    try:
        return atomic_write(out, lambda fh: fig.savefig(fh, format="png", dpi=DPI))
    finally:
        fig.clear()


def save_gif(frames: Sequence[np.ndarray], out: Path | str, frame_ms: int = 100, hold_ms: int = 1000) -> Path:
    """Save RGB frames (H, W, 3) uint8 as a looping GIF to ``out`` atomically, ``frame_ms`` each and the last held
    ``hold_ms``; returns the path."""
    images = [Image.fromarray(f) for f in frames]
    durations = [frame_ms] * (len(images) - 1) + [hold_ms]
    return atomic_write(
        out,
        lambda fh: images[0].save(
            fh, format="GIF", save_all=True, append_images=images[1:], duration=durations, loop=0, optimize=True
        ),
    )
