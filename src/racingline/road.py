"""The road in three dimensions: its orientation at each vertex of a track and the terms the
lap-time kernels take for it (issue 18; docs/model.md, "A 3-D road").

A car at speed v on a road of slope theta (uphill positive along the direction of travel) and
banking phi (left edge up positive), driving a ground-plane curvature kappa (per metre on the
ground) and the road's vertical curvature kappa_v (negative on a crest), has in the road's
frame (along the path, across it to the left, normal to the road), per unit mass:

- along: dv/dt = F_x - k_d v^2 - g sin(theta): a climb slows the car, a drop speeds it;
- across: F_y = v^2 (kappa cos^2(theta) cos(phi) + kappa_v sin(phi)) + g cos(theta) sin(phi),
  the lateral force the tyres give (a left turn banked with its outer edge up, phi < 0, asks
  less of them: banking's share of the cornering force);
- normal: N = g cos(theta) cos(phi) + v^2 (k_df + kappa_v cos(phi) - kappa cos^2(theta)
  sin(phi)), the load the grip scales with (2.13): a crest unloads the car, a dip and a banked
  turn load it;

and the path is 1 / cos(theta) longer than its ground projection. The kernels' friction
circle (2.15) and the car's envelope are read with these F_y and N (`kernels.road`).

The orientation is the road's at each station, from the centre line's heights and the
banking, smoothed over `smooth_m` (the data's heights are surveyed points: their second
differences are noise below a few metres); a line's own climb across a banked road is left
out (its offset moves it up and down the banking, which costs and returns the same energy
over a lap). A line's offsets are along the ground; `Track.bounds` gives them where the
road's widths (along its surface) project.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import gaussian_filter1d
from scipy.spatial import cKDTree

from .kernels import FLAT_ROAD, RD_ROWS
from .kernels.road import RD_C, RD_E, RD_GN, RD_GT, RD_GY, RD_KV, RD_S, RD_SEC
from .track import Track
from .vehicle import G

#: m: the Gaussian smoothing (standard deviation) of a track's heights and banking for its
#: orientation
ROAD_SMOOTH_M = 10.0


def smoothed(s_m: np.ndarray, z_m: np.ndarray, length_m: float, smooth_m: float,
             closed: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """The stations and the values smoothed over `smooth_m` (Gaussian, around the loop where
    closed), each padded by its neighbour at both ends (the loop's, or a mirrored step on an
    open line) for central differences."""
    s = np.asarray(s_m, dtype=np.float64)
    step = length_m / (len(s) if closed else max(len(s) - 1, 1))
    zs = gaussian_filter1d(np.asarray(z_m, dtype=np.float64), max(smooth_m / step, 1e-9),
                           mode="wrap" if closed else "nearest")
    if closed:
        sp = np.concatenate([s[-1:] - length_m, s, s[:1] + length_m])
        return sp, np.concatenate([zs[-1:], zs, zs[:1]])
    sp = np.concatenate([2 * s[:1] - s[1:2], s, 2 * s[-1:] - s[-2:-1]])
    return sp, np.concatenate([2 * zs[:1] - zs[1:2], zs, 2 * zs[-1:] - zs[-2:-1]])


def vertical_curvature(s_m: np.ndarray, z_m: np.ndarray, length_m: float, smooth_m: float,
                       closed: bool = True) -> np.ndarray:
    """The signed vertical curvature z'' / (1 + z'^2)^1.5 (1/m; negative on a crest) at each
    point at distances `s_m` (a loop of `length_m` where closed) with heights `z_m`, after a
    Gaussian smoothing over `smooth_m`."""
    sp, zp = smoothed(s_m, z_m, length_m, smooth_m, closed)
    h0 = sp[1:-1] - sp[:-2]
    h1 = sp[2:] - sp[1:-1]
    dz = (zp[2:] - zp[:-2]) / (h0 + h1)
    ddz = 2.0 * (zp[2:] * h0 - zp[1:-1] * (h0 + h1) + zp[:-2] * h1) / (h0 * h1 * (h0 + h1))
    return ddz / (1.0 + dz * dz) ** 1.5


def road_slope(s_m: np.ndarray, z_m: np.ndarray, length_m: float, smooth_m: float,
               closed: bool = True) -> np.ndarray:
    """The slope dz/ds (uphill positive) at each point at distances `s_m` with heights `z_m`,
    after a Gaussian smoothing over `smooth_m`."""
    sp, zp = smoothed(s_m, z_m, length_m, smooth_m, closed)
    return (zp[2:] - zp[:-2]) / (sp[2:] - sp[:-2])


@dataclass(frozen=True, eq=False)
class Road:
    """A 3-D road's orientation at each vertex: slope (rad, uphill positive), banking (rad,
    left edge up positive) and vertical curvature (1/m, negative on a crest)."""

    slope_rad: np.ndarray
    banking_rad: np.ndarray
    vertical_curvature_1pm: np.ndarray

    @property
    def n(self) -> int:
        return len(self.slope_rad)

    def rows(self) -> np.ndarray:
        """The kernels' road argument (`kernels.road`: RD_ROWS x n)."""
        th, ph, kv = self.slope_rad, self.banking_rad, self.vertical_curvature_1pm
        ct, cp, sp = np.cos(th), np.cos(ph), np.sin(ph)
        r = np.empty((RD_ROWS, self.n))
        r[RD_GN] = G * ct * cp
        r[RD_KV] = kv * cp
        r[RD_GY] = G * ct * sp
        r[RD_GT] = G * np.sin(th)
        r[RD_C] = ct * ct * cp
        r[RD_S] = ct * ct * sp
        r[RD_E] = kv * sp
        r[RD_SEC] = 1.0 / ct
        return r


def road_of(track: Track, smooth_m: float = ROAD_SMOOTH_M) -> Road | None:
    """The road's orientation at each of `track`'s vertices (None for a flat track): the
    slope and vertical curvature of the centre line's heights along its stations, and the
    banking, each smoothed over `smooth_m`."""
    if not track.is_3d:
        return None
    n, s, length = track.n, track.s_m, track.length_m
    closed = track.closed
    if track.z_m is None:
        slope = np.zeros(n)
        kv = np.zeros(n)
    else:
        slope = np.arctan(road_slope(s, track.z_m, length, smooth_m, closed))
        kv = vertical_curvature(s, track.z_m, length, smooth_m, closed)
    if track.banking_rad is None:
        bank = np.zeros(n)
    else:
        bank = smoothed(s, track.banking_rad, length, smooth_m, closed)[1][1:-1]
    return Road(slope, bank, kv)


def road_rows(track: Track, smooth_m: float = ROAD_SMOOTH_M) -> np.ndarray:
    """The kernels' road argument for `track`: `Road.rows` of `road_of`, or `FLAT_ROAD`."""
    road = road_of(track, smooth_m)
    return FLAT_ROAD if road is None else road.rows()


def road_at(track: Track, points: np.ndarray, smooth_m: float = ROAD_SMOOTH_M) -> Road | None:
    """The road under a line's points (None for a flat track): its vertices' orientation
    (`road_of`) where the line has one point per vertex (on their normals), else each point's
    nearest vertex's."""
    road = road_of(track, smooth_m)
    p = np.asarray(points, dtype=np.float64)
    if road is None or len(p) == track.n:
        return road
    idx = cKDTree(track.xy).query(p)[1]
    return Road(road.slope_rad[idx], road.banking_rad[idx], road.vertical_curvature_1pm[idx])
