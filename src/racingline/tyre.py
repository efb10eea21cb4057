"""The tyres' Magic Formula side force, its inverse, and the drag of a tyre at a slip angle.

Pacejka's Magic Formula (E form, D = the peak force): F_y = D sin(C atan(x - E (x - atan x))),
x = B a at the slip angle a. A tyre's side force acts across its wheel, which runs at a to the
path, so |F_y| sin a resists the motion: in a steady turn the drive must give it (the power
the tyre's slip dissipates), and under braking it helps. The simulator's car (sim/model.py)
feels it; the car model's envelope (envelope.py) and the simulator's quasi-steady limit
(sim/limit.py) both charge it through `slip_drag`, so that the model, its check and the car
agree. Written by hand: three lines of closed form and a Newton solve, in numba for the
table builder and the limit's loops.
"""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True)
def side_force_share(alpha: float, b: float, c: float, e: float) -> float:
    """F_y / D at slip angle alpha (rad) with stiffness factor b, shape c, curvature e."""
    x = b * alpha
    return math.sin(c * math.atan(x - e * (x - math.atan(x))))


@njit(cache=True)
def slip_angle(u: float, b: float, c: float, e: float) -> float:
    """The slip angle (rad, >= 0) at which the side force is the share u of its peak (u >= 1
    and beyond: the peak's slip): x (1 - E) + E atan x = tan(asin(u) / C) by Newton's method
    (monotone in x for E < 1), a = x / B."""
    u = min(abs(u), 1.0)
    t = math.tan(math.asin(u) / c) if u < 1.0 else math.tan(0.5 * math.pi / c)
    x = t
    for _ in range(30):
        g = x * (1.0 - e) + e * math.atan(x) - t
        step = g / ((1.0 - e) + e / (1.0 + x * x))
        x -= step
        if abs(step) <= 1e-12 * (1.0 + abs(x)):
            break
    return x / b


@njit(cache=True)
def slip_drag(fy: float, fmax: float, b: float, c: float, e: float) -> float:
    """The drag (N, >= 0) of a tyre (or axle) giving side force fy with peak fmax: |fy| sin a
    at the slip angle `slip_angle` needs; 0 without load."""
    if fmax <= 0.0 or fy == 0.0:
        return 0.0
    return abs(fy) * math.sin(slip_angle(fy / fmax, b, c, e))
