"""Animations of planar motions (x–z plane) as GIF, and MP4 where ffmpeg exists."""
from __future__ import annotations

from pathlib import Path

import numpy as np


def frame_indices(t: np.ndarray, fps: float, max_frames: int) -> np.ndarray:
    """Sample indices of ``t`` at ``fps`` frames per second of motion, at most max_frames."""
    t = np.asarray(t, float)
    if t.size < 2:
        return np.zeros(1, dtype=int)
    n = int(min(max_frames, max(2, np.ceil((t[-1] - t[0]) * fps) + 1)))
    targets = np.linspace(t[0], t[-1], n)
    return np.unique(np.clip(np.searchsorted(t, targets), 0, t.size - 1))


def animate(system, t, q, path: str | Path, *, fps: float = 20.0, max_frames: int = 120,
            mp4: bool = True) -> list[Path]:
    """Write ``path`` (a .gif) showing the system along (t, q); also .mp4 with ffmpeg.

    Returns the files written. The view is fixed to the extent of the whole motion.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from matplotlib import animation

    from .model_plot import draw_model

    t, q = np.asarray(t, float), np.asarray(q, float)
    if q.ndim != 2 or q.shape[0] != t.size or q.shape[1] != system.nq:
        from ..errors import DimensionError

        raise DimensionError(f"animation needs q of shape ({t.size}, {system.nq}), "
                             f"got {q.shape}")
    idx = frame_indices(t, fps, max_frames)
    fig, ax = plt.subplots(figsize=(6, 4.5))
    extents = []
    for k in (idx[0], idx[len(idx) // 2], idx[-1]):
        draw_model(system, q[k], ax=ax)
        extents.append((ax.get_xlim(), ax.get_ylim()))
        ax.clear()
    xlim = (min(e[0][0] for e in extents), max(e[0][1] for e in extents))
    ylim = (min(e[1][0] for e in extents), max(e[1][1] for e in extents))

    def draw(k):
        # the last frame's artists removed, the axes (and their ticks) kept: ax.clear()
        # rebuilt every tick of every frame
        for artist in (*ax.lines, *ax.patches, *ax.collections, *ax.texts, *ax.images):
            artist.remove()
        draw_model(system, q[idx[k]], ax=ax)
        ax.set_xlim(*xlim)
        ax.set_ylim(*ylim)
        ax.set_title(f"{system.name}   t = {t[idx[k]]:.2f} s")
        return []

    path = Path(path).with_suffix(".gif")
    written = [path]
    # each frame drawn once and grabbed: Animation.save also redraws the canvas after
    # every frame (draw_idle) before the writer's savefig draws it again (measured on the
    # Spring Flamingo walk's 39 frames: 8.3 s → 7.5 s CPU, the same GIF byte for byte)
    writer = animation.PillowWriter(fps=fps)
    dpi = matplotlib.rcParams["savefig.dpi"]
    with writer.saving(fig, path, fig.dpi if dpi == "figure" else dpi):
        for k in range(len(idx)):
            draw(k)
            writer.grab_frame()
    if mp4 and animation.writers.is_available("ffmpeg"):
        anim = animation.FuncAnimation(fig, draw, frames=len(idx), blit=False)
        mp4_path = path.with_suffix(".mp4")
        anim.save(mp4_path, writer=animation.FFMpegWriter(fps=fps))
        written.append(mp4_path)
    plt.close(fig)
    return written
