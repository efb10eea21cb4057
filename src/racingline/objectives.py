"""What an optimizer minimises (thesis 5.4.1): lap time (5.5), length, curvature sum kappa^2
(5.8) or the sum of squared exterior angles phi^2 (5.9) of a line's points."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .errors import InputError
from .kernels import FLAT_ROAD, geometry, road_lengths, road_load, segment_times, speed_profile
from .laptime import MODE_ID, as_points, model_table, mu_array
from .vehicle import Vehicle

OBJECTIVES = ("time", "length", "curvature", "angles")
TIME, LENGTH, CURVATURE, ANGLES = range(4)


@njit(cache=True, inline="always")
def exterior_angle(p, h, i, j):
    """phi_i: the angle between segments P_h P_i and P_i P_j, in (-pi, pi]."""
    ax = p[i, 0] - p[h, 0]
    ay = p[i, 1] - p[h, 1]
    bx = p[j, 0] - p[i, 0]
    by = p[j, 1] - p[i, 1]
    return math.atan2(ax * by - ay * bx, ax * bx + ay * by)


@njit(cache=True)
def local_term(p, k, d, i, obj, closed):
    """The part of a local objective that depends on P_i (its two segments, three vertices)."""
    n = p.shape[0]
    total = 0.0
    if obj == LENGTH:
        if closed or i > 0:
            total += d[i - 1 if i > 0 else n - 1]
        if closed or i < n - 1:
            total += d[i]
        return total
    for q in range(i - 1, i + 2):
        if not closed and (q <= 0 or q >= n - 1):
            continue
        qq = q % n
        if obj == CURVATURE:
            total += k[qq] * k[qq]
        else:
            phi = exterior_angle(p, (qq - 1) % n, qq, (qq + 1) % n)
            total += phi * phi
    return total


@njit(cache=True)
def objective_from_geometry(p, k, d, obj, closed, mu, kdf, kd, pm, mode, env, v2, vlim2, t,
                            road):
    """The objective of a line whose curvature k and ground segments d are already filled (the
    lap time under the point mass, env empty, or the car's envelope env, on a flat road or a
    3-D one, `road`)."""
    n = p.shape[0]
    if obj == TIME:
        dr = road_lengths(d, road)
        g_n, k_n, cap2 = road_load(n, kdf, road)
        end2 = speed_profile(k, dr, mu, g_n, k_n, cap2, kd, pm, mode, v2, vlim2, t,
                             np.empty((4, n)), env, road)
        return segment_times(v2, dr, mode, end2, t)
    total = 0.0
    if obj == LENGTH:
        m = n if closed else n - 1
        for i in range(m):
            total += d[i]
        return total
    lo = 0 if closed else 1
    hi = n if closed else n - 1
    for i in range(lo, hi):
        if obj == CURVATURE:
            total += k[i] * k[i]
        else:
            phi = exterior_angle(p, (i - 1) % n, i, (i + 1) % n)
            total += phi * phi
    return total


@njit(cache=True)
def objective_kernel(p, obj, mu, kdf, kd, pm, mode, env, road):
    """One objective value of the line through p: geometry, then objective_from_geometry."""
    n = p.shape[0]
    k = np.empty(n)
    d = np.empty(n)
    v2 = np.empty(n)
    vlim2 = np.empty(n)
    t = np.empty(n)
    closed = mode != 2
    geometry(p, closed, k, d)
    return objective_from_geometry(p, k, d, obj, closed, mu, kdf, kd, pm, mode, env, v2, vlim2,
                                   t, road)


def objective_id(name: str) -> int:
    if name not in OBJECTIVES:
        raise InputError(f"unknown objective '{name}' (objectives: {', '.join(OBJECTIVES)})")
    return OBJECTIVES.index(name)


def objective(points: np.ndarray, vehicle: Vehicle, name: str = "time", *,
              mode: str = "flying", mu_scale: np.ndarray | None = None,
              model: str = "point-mass") -> float:
    """The value of objective `name` for the line through `points` (s, m, 1/m^2 or rad^2);
    the lap time under `model` (`laptime.MODELS`)."""
    obj = objective_id(name)
    if mode not in MODE_ID:
        raise InputError(f"unknown lap mode '{mode}'")
    p = as_points(points, closed=mode != "open")
    mu = mu_array(vehicle, len(p), mu_scale)
    return float(objective_kernel(p, obj, mu, vehicle.k_downforce, vehicle.k_drag,
                                  vehicle.power_per_mass, MODE_ID[mode],
                                  model_table(vehicle, model), FLAT_ROAD))
