"""Lap-time estimate (thesis 2.4-2.6, 3.2, 5.3): the speed profile of a line and its time.

Exactly this discretisation, so that every part of the project gives one figure for one line:

- kappa_i from the circle through P_{i-1}, P_i, P_{i+1} (5.7); d_i = |P_{i+1} - P_i|;
- a_grip(v) = mu (g + k_df v^2) (2.13); v_lim,i^2 = mu g / (|kappa_i| - mu k_df) in closed form
  from v^2 |kappa| = a_grip(v) (3.2), no limit where downforce outgrows curvature;
- forward: v_{i+1}^2 = min(v_lim,i+1^2, v_i^2 + 2 d_i a_a), a_a = min(P/(m v_i) - k_d v_i^2,
  a_grip,t(v_i, kappa_i)) (2.16), a_grip,t = sqrt(a_grip^2 - (v^2 kappa)^2) (2.15);
- backward: v_i^2 = min(v_i^2, v_{i+1}^2 + 2 d_i (a_grip,t(v_{i+1}, kappa_{i+1}) + k_d v_{i+1}^2))
  (2.17, 3.3);
- t = sum 2 d_i / (v_i + v_{i+1}) (5.5, 5.6).

Modes: "flying" (the periodic profile of a lap driven after itself: both passes run two laps
from the slowest point, starting at its limit or at the drag-limited top speed if that is
lower, and keep the second, stopping early once it repeats the first),
"standing" (at rest at point 0, the thesis's first lap; the clock stops back at point 0) and
"open" (a point-to-point stage from rest; no wrap-around). The kernels are numba-compiled.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from .errors import InputError
from .vehicle import G, Vehicle

MODES = ("flying", "standing", "open")
_MODE_ID = {m: i for i, m in enumerate(MODES)}


@njit(cache=True, inline="always")
def _a_t(v2, k, mu, kdf):
    """Tangential grip left at speed^2 v2 and curvature |k| (2.15)."""
    ag = mu * (G + kdf * v2)
    an = v2 * k
    x = ag * ag - an * an
    return math.sqrt(x) if x > 0.0 else 0.0


@njit(cache=True, inline="always")
def _accel(v2, k, mu, kdf, kd, pm):
    """Largest forward acceleration a_a (2.16) with constant-power drive (5.4)."""
    at = _a_t(v2, k, mu, kdf)
    if v2 > 0.0:
        drive = pm / math.sqrt(v2) - kd * v2
        return drive if drive < at else at
    return at


@njit(cache=True, inline="always")
def _brake(v2, k, mu, kdf, kd):
    """Largest braking deceleration |a_b| (2.17): grip plus drag."""
    return _a_t(v2, k, mu, kdf) + kd * v2


@njit(cache=True, inline="always")
def segment(p, i, j):
    """|P_j - P_i|."""
    dx = p[j, 0] - p[i, 0]
    dy = p[j, 1] - p[i, 1]
    return math.sqrt(dx * dx + dy * dy)


@njit(cache=True, inline="always")
def kappa(p, h, i, j, dh, di):
    """Signed curvature at P_i of the circle through P_h, P_i, P_j (5.7); dh, di the lengths of
    the segments h-i and i-j."""
    ax = p[i, 0] - p[h, 0]
    ay = p[i, 1] - p[h, 1]
    bx = p[j, 0] - p[i, 0]
    by = p[j, 1] - p[i, 1]
    cx = p[j, 0] - p[h, 0]
    cy = p[j, 1] - p[h, 1]
    den = dh * di * math.sqrt(cx * cx + cy * cy)
    return 2.0 * (ax * by - ay * bx) / den if den > 0.0 else 0.0


@njit(cache=True)
def geometry(p, closed, k, d):
    """Fill signed curvature k (5.7) and segment lengths d for the points p (n, 2).

    d[i] is the segment from point i to i+1 (to point 0 for i = n-1, unused when open); an
    open line's end points have no circle and get k = 0."""
    n = p.shape[0]
    for i in range(n):
        d[i] = segment(p, i, i + 1 if i + 1 < n else 0)
    for i in range(n):
        h = i - 1 if i > 0 else n - 1
        j = i + 1 if i + 1 < n else 0
        k[i] = kappa(p, h, i, j, d[h], d[i])
    if not closed:
        k[0] = 0.0
        k[n - 1] = 0.0


@njit(cache=True, inline="always")
def forward_step(cur, lim, k, mu, di, kdf, kd, pm, vtop2):
    """v_{i+1}^2 from v_i^2 = cur: min(v_lim,i+1^2, cur + 2 d_i a_a) (k, mu at point i). Below
    the drag-limited top speed a_a >= 0, so cur >= lim is clipped without computing a_a."""
    if cur >= lim and cur <= vtop2:
        return lim
    nxt = cur + 2.0 * di * _accel(cur, abs(k), mu, kdf, kd, pm)
    return lim if lim < nxt else nxt


@njit(cache=True, inline="always")
def backward_step(cur, cap, k, mu, di, kdf, kd):
    """v_i^2 from v_{i+1}^2 = cur: min(cap, cur + 2 d_i |a_b|) (k, mu at point i+1); braking
    only adds speed going backwards, so cur >= cap is clipped without computing |a_b|."""
    if cur >= cap:
        return cap
    prv = cur + 2.0 * di * _brake(cur, abs(k), mu, kdf, kd)
    return cap if cap < prv else prv


@njit(cache=True, inline="always")
def top_speed2(kd, pm):
    """Drag-limited top speed^2, (P / (m k_d))^(2/3); inf without drag."""
    return (pm / kd) ** (2.0 / 3.0) if kd > 0.0 else np.inf


@njit(cache=True, inline="always")
def _vlim2(k, mu, kdf):
    den = abs(k) - mu * kdf
    return mu * G / den if den > 1e-12 else np.inf


@njit(cache=True)
def speed_profile(k, d, mu, kdf, kd, pm, mode, v2, vlim2, fwd):
    """Fill v2 (speed^2 at each point) for curvature k, segments d, grip mu (arrays).

    mode 0 flying, 1 standing, 2 open; vlim2 and fwd are scratch. Returns the end speed^2
    (the point after the last segment: point 0 again for standing, unused otherwise)."""
    n = k.shape[0]
    start = 0
    for i in range(n):
        vlim2[i] = _vlim2(k[i], mu[i], kdf)
        if vlim2[i] < vlim2[start]:
            start = i
    vtop2 = top_speed2(kd, pm)
    if mode == 0:
        # the periodic profile is at most the slowest limit and the drag-limited top speed
        cur = vlim2[start] if vlim2[start] < vtop2 else vtop2
        # forward, lap 1 then lap 2 until it repeats lap 1
        for lap in range(2):
            for s in range(n):
                i = start + s
                if i >= n:
                    i -= n
                j = i + 1 if i + 1 < n else 0
                nxt = forward_step(cur, vlim2[j], k[i], mu[i], d[i], kdf, kd, pm, vtop2)
                if lap == 1 and nxt == v2[j]:
                    break
                v2[j] = nxt
                cur = nxt
        # backward, the same way, capped by the forward profile (kept in fwd)
        for i in range(n):
            fwd[i] = v2[i]
        cur = fwd[start]
        for lap in range(2):
            for s in range(n):
                j = start - s
                if j < 0:
                    j += n
                i = j - 1 if j > 0 else n - 1
                prv = backward_step(cur, fwd[i], k[j], mu[j], d[i], kdf, kd)
                if lap == 1 and prv == v2[i]:
                    break
                v2[i] = prv
                cur = prv
        return v2[start]
    # standing start on a closed line (end = point 0 again) or an open stage from rest
    closed = mode == 1
    m = n if closed else n - 1  # number of segments driven
    v2[0] = 0.0
    cur = 0.0
    for q in range(m):
        j = q + 1 if q + 1 < n else 0
        cur = forward_step(cur, vlim2[j], k[q], mu[q], d[q], kdf, kd, pm, vtop2)
        if q + 1 < n:
            v2[q + 1] = cur
    end = cur
    cur = end
    for q in range(m - 1, -1, -1):
        j = q + 1 if q + 1 < n else 0
        cur = backward_step(cur, v2[q], k[j], mu[j], d[q], kdf, kd)
        v2[q] = cur
    return end


@njit(cache=True)
def segment_times(v2, d, mode, end2, t):
    """Fill t with the time of each segment (5.6); return their sum (5.5)."""
    n = v2.shape[0]
    m = n - 1 if mode == 2 else n
    total = 0.0
    vi = math.sqrt(v2[0])
    for i in range(m):
        if i + 1 < n:
            vj = math.sqrt(v2[i + 1])
        else:
            vj = math.sqrt(end2) if mode == 1 else math.sqrt(v2[0])
        ti = 2.0 * d[i] / (vi + vj)
        t[i] = ti
        total += ti
        vi = vj
    return total


@njit(cache=True)
def lap_time_kernel(p, mu, kdf, kd, pm, mode):
    """Lap time only (the optimizers' fitness): one call, no Python overhead."""
    n = p.shape[0]
    k = np.empty(n)
    d = np.empty(n)
    v2 = np.empty(n)
    vlim2 = np.empty(n)
    t = np.empty(n)
    geometry(p, mode != 2, k, d)
    end2 = speed_profile(k, d, mu, kdf, kd, pm, mode, v2, vlim2, t)
    return segment_times(v2, d, mode, end2, t)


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


def lap_time(points: np.ndarray, vehicle: Vehicle, *, mode: str = "flying",
             standing_start: bool = False, mu_scale: np.ndarray | None = None) -> LapResult:
    """Estimate the lap time of the line through `points` (n, 2) for `vehicle`.

    A closed line by default ("flying" lap); `standing_start=True` (or mode="standing") starts
    at rest at point 0; mode="open" drives an open stage from its first point to its last.
    """
    if standing_start:
        mode = "standing" if mode == "flying" else mode
    if mode not in _MODE_ID:
        raise InputError(f"unknown lap mode '{mode}' (modes: {', '.join(MODES)})")
    mid = _MODE_ID[mode]
    p = as_points(points, closed=mid != 2)
    n = len(p)
    mu = mu_array(vehicle, n, mu_scale)
    k = np.empty(n)
    d = np.empty(n)
    v2 = np.empty(n)
    vlim2 = np.empty(n)
    t = np.empty(n)
    geometry(p, mid != 2, k, d)
    if vehicle.k_drag == 0.0 and mid == 0 and not (np.abs(k) - mu * vehicle.k_downforce
                                                     > 1e-12).any():
        raise InputError(f"vehicle '{vehicle.name}': no drag and no corner that limits its "
                         "speed on this line, so a flying lap has no finite speed")
    end2 = speed_profile(k, d, mu, vehicle.k_downforce, vehicle.k_drag,
                         vehicle.power_per_mass, mid, v2, vlim2, t)
    total = segment_times(v2, d, mid, end2, t)
    m = n - 1 if mid == 2 else n
    s = np.concatenate([[0.0], np.cumsum(d[: n - 1])])
    ts = np.concatenate([[0.0], np.cumsum(t[: n - 1])])
    return LapResult(time_s=float(total), v_mps=np.sqrt(v2), curvature_1pm=k, s_m=s, t_s=ts,
                     length_m=float(d[:m].sum()), mode=mode)


def vehicle_args(vehicle: Vehicle) -> tuple[float, float, float]:
    """(k_df, k_d, P/m): the three numbers the kernels take besides mu."""
    return vehicle.k_downforce, vehicle.k_drag, vehicle.power_per_mass
