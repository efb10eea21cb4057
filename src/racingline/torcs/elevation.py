"""The road's heights in the TORCS plans' speed profile: crests and dips, from TORCS's track.

The core's 3-D road (`racingline.road`: its vertical curvature and slope, used here) times a
line on a track's own heights and banking; the TORCS plans keep this profile of TORCS's heights
under the line itself (TORCS's road is linear across between its edges) with the crest caps
below, as their races were benched. Over a road of vertical curvature kappa_z (1/m, negative on
a crest) a car at speed v presses on the road with g + kappa_z v^2 per unit mass, besides its
downforce: the load of 2.15-2.17 becomes g + (k_df + kappa_z) v^2 (`road_profile`), so a corner
on a crest is slower and one in a dip faster, and on a straight crest the speed stays below
take-off, v^2 < g / -(k_df + kappa_z). The heights are smoothed over GRIP_SMOOTH_M for this: a
car does not corner on each instant's load (its suspension filters short bumps, and a grip
short for a few tenths of a second drifts it a little wide instead of off its corner), and
TORCS's road bends up and down at its segments' joints (its heights are linear along a
segment), so the curvature of the heights at a point is not the load the car corners with (on
e-track-4's crest at 1.7 km car1-ow1 holds 76.5 m/s where 5 m of smoothing had the plan slow to
66; the lengths tried are in bench/README).

On top of it, the caps (`crest_caps`): on g-track-3's jump a car that takes off lands with
its suspension fully compressed, which simuv2 counts as damage, and a dip's load can bottom
a suspension out too, so the speed is capped where a crest would take most of the car's
weight or a dip add too much load, from the heights smoothed over only SMOOTH_M (TORCS's
wheels follow the road at their contact points, so a short sharp crest launches the car
too). Each cap holds over CAP_HOLD_M before and after its point: over a row of kinks (the
climbing S of ole-road-1 at 3.4-3.55 km, one every 10-20 m) the speed would otherwise saw
between the caps, braking and driving on a road that keeps the car light, and car1-ow1
left the road there at every grip of its calibration (the hold lengths tried are in
bench/README). The profile is the lap-time kernels' own flying lap
(`racingline.kernels.speed_profile`, 2.15-2.17) with the road's load per unit mass and the
caps as each vertex's speed cap: one discretisation with `laptime`.

The heights come from TORCS's track (RtTrackHeightL at the road's right and left edges,
`tracks.export_track`; the road is flat across between them, so a line's heights follow from
its offset, `line_heights`); the curvature is taken along the line's own arc length.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import minimum_filter1d

from .. import road
from ..kernels import geometry, road_lengths, road_load, segment_times, speed_profile
from ..laptime import MODE_ID, model_table, mu_array, vehicle_args
from ..track import Track
from ..vehicle import G, Vehicle

CREST_SHARE = 0.8  # of g, the most of the car's weight a crest may take away
DIP_SHARE = 0.8  # of g, the most load a dip may add (beyond it the suspension bottoms out)
SMOOTH_M = 2.0  # m: the heights' Gaussian smoothing (standard deviation) for the caps
GRIP_SMOOTH_M = 20.0  # m: and for the load the road's curvature adds (what the car corners on)
SLOPE_SMOOTH_M = 5.0  # m: and for the road's slope (`road_slope`)
CAP_HOLD_M = 15.0  # m: each cap held this far before and after its point


def line_heights(track: Track, points: np.ndarray, z_m: np.ndarray) -> np.ndarray:
    """The road's height (m) at each point of a line whose point i is on vertex i's normal,
    from the heights `z_m` at `track`'s vertices: one per vertex (the road level across), as
    given; or the right and left edges' (an (n, 2) array, `tracks.track_heights`), linear
    across between them (TORCS's road surface), at the point's offset. On a cambered road a
    line at one edge climbs and crests unlike the centre: e-track-4's crest at 1.7 km is
    -2.0/km at the right edge and -1.5/km at the left."""
    z = np.asarray(z_m, dtype=np.float64)
    if z.ndim == 1:
        return z
    offset = np.einsum("ij,ij->i", np.asarray(points, dtype=np.float64) - track.xy,
                       track.normals)
    share = np.clip((offset + track.width_right_m) / track.width_m, 0.0, 1.0)
    return z[:, 0] + share * (z[:, 1] - z[:, 0])


def centre_heights(z_m: np.ndarray) -> np.ndarray:
    """The heights on the centre line from `line_heights`'s `z_m` (either form)."""
    z = np.asarray(z_m, dtype=np.float64)
    return z if z.ndim == 1 else z.mean(axis=1)


def vertical_curvature(s_m: np.ndarray, z_m: np.ndarray, length_m: float,
                       smooth_m: float = SMOOTH_M) -> np.ndarray:
    """The core's vertical curvature (`racingline.road.vertical_curvature`, negative on a
    crest) of a closed loop's heights, at TORCS's smoothing for the caps by default."""
    return road.vertical_curvature(s_m, z_m, length_m, smooth_m)


def road_slope(s_m: np.ndarray, z_m: np.ndarray, length_m: float,
               smooth_m: float = SLOPE_SMOOTH_M) -> np.ndarray:
    """The core's slope dz/ds (`racingline.road.road_slope`, uphill positive) of a closed
    loop's heights, at TORCS's smoothing for the slope by default."""
    return road.road_slope(s_m, z_m, length_m, smooth_m)


def crest_caps(kappa_z: np.ndarray, k_downforce: float = 0.0, share: float = CREST_SHARE,
               dip_share: float = DIP_SHARE) -> np.ndarray:
    """The speed cap (m/s, inf where none) at each point of vertical curvature `kappa_z`: on a
    crest (kappa_z < 0) the car keeps (1 - share) of its weight, g + (k_df + kappa_z) v^2 >=
    (1 - share) g with its downforce k_df (per unit mass and v^2); in a dip the road adds at
    most dip_share g beyond what the downforce adds, (kappa_z - k_df) v^2 <= dip_share g (a
    car's suspension is sprung for its own downforce: ole-road-1's dip bottoms car1-trb1 out
    at 1.1 g, while car1-ow1, with twice its downforce, takes g-track-2's 1.9 g dips)."""
    kz = np.asarray(kappa_z, dtype=np.float64)
    lift = np.maximum(-kz - k_downforce, 0.0)
    dip = np.maximum(kz - k_downforce, 0.0)
    with np.errstate(divide="ignore", over="ignore"):  # no lift, no dip: no cap (inf)
        return np.minimum(np.sqrt(share * G / lift), np.sqrt(dip_share * G / dip))


def road_profile(points: np.ndarray, z_m: np.ndarray, vehicle: Vehicle,
                 mu_scale: np.ndarray | None = None, caps: bool = True,
                 share: float = CREST_SHARE, dip_share: float = DIP_SHARE,
                 cap_mps: np.ndarray | None = None, model: str = "point-mass",
                 banking_rad: np.ndarray | None = None) -> tuple[np.ndarray, float]:
    """The closed line's speed profile for `vehicle` (on `mu_scale`) on the core's 3-D road
    (`racingline.road`) under its points: the slope of the heights `z_m` at the points
    (smoothed over SLOPE_SMOOTH_M: gravity along the path), the banking `banking_rad` at
    them (None: level across; smoothed over the core's ROAD_SMOOTH_M: its share of the
    cornering force and its load) and the vertical curvature kappa_z of the heights
    (smoothed over GRIP_SMOOTH_M), which adds to the load as the downforce does, g + (k_df +
    kappa_z) v^2 in the grip of 2.15-2.17 (less on a crest, more in a dip; on a straight crest
    the speed is held below take-off); with `caps` the speed is also capped on crests and
    dips (`crest_caps`); `cap_mps` (m/s at each point, inf for none) caps it further (the
    spots a test lap was knocked at). `model`: the lap-time model (`laptime.MODELS`; the
    car's envelope is read at the road's load). Returns the speeds and the lap time (5.5)."""
    p = np.ascontiguousarray(points, dtype=np.float64)
    n = len(p)
    k = np.empty(n)
    d = np.empty(n)
    geometry(p, True, k, d)
    s = np.concatenate([[0.0], np.cumsum(d[:-1])])
    length = float(d.sum())
    kdf, kd, pm = vehicle_args(vehicle)
    mu = mu_array(vehicle, n, mu_scale)
    bank = np.zeros(n) if banking_rad is None else road.smoothed(
        s, np.asarray(banking_rad, dtype=np.float64), length, road.ROAD_SMOOTH_M)[1][1:-1]
    rows = road.Road(np.arctan(road_slope(s, z_m, length)), bank,
                     vertical_curvature(s, z_m, length, GRIP_SMOOTH_M)).rows()
    d = road_lengths(d, rows)
    g_n, k_n, cap2 = road_load(n, kdf, rows)
    if caps:
        bumps = crest_caps(vertical_curvature(s, z_m, length), kdf, share, dip_share) ** 2
        if CAP_HOLD_M > 0.0:
            reach = int(round(CAP_HOLD_M / (length / n)))
            bumps = minimum_filter1d(bumps, 2 * reach + 1, mode="wrap")
        cap2 = np.minimum(cap2, bumps)
    if cap_mps is not None:
        cap2 = np.minimum(cap2, np.asarray(cap_mps, dtype=np.float64) ** 2)
    v2, vlim2, t = np.empty(n), np.empty(n), np.empty(n)
    mode = MODE_ID["flying"]
    end2 = speed_profile(k, d, mu, g_n, k_n, cap2, kd, pm, mode, v2, vlim2, t,
                         np.empty((4, n)), model_table(vehicle, model), rows)
    return np.sqrt(v2), float(segment_times(v2, d, mode, end2, t))
