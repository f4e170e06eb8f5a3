"""Matplotlib without a display, and the one line-plot shape the runs share."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path


def pyplot():
    """matplotlib.pyplot on the Agg backend (files only; never needs a display)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def line_plot(
    path: Path,
    series: Sequence[tuple[Sequence[float], Sequence[float], str]],
    xlabel: str,
    ylabel: str,
    title: str = "",
    hline: tuple[float, str] | None = None,
    logy: bool = False,
    ylim: tuple[float, float] | None = None,
) -> Path:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 3.5))
    for x, y, label in series:
        ax.plot(x, y, marker="o" if len(x) < 20 else None, label=label)
    if hline is not None:
        ax.axhline(hline[0], color="k", ls="--", lw=1, label=hline[1])
    if logy:
        ax.set_yscale("log")
    if ylim:
        ax.set_ylim(*ylim)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_gif(frames, path: Path, fps: int = 10, scale: int = 1) -> Path:
    """uint8 frames (T, H, W[, 3]) as a looping GIF, each pixel `scale` x `scale`."""
    import imageio.v3 as iio

    big = frames.repeat(scale, axis=1).repeat(scale, axis=2) if scale > 1 else frames
    iio.imwrite(path, big, duration=1000 / fps, loop=0)
    return path
