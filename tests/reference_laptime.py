"""A slow reference of the thesis's lap-time estimate, for the tests to hold the package to.

Written from the model's statement (the thesis's sections 2.3, 3.2 and 5.3, as the project's
spec restates them), one plain Python loop per pass and nothing of the package's: the speeds
and the time of a polyline for a car of the eight figures, on a flying lap, from a standing
start or on an open stage, with an optional grip multiplier per point.

- Curvature at a point: one over the radius of the circle through it and its two neighbours,
  positive where the line turns left (on an open stage the two end points have none: 0).
- Grip: a circle of radius mu (g + k_df v^2) (k_df = rho S c_df / 2m), of which v^2 |kappa|
  goes to cornering, the rest, sqrt(grip^2 - (v^2 kappa)^2), to the tangential direction.
- Driving: the constant power P/(m v) less drag k_d v^2 (k_d = rho S c_d / 2m), at most the
  tangential grip; braking: the tangential grip plus the drag.
- The grip limit of a corner: v^2 |kappa| = mu (g + k_df v^2), none where downforce grows
  faster than the corner needs (mu k_df >= |kappa|, within 1e-12).
- Each segment is driven at the acceleration of its first point (forward) or the braking of
  its last (backward): v_next^2 = v^2 + 2 a d, capped by the next point's grip limit; the time
  of a segment is 2 d / (v_i + v_i+1).
- Flying lap: a closed loop driven after itself. Both passes start at the slowest corner's
  grip limit and go round twice; the second time round is the periodic profile.
- Standing start: at rest at point 0, round the loop and back to point 0 (whose speed there is
  left free but for its grip limit); open stage: at rest at point 0 to the last point.

Usage from a test: `ref.lap(points, ref.load_car(path), mode=..., mu_scale=...)` gives
(time_s, speeds at the points); `ref.curvature(points)` the signed curvature of a loop.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

G = 9.80665  # m/s^2
RHO = 1.2041  # kg/m^3, air at 20 degrees C and sea level
NO_LIMIT = math.inf


@dataclass(frozen=True)
class Car:
    """What the estimate needs of a vehicle, worked out from its eight figures."""

    mu: float
    power_per_mass: float  # P / m, W/kg
    k_drag: float  # rho S c_d / 2m, 1/m
    k_df: float  # rho S c_df / 2m, 1/m


def load_car(path: str | Path) -> Car:
    """The Car of a vehicle TOML's figures (a [dynamics] table, if any, is not read)."""
    f = tomllib.loads(Path(path).read_text())
    mass, area = f["mass_kg"], f["frontal_area_m2"]
    return Car(mu=f["mu"], power_per_mass=f["power_kw"] * 1000.0 / mass,
               k_drag=RHO * area * f["drag_coefficient"] / (2.0 * mass),
               k_df=RHO * area * f["downforce_coefficient"] / (2.0 * mass))


def _norm(x: float, y: float) -> float:
    """|(x, y)| as sqrt(x^2 + y^2), not math.hypot: just past a corner at its grip limit the
    speed hangs on the square root of a difference of near-equal numbers, so a last-bit change
    of a length shows at 1e-8; this is the sum of squares the package and numpy take."""
    return math.sqrt(x * x + y * y)


def _turn(before: np.ndarray, here: np.ndarray, after: np.ndarray) -> float:
    """Signed curvature of the circle through three points: 2 (a x b) / (|a| |b| |c|)."""
    ax, ay = here - before
    bx, by = after - here
    cx, cy = after - before
    return 2.0 * (ax * by - ay * bx) / (_norm(ax, ay) * _norm(bx, by) * _norm(cx, cy))


def curvature(points: np.ndarray) -> np.ndarray:
    """Signed curvature at each point of a closed loop (the neighbours wrap round)."""
    p = np.asarray(points, dtype=float)
    n = len(p)
    return np.array([_turn(p[i - 1], p[i], p[(i + 1) % n]) for i in range(n)])


def _tangential(car: Car, v2: float, kappa: float, mu: float) -> float:
    """What the friction circle leaves along the path at speed^2 v2 in a corner kappa."""
    circle = mu * (G + car.k_df * v2)
    corner = v2 * kappa
    return math.sqrt(max(0.0, circle * circle - corner * corner))


def _forward(car: Car, v2: float, kappa: float, mu: float) -> float:
    """Largest acceleration: the engine's less drag (unbounded at rest), at most the grip's."""
    v = math.sqrt(v2)
    engine = car.power_per_mass / v - car.k_drag * v2 if v > 0.0 else NO_LIMIT
    return min(engine, _tangential(car, v2, kappa, mu))


def _braking(car: Car, v2: float, kappa: float, mu: float) -> float:
    """Largest deceleration: the grip's and the drag's."""
    return _tangential(car, v2, kappa, mu) + car.k_drag * v2


def _corner_limit(car: Car, kappa: float, mu: float) -> float:
    """The grip-limited speed^2 of a corner (NO_LIMIT where downforce outgrows it)."""
    spare = kappa - mu * car.k_df
    return mu * G / spare if spare > 1e-12 else NO_LIMIT


def lap(points: np.ndarray, car: Car, mu_scale: np.ndarray | None = None,
        mode: str = "flying") -> tuple[float, np.ndarray]:
    """(time in s, speed in m/s at each point) of a polyline: mode 'flying', 'standing' or
    'open' (module doc)."""
    if mode not in ("flying", "standing", "open"):
        raise ValueError(f"unknown mode {mode!r}")
    p = np.asarray(points, dtype=float)
    n = len(p)
    gap = [_norm(*(p[(i + 1) % n] - p[i])) for i in range(n)]  # segment i: i -> i+1
    bend = [abs(k) for k in curvature(p)]
    if mode == "open":
        bend[0] = bend[-1] = 0.0
    grip = [car.mu * (1.0 if mu_scale is None else float(mu_scale[i])) for i in range(n)]
    cap = [_corner_limit(car, bend[i], grip[i]) for i in range(n)]

    if mode == "flying":
        first = min(range(n), key=cap.__getitem__)  # the slowest corner (the first of equals)
        ahead = [0.0] * n
        v2 = cap[first]
        for step in range(2 * n):  # forward, twice round from the slowest corner
            i = (first + step) % n
            v2 = min(cap[(i + 1) % n], v2 + 2.0 * gap[i] * _forward(car, v2, bend[i], grip[i]))
            if step >= n:
                ahead[(i + 1) % n] = v2
        speed2 = [0.0] * n
        v2 = ahead[first]
        for step in range(2 * n):  # backward, twice round, within the forward pass's speeds
            j = (first - step) % n
            i = (j - 1) % n
            v2 = min(ahead[i], v2 + 2.0 * gap[i] * _braking(car, v2, bend[j], grip[j]))
            if step >= n:
                speed2[i] = v2
        v = [math.sqrt(u) for u in speed2]
        return sum(2.0 * gap[i] / (v[i] + v[(i + 1) % n]) for i in range(n)), np.array(v)

    # from rest: the points in order, and on a loop point 0 once more at the end
    order = list(range(n)) + ([0] if mode == "standing" else [])
    m = len(order)
    speed2 = [0.0] * m
    for q in range(m - 1):
        here = order[q]
        speed2[q + 1] = min(cap[order[q + 1]], speed2[q] + 2.0 * gap[here] * _forward(
            car, speed2[q], bend[here], grip[here]))
    for q in range(m - 2, -1, -1):
        there = order[q + 1]
        speed2[q] = min(speed2[q], speed2[q + 1] + 2.0 * gap[order[q]] * _braking(
            car, speed2[q + 1], bend[there], grip[there]))
    v = [math.sqrt(u) for u in speed2]
    time = sum(2.0 * gap[order[q]] / (v[q] + v[q + 1]) for q in range(m - 1))
    return time, np.array(v[:n])
