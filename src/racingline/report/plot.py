"""plot.png: the track's edges with the line coloured by speed, and speed against distance;
on a 3-D track also the road's height and banking along the lap."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402

from ..laptime import LapResult  # noqa: E402
from ..road import road_of  # noqa: E402
from ..runfolder import atomic_path  # noqa: E402
from ..track import Track  # noqa: E402


def plot_line(path: str | Path, track: Track, points: np.ndarray, lap: LapResult,
              title: str = "") -> None:
    """Save a figure: map (edges, line by speed) and the speed profile, and under it, on a
    3-D track, the road's height and banking against the distance along the centre line."""
    nrm = track.normals
    left = track.xy + track.width_left_m[:, None] * nrm
    right = track.xy - track.width_right_m[:, None] * nrm
    loop = (lambda a: np.vstack([a, a[:1]])) if track.closed else (lambda a: a)
    road = road_of(track)
    if road is None:
        fig, (ax_map, ax_v) = plt.subplots(1, 2, figsize=(14, 6),
                                           gridspec_kw={"width_ratios": [1.2, 1]})
    else:
        fig = plt.figure(figsize=(14, 8))
        grid = fig.add_gridspec(2, 2, width_ratios=[1.2, 1], height_ratios=[1.6, 1])
        ax_map = fig.add_subplot(grid[:, 0])
        ax_v = fig.add_subplot(grid[0, 1])
        _road_panel(fig.add_subplot(grid[1, 1]), track, np.degrees(road.banking_rad))
    for edge in (left, right):
        ax_map.plot(*loop(edge).T, color="0.35", lw=0.8)
    ax_map.plot(*loop(track.xy).T, color="0.7", lw=0.5, ls="--")
    pts = loop(points)
    v_kmh = lap.v_mps * 3.6
    seg = np.stack([pts[:-1], pts[1:]], axis=1)
    vseg = (v_kmh + np.roll(v_kmh, -1))[: len(seg)] / 2.0
    lc = LineCollection(seg, cmap="turbo", linewidths=2.0)
    lc.set_array(vseg)
    ax_map.add_collection(lc)
    ax_map.plot(*points[0], "k>", ms=8)
    fig.colorbar(lc, ax=ax_map, label="speed (km/h)", shrink=0.8)
    ax_map.set_aspect("equal")
    ax_map.autoscale()
    ax_map.set_xlabel("x (m)")
    ax_map.set_ylabel("y (m)")
    ax_v.plot(lap.s_m, v_kmh, color="tab:blue")
    ax_v.set_xlabel("distance along the line (m)")
    ax_v.set_ylabel("speed (km/h)")
    ax_v.grid(alpha=0.3)
    ax_v.set_title(f"lap {lap.time_s:.3f} s, {lap.length_m:.0f} m, "
                   f"top {lap.v_max_mps * 3.6:.0f} km/h")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)


def _road_panel(ax, track: Track, banking_deg: np.ndarray) -> None:
    """The centre line's height (left axis) and the road's banking (right axis, as the model
    reads it: smoothed, positive with the left edge up) against the distance along it."""
    s = track.s_m
    if track.z_m is not None:
        ax.plot(s, track.z_m - track.z_m.min(), color="tab:green")
    else:
        ax.text(0.02, 0.9, "no heights in the track file (level)", transform=ax.transAxes,
                color="tab:green")
    ax.set_ylabel("height above the lowest point (m)", color="tab:green")
    ax.set_xlabel("distance along the centre line (m)")
    ax.grid(alpha=0.3)
    twin = ax.twinx()
    twin.plot(s, banking_deg, color="tab:purple")
    twin.set_ylabel("banking (deg, left edge up +)", color="tab:purple")
