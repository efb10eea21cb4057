"""Lap-time estimate (thesis 2.4-2.6, 3.2, 5.3): the speed profile of a line and its time.

Exactly one discretisation, the kernels' (`racingline.kernels`: curvature 5.7, the grip 2.13,
the forward and backward passes 2.15-2.17, 3.3, the time 5.5-5.6), so that every part of the
project gives one figure for one line.

Modes: "flying" (the periodic profile of a lap driven after itself), "standing" (at rest at
point 0, the thesis's first lap; the clock stops back at point 0) and "open" (a
point-to-point stage from rest; no wrap-around).

Models: "point-mass", the thesis's (one friction circle mu (g + k_df v^2), constant power), and
"car", the car's own (`envelope.car_envelope`: the g-g-V envelope of its `[dynamics]`, with
load transfer, the driven axle, the brake balance and the gearbox). Both run through the same
passes and the same time sum.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from .envelope import car_envelope
from .errors import InputError
from .kernels import FLAT_ROAD, geometry, road_lengths, road_load, speed_profile
from .road import Road
from .vehicle import Vehicle

MODES = ("flying", "standing", "open")
#: the lap-time models: the thesis's point mass and the car's own envelope
MODELS = ("point-mass", "car")
POINT_MASS = np.zeros(0)  # the kernels' envelope argument for the point mass: none
#: the kernels' id of each mode
MODE_ID = {m: i for i, m in enumerate(MODES)}

#: `profile_kernel`'s status codes besides 0 (ok): a point not finite, two points coinciding,
#: a flying lap with no finite speed (no drag and no corner that limits it)
NOT_FINITE, COINCIDE, UNLIMITED = 1, 2, 3


@njit(cache=True, nogil=True)
def profile_kernel(p, mu, kdf, kd, pm, mode, env, road, out):
    """The whole estimate of one line in one compiled call, on a flat road or a 3-D one
    (`road`, `kernels.road`): checks the points, fills the rows of out (5, n) with the speed,
    curvature, segment (along the road), distance and time at each point, and returns
    (status, the index it concerns, the lap time)."""
    n = p.shape[0]
    v, k, d, s, ts = out[0], out[1], out[2], out[3], out[4]
    for i in range(n):
        if not (math.isfinite(p[i, 0]) and math.isfinite(p[i, 1])):
            return NOT_FINITE, i, 0.0
    closed = mode != 2
    geometry(p, closed, k, d)
    m = n if closed else n - 1
    for i in range(m):
        if d[i] == 0.0:
            return COINCIDE, i, 0.0
    if kd == 0.0 and mode == 0 and env.shape[0] == 0 and road.shape[0] == 0:
        limited = False
        for i in range(n):
            if abs(k[i]) - mu[i] * kdf > 1e-12:
                limited = True
                break
        if not limited:
            return UNLIMITED, 0, 0.0
    if road.shape[0] > 0:
        d[:] = road_lengths(d, road)
    g_n, k_n, cap2 = road_load(n, kdf, road)
    vlim2 = np.empty(n)
    end2 = speed_profile(k, d, mu, g_n, k_n, cap2, kd, pm, mode, v, vlim2, ts,
                         np.empty((4, n)), env, road)
    # segment_times (5.5, 5.6) fused with the speeds' square roots and the running sums
    total = 0.0
    vi = math.sqrt(v[0])
    vi0 = vi
    s[0] = 0.0
    ts[0] = 0.0
    for i in range(m):
        if i + 1 < n:
            vj = math.sqrt(v[i + 1])
        else:
            vj = math.sqrt(end2) if mode == 1 else vi0
        ti = 2.0 * d[i] / (vi + vj)
        total += ti
        v[i] = vi
        if i + 1 < n:
            s[i + 1] = s[i] + d[i]
            ts[i + 1] = ts[i] + ti
        vi = vj
    if m < n:
        v[n - 1] = vi
    return 0, 0, total


@njit(cache=True, parallel=True)
def _batch(p, mu, kdf, kd, pm, mode, env, road, out, status, where, total):
    for b in prange(p.shape[0]):
        status[b], where[b], total[b] = profile_kernel(p[b], mu, kdf, kd, pm, mode, env, road,
                                                       out[b])


@dataclass(frozen=True, eq=False)
class LapResult:
    """The estimate for one line: total time and the profile at each of its points."""

    time_s: float
    v_mps: np.ndarray  # speed at each point
    curvature_1pm: np.ndarray  # signed curvature at each point (5.7), left turns positive
    s_m: np.ndarray  # distance along the line to each point
    t_s: np.ndarray  # time at which each point is reached
    length_m: float
    mode: str
    model: str = "point-mass"

    @property
    def v_max_mps(self) -> float:
        return float(self.v_mps.max())

    @property
    def v_min_mps(self) -> float:
        return float(self.v_mps.min())


def as_points(points: np.ndarray, closed: bool = True, what: str = "line") -> np.ndarray:
    """Validate an (n, 2) array of line points and return it as contiguous float64."""
    p = np.ascontiguousarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2:
        raise InputError(f"{what}: points must be an (n, 2) array, got shape {p.shape}")
    if len(p) < 3:
        raise InputError(f"{what}: needs at least 3 points, got {len(p)}")
    if not np.isfinite(p).all():
        bad = int(np.flatnonzero(~np.isfinite(p).all(axis=1))[0])
        raise InputError(f"{what}: point {bad} is not finite")
    seg = np.diff(np.vstack([p, p[:1]]) if closed else p, axis=0)
    dup = np.flatnonzero(np.hypot(seg[:, 0], seg[:, 1]) == 0.0)
    if len(dup):
        raise InputError(f"{what}: points {dup[0]} and {(dup[0] + 1) % len(p)} coincide")
    return p


def mu_array(vehicle: Vehicle, n: int, mu_scale: np.ndarray | None = None) -> np.ndarray:
    """The friction coefficient at each point: the car's mu times the track's scale."""
    if mu_scale is None:
        return np.full(n, vehicle.mu)
    scale = np.asarray(mu_scale, dtype=np.float64)
    if scale.shape != (n,):
        raise InputError(f"mu_scale: needs {n} values, got {scale.shape}")
    if not (np.isfinite(scale).all() and (scale > 0).all()):
        raise InputError("mu_scale: every value must be a positive finite number")
    return vehicle.mu * scale


def _raise_status(status: int, where: int, n: int, what: str, vehicle: Vehicle) -> None:
    if status == NOT_FINITE:
        raise InputError(f"{what}: point {where} is not finite")
    if status == COINCIDE:
        raise InputError(f"{what}: points {where} and {(where + 1) % n} coincide")
    if status == UNLIMITED:
        raise InputError(f"vehicle '{vehicle.name}': no drag and no corner that limits its "
                         "speed on this line, so a flying lap has no finite speed")


def _mode_id(mode: str, standing_start: bool) -> tuple[str, int]:
    if standing_start:
        mode = "standing" if mode == "flying" else mode
    if mode not in MODE_ID:
        raise InputError(f"unknown lap mode '{mode}' (modes: {', '.join(MODES)})")
    return mode, MODE_ID[mode]


def model_table(vehicle: Vehicle, model: str) -> np.ndarray:
    """The kernels' envelope argument for `model`: empty for the point mass, the car's
    tabulated envelope for "car"."""
    if model not in MODELS:
        raise InputError(f"unknown model '{model}' (models: {', '.join(MODELS)})")
    return POINT_MASS if model == "point-mass" else car_envelope(vehicle).table


def lap_time(points: np.ndarray, vehicle: Vehicle, *, mode: str = "flying",
             standing_start: bool = False, mu_scale: np.ndarray | None = None,
             model: str = "point-mass", road: Road | None = None
             ) -> LapResult | list[LapResult]:
    """Estimate the lap time of the line through `points` (n, 2) for `vehicle`.

    A closed line by default ("flying" lap); `standing_start=True` (or mode="standing") starts
    at rest at point 0; mode="open" drives an open stage from its first point to its last.
    `model`: "point-mass" (the thesis's) or "car" (the car's own envelope, `MODELS`).
    `road`: a 3-D road's orientation at each point (`road.road_of(track)` for a line on
    `track`'s normals): banking, slope and crests in both models; None: flat.
    A batch of lines of one length, (k, n, 2), is evaluated in parallel across the cores and
    gives a list of k results.
    """
    mode, mid = _mode_id(mode, standing_start)
    env = model_table(vehicle, model)
    p = np.ascontiguousarray(points, dtype=np.float64)
    batch = p.ndim == 3
    if not (p.ndim in (2, 3) and p.shape[-1] == 2):
        raise InputError(f"line: points must be an (n, 2) array or a batch (k, n, 2), got "
                         f"shape {p.shape}")
    n = p.shape[-2]
    if n < 3:
        raise InputError(f"line: needs at least 3 points, got {n}")
    mu = mu_array(vehicle, n, mu_scale)
    rows = road_array(road, n)
    kdf, kd, pm = vehicle_args(vehicle)
    m = n - 1 if mid == 2 else n  # segments driven
    if not batch:
        out = np.empty((5, n))
        status, where, total = profile_kernel(p, mu, kdf, kd, pm, mid, env, rows, out)
        if status:
            _raise_status(status, where, n, "line", vehicle)
        return LapResult(total, out[0], out[1], out[3], out[4], float(out[2, :m].sum()), mode,
                         model)
    b = p.shape[0]
    out = np.empty((b, 5, n))
    status, where, total = np.empty(b, np.int64), np.empty(b, np.int64), np.empty(b)
    _batch(p, mu, kdf, kd, pm, mid, env, rows, out, status, where, total)
    bad = np.flatnonzero(status)
    if len(bad):  # the first bad line
        i = int(bad[0])
        _raise_status(int(status[i]), int(where[i]), n, f"line {i} of the batch", vehicle)
    return [LapResult(float(total[i]), out[i, 0], out[i, 1], out[i, 3], out[i, 4],
                      float(out[i, 2, :m].sum()), mode, model)
            for i in range(b)]


def road_array(road: Road | None, n: int) -> np.ndarray:
    """The kernels' road argument: `FLAT_ROAD` for None, else the road's rows, checked to have
    one column per point."""
    if road is None:
        return FLAT_ROAD
    if road.n != n:
        raise InputError(f"road: has {road.n} points, the line {n}")
    return road.rows()


def vehicle_args(vehicle: Vehicle) -> tuple[float, float, float]:
    """(k_df, k_d, P/m): the three numbers the kernels take besides mu."""
    return vehicle.k_downforce, vehicle.k_drag, vehicle.power_per_mass
