"""Figures of a drive: drive.png and an animation (drive.gif); its files are runfolder's."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..runfolder import atomic_path  # noqa: E402
from ..sim.drive import DriveResult  # noqa: E402
from ..track import Track  # noqa: E402


def _edges(track: Track) -> tuple[np.ndarray, np.ndarray]:
    nrm = track.normals
    left = track.xy + track.width_left_m[:, None] * nrm
    right = track.xy - track.width_right_m[:, None] * nrm
    return np.vstack([left, left[:1]]), np.vstack([right, right[:1]])


def plot_drive(path: str | Path, track: Track, result: DriveResult, title: str = "") -> None:
    """drive.png: the driven path over the planned line on the map, and driven against
    planned speed over distance (the last completed lap, else the whole run)."""
    tele = result.telemetry
    laps = tele["lap"]
    done = len(result.lap_times_s)
    sel = laps == done - 1 if done >= 1 else np.ones(len(laps), dtype=bool)
    fig, (ax_map, ax_v) = plt.subplots(1, 2, figsize=(15, 6),
                                       gridspec_kw={"width_ratios": [1.1, 1]})
    for edge in _edges(track):
        ax_map.plot(*edge.T, color="0.35", lw=0.8)
    line = np.vstack([result.line_xy, result.line_xy[:1]])
    ax_map.plot(*line.T, color="tab:blue", lw=1.0, label="planned line")
    ax_map.plot(tele["x_m"], tele["y_m"], color="tab:red", lw=0.8, alpha=0.8,
                label="driven path")
    off = tele["off_track_m"] > 0
    if off.any():
        ax_map.scatter(tele["x_m"][off], tele["y_m"][off], s=4, color="black", zorder=3,
                       label="off track")
    ax_map.set_aspect("equal")
    ax_map.set_xlabel("x (m)")
    ax_map.set_ylabel("y (m)")
    ax_map.legend(loc="best", fontsize=8)
    s_line = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(line, axis=0).T))])
    v_line = np.append(result.line_v_mps, result.line_v_mps[0])
    ax_v.plot(s_line, v_line * 3.6, color="tab:blue", lw=1.0,
              label=f"planned ({result.predicted_lap_s:.2f} s)")
    lap_txt = f" (lap {done}: {result.lap_times_s[-1]:.2f} s)" if done else ""
    ax_v.plot(tele["s_m"][sel], tele["v_mps"][sel] * 3.6, color="tab:red", lw=0.8,
              label="driven" + lap_txt)
    ax_v.set_xlabel("distance along the line (m)")
    ax_v.set_ylabel("speed (km/h)")
    ax_v.grid(alpha=0.3)
    ax_v.legend(loc="best", fontsize=8)
    status = "completed" if result.completed else f"not completed: {result.status}"
    fig.suptitle(f"{title}  ({result.driver} driver, {status}, max off track "
                 f"{result.max_off_track_m:.2f} m)")
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)


def write_video(path: str | Path, track: Track, result: DriveResult, fps: int = 20,
                speedup: float = 4.0, width_px: int = 640,
                progress: Callable[[int, int], None] | None = None) -> None:
    """An animated GIF of the car (a rectangle of its width) on the track, `speedup` times
    real time, drawn with matplotlib's Pillow writer; `progress(frame, frames)` is called as
    each frame is drawn (it takes about as long as the drive: a bar for the CLI)."""
    from matplotlib.animation import FuncAnimation, PillowWriter

    tele = result.telemetry
    t = tele["t_s"]
    frames = np.arange(0.0, t[-1], speedup / fps)
    idx = np.searchsorted(t, frames).clip(0, len(t) - 1)
    fig, ax = plt.subplots(figsize=(width_px / 80, width_px / 80), dpi=80)
    for edge in _edges(track):
        ax.plot(*edge.T, color="0.35", lw=0.8)
    line = np.vstack([result.line_xy, result.line_xy[:1]])
    ax.plot(*line.T, color="tab:blue", lw=0.6)
    trail, = ax.plot([], [], color="tab:red", lw=1.0)
    car, = ax.plot([], [], color="black", lw=2.0)
    label = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", fontsize=9)
    ax.set_aspect("equal")
    ax.set_axis_off()
    length, width = 4.5, 2.0

    def draw(k: int):
        i = idx[k]
        x, y, yaw = tele["x_m"][i], tele["y_m"][i], tele["yaw_rad"][i]
        c, s = np.cos(yaw), np.sin(yaw)
        box = np.array([[length / 2, width / 2], [-length / 2, width / 2],
                        [-length / 2, -width / 2], [length / 2, -width / 2],
                        [length / 2, width / 2]])
        car.set_data(x + box[:, 0] * c - box[:, 1] * s, y + box[:, 0] * s + box[:, 1] * c)
        j0 = max(0, i - 300)
        trail.set_data(tele["x_m"][j0:i + 1], tele["y_m"][j0:i + 1])
        label.set_text(f"t {t[i]:6.1f} s  lap {tele['lap'][i] + 1}  "
                       f"{tele['v_mps'][i] * 3.6:5.0f} km/h  gear {tele['gear'][i]}")
        return car, trail, label

    anim = FuncAnimation(fig, draw, frames=len(frames), blit=True)
    try:
        with atomic_path(path) as tmp:
            anim.save(str(tmp), writer=PillowWriter(fps=fps), progress_callback=progress)
    finally:
        plt.close(fig)
