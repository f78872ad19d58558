"""Animations of runs: MP4 (imageio-ffmpeg) or GIF (Pillow), heads coloured in the plane of the slope."""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from ..analysis import heads
from ..analysis.runs import load_trajectory
from ..progress import track
from .kit import default_behind, display_coordinates, draw_particles, draw_slope, label_axes, length_scale, new_figure, particle_colours, time_label

__all__ = ["render_movie", "render_cloud_movie", "encode_movie", "make_movie"]


def _head_mask(positions: np.ndarray, radii: np.ndarray) -> np.ndarray:
    from ..analysis.clouds import find_heads_3d

    mask = np.zeros(len(positions), dtype=bool)
    for h in find_heads_3d(positions, radii):
        mask[h.members] = True
    return mask


def render_movie(
    times: ArrayLike,
    positions: ArrayLike,
    radii: ArrayLike,
    path: str | Path,
    *,
    plane: str = "xy",
    a_p: float | None = None,
    heads: Iterable[ArrayLike] | None = None,
    fps: int = 10,
    behind: float | None = None,
    dpi: int = 100,
    size: tuple[float, float] = (6.4, 4.8),
    progress: bool = False,
) -> Path:
    """Animate frames ``positions`` (F, N, 2) [a_p] at ``times`` [s]: MP4 through imageio-ffmpeg for
    ``.mp4``, GIF through Pillow for ``.gif``.  The view follows the front: it spans ``behind`` a_p
    behind the forefront (default: 1.2 times the initial extent) and the lateral range of all frames.
    ``heads`` gives a bool mask per frame to colour head particles (none at t = 0, :func:`~.kit.particle_colours`);
    ``progress`` shows the frames drawn."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    t = np.asarray(times, float)
    frames = np.asarray(positions, float)
    r = np.asarray(radii, float)
    if frames.ndim != 3 or len(frames) != len(t):
        raise ValueError(f"need positions of shape (F, N, 2) for {len(t)} times, got {frames.shape}")
    scale, unit = length_scale(a_p)
    if behind is None:
        behind = default_behind(frames[0])
    lat_lo = float((frames[:, :, 1] - r).min()) - 2
    lat_hi = float((frames[:, :, 1] + r).max()) + 2
    if plane == "xz":
        lat_lo = 0.0
        lat_hi = min(lat_hi, float((frames[0, :, 1] + r).max()) * 1.2 + 2)
    masks = list(heads) if heads is not None else [None] * len(t)
    fig = new_figure(*size, dpi=dpi)
    canvas = fig.canvas
    images = []
    for k in track(range(len(t)), "drawing frames", enabled=progress):
        fig.clear()
        ax = fig.add_subplot()
        pos = frames[k]
        xf = pos[:, 0].max()
        keep = pos[:, 0] >= xf - behind - 2
        m = masks[k]
        col = list(particle_colours(len(pos), m, float(t[k]))[keep])
        draw_particles(ax, display_coordinates(pos[keep], plane), r[keep], col, scale=scale, linewidth=0.15)
        draw_slope(ax, plane)
        if plane == "xy":
            ax.set_xlim(lat_lo * scale, lat_hi * scale)
            ax.set_ylim((xf + 4) * scale, (xf - behind) * scale)
        else:
            ax.set_xlim((xf - behind) * scale, (xf + 4) * scale)
            ax.set_ylim(lat_lo * scale, lat_hi * scale)
        ax.set_aspect("equal")
        label_axes(ax, plane, unit)
        ax.set_title(time_label(float(t[k])), fontsize=10)
        canvas.draw()
        images.append(np.asarray(canvas.buffer_rgba())[:, :, :3].copy())
    return encode_movie(images, path, fps)


def encode_movie(images: list[np.ndarray], path: str | Path, fps: int) -> Path:
    """Write RGB frames (H, W, 3) as an MP4 (imageio-ffmpeg, H.264) or, for ``.gif``, a GIF (Pillow)."""
    path = Path(path)
    if path.suffix.lower() == ".gif":
        from PIL import Image

        pil = [Image.fromarray(im) for im in images]
        pil[0].save(path, save_all=True, append_images=pil[1:], duration=int(1000 / fps), loop=0)
    else:
        import imageio_ffmpeg

        h, w = images[0].shape[:2]
        h2, w2 = h - h % 2, w - w % 2  # yuv420p needs even sizes
        writer = imageio_ffmpeg.write_frames(str(path), (w2, h2), fps=fps, codec="libx264", pix_fmt_out="yuv420p", macro_block_size=1, quality=7)
        writer.send(None)
        for im in images:
            writer.send(np.ascontiguousarray(im[:h2, :w2]))
        writer.close()
    return path


def render_cloud_movie(
    times: ArrayLike,
    positions: ArrayLike,
    radii: ArrayLike,
    path: str | Path,
    *,
    a_p: float | None = None,
    heads: Iterable[ArrayLike] | None = None,
    fps: int = 10,
    dpi: int = 100,
    size: tuple[float, float] = (7.0, 4.8),
    progress: bool = False,
) -> Path:
    """Animate a 3D cloud (frames (F, N, 3) [a_p] at ``times`` [s]) as 3D scatter plots that follow the
    front; ``progress`` shows the frames drawn."""
    from .clouds import draw_cloud

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    t = np.asarray(times, float)
    frames = np.asarray(positions, float)
    masks = list(heads) if heads is not None else [None] * len(t)
    fig = new_figure(*size, dpi=dpi)
    canvas = fig.canvas
    images = []
    for k in track(range(len(t)), "drawing frames", enabled=progress):
        fig.clear()
        ax = fig.add_subplot(projection="3d")
        draw_cloud(ax, frames[k], radii, heads=masks[k], a_p=a_p, time=float(t[k]))
        ax.set_title(time_label(float(t[k])), fontsize=10)
        canvas.draw()
        images.append(np.asarray(canvas.buffer_rgba())[:, :, :3].copy())
    return encode_movie(images, path, fps)


def make_movie(run_dir, path: str | os.PathLike, *, fps: int = 10, max_frames: int = 200, color_heads: bool = True, progress: bool = False) -> Path:
    """Animate one run (a folder, or a Trajectory) into ``path`` (.mp4 or .gif); heads coloured in the
    plane of the slope and in 3D (3D scatter plots for the clouds of plane "xyz", and without heads for
    the falling cloud, plane "free"); ``progress`` shows
    the heads found and the frames drawn."""
    traj, _ = load_trajectory(run_dir)
    n = len(traj.frames)
    take = np.unique(np.linspace(0, n - 1, min(n, max_frames)).round().astype(int))
    pos = np.stack([traj.frames[k].positions for k in take])
    masks = None
    times = np.asarray(traj.times)[take]
    if traj.config.plane in ("xyz", "free"):
        if color_heads and traj.config.plane == "xyz":
            masks = [_head_mask(p, traj.config.radii) for p in track(pos, "finding heads", enabled=progress)]
        return render_cloud_movie(times, pos, traj.config.radii, path, heads=masks, fps=fps, a_p=float(traj.params.a_p), progress=progress)
    if color_heads and traj.config.plane == "xy":
        masks = [heads.find_heads(p).in_head for p in track(pos, "finding heads", enabled=progress)]
    return render_movie(
        np.asarray(traj.times)[take],
        pos,
        traj.config.radii,
        path,
        plane=traj.config.plane,
        heads=masks,
        fps=fps,
        behind=default_behind(traj.frames[0].positions),
        a_p=float(traj.params.a_p),
        progress=progress,
    )
