"""The speed profile the simulated car can actually follow on a line (the tracking driver's
reference), by the thesis's forward and backward passes (5.3) with the single-track car's
limits instead of the point mass's.

The lap-time estimate's point mass shares one friction circle between cornering and
accelerating. The car of model.py cannot quite: accelerating moves load off the front axle,
which then lacks the grip for its share of the cornering force (the car runs wide on power);
braking unloads the rear (it steps out); only the driven axle can put power down; the engine
delivers the power of its current gear. So, at each vertex with speed v and curvature kappa,
with each axle's share of the cornering force F_y = m v^2 kappa (rear L_f / L, front L_r / L)
and loads F_z(a_x) = static + downforce share -+ m a_x h / L:

- the cornering limit: v^2 such that neither axle's share exceeds q mu F_z;
- the largest acceleration: the front keeps F_z,f >= F_y,f / (q mu); the driven axle's force
  is at most sqrt((q mu F_z)^2 - F_y^2); the engine's best gear gives at most its force;
- the largest deceleration: the rear keeps F_z,r >= F_y,r / (q mu); each axle brakes with at
  most sqrt((q mu F_z)^2 - F_y^2) (the car's ABS works per axle) and the brakes with
  `brake_force_n`;

with q = `plan_grip` a margin for control. The load transfer depends on the acceleration it
limits; a few fixed-point steps settle it. Written by hand for the same reason as the
estimate's passes (laptime.py): it is this model's own recursion.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..vehicle import G
from .model import (
    AEROF,
    BRAKE,
    CVT,
    DRIVE,
    FINAL,
    KDF,
    KDRAG,
    LF,
    LR,
    POWER,
    RW,
    H,
    M,
    _interp,
    axle_loads,
    engine_rpm,
)


@njit(cache=True)
def _engine_force(v, p, gears, rpm_t, torque_t):
    """The largest drive force over the gears at speed v (full throttle), N."""
    if p[CVT] > 0.5:
        return p[POWER] / max(v, 1.0)
    best = 0.0
    for g in range(gears.shape[0]):
        rpm = engine_rpm(v, g, p, gears)
        if rpm <= rpm_t[rpm_t.shape[0] - 1]:
            torque = _interp(max(rpm, rpm_t[0]), rpm_t, torque_t)
            best = max(best, torque * gears[g] * p[FINAL] / p[RW])
    return best


@njit(cache=True)
def _accel(v2, kap, mu, p, gears, rpm_t, torque_t):
    """The largest longitudinal acceleration at speed^2 v2 on curvature kap (>= 0 or the
    least deceleration if none is possible)."""
    m = p[M]
    L = p[LF] + p[LR]
    v = math.sqrt(v2)
    fy = m * v2 * kap
    fyf, fyr = fy * p[LR] / L, fy * p[LF] / L
    drag = p[KDRAG] * v2
    feng = _engine_force(v, p, gears, rpm_t, torque_t)
    ax = (feng - drag) / m
    fzf0, _ = axle_loads(v2, 0.0, p)
    # the front keeps the load its cornering share needs
    ax_load = (fzf0 - fyf / mu) * L / (m * p[H])
    for _ in range(4):
        fzf, fzr = axle_loads(v2, ax, p)
        drive = int(p[DRIVE])
        capr = math.sqrt(max(0.0, (mu * fzr) ** 2 - fyr * fyr))
        capf = math.sqrt(max(0.0, (mu * fzf) ** 2 - fyf * fyf))
        cap = capr if drive == 0 else (capf if drive == 1 else capf + capr)
        ax = (min(feng, cap) - drag) / m
        ax = min(ax, ax_load)
    return ax


@njit(cache=True)
def _decel(v2, kap, mu, p):
    """The largest deceleration (> 0) at speed^2 v2 on curvature kap."""
    m = p[M]
    L = p[LF] + p[LR]
    fy = m * v2 * kap
    fyf, fyr = fy * p[LR] / L, fy * p[LF] / L
    drag = p[KDRAG] * v2
    _, fzr0 = axle_loads(v2, 0.0, p)
    # the rear keeps the load its cornering share needs
    dec_load = (fzr0 - fyr / mu) * L / (m * p[H])
    dec = dec_load
    for _ in range(4):
        fzf, fzr = axle_loads(v2, -dec, p)
        capf = math.sqrt(max(0.0, (mu * fzf) ** 2 - fyf * fyf))
        capr = math.sqrt(max(0.0, (mu * fzr) ** 2 - fyr * fyr))
        dec = min((min(capf + capr, p[BRAKE]) + drag) / m, max(dec_load, 0.0))
    return max(dec, drag / m)


@njit(cache=True)
def _vlim2(kap, mu, p, vtop2):
    """The cornering limit: speed^2 at which an axle's share of m v^2 kap reaches mu F_z."""
    if kap <= 1e-9:
        return vtop2
    m = p[M]
    L = p[LF] + p[LR]
    out = vtop2
    for share, static, aero in ((p[LR] / L, m * G * p[LR] / L, p[AEROF]),
                                (p[LF] / L, m * G * p[LF] / L, 1.0 - p[AEROF])):
        den = m * kap * share - mu * p[KDF] * aero
        if den > 0.0:
            out = min(out, mu * static / den)
    return out


@njit(cache=True)
def reference_profile(kap, d, mu, p, gears, rpm_t, torque_t):
    """Speed^2 at each vertex of a closed line (curvature magnitude kap, segment lengths d,
    friction mu per vertex, already times the margin): periodic forward and backward passes
    from the slowest vertex."""
    n = kap.shape[0]
    vtop2 = 200.0 ** 2
    vl = np.empty(n)
    start = 0
    for i in range(n):
        vl[i] = _vlim2(kap[i], mu[i], p, vtop2)
        if vl[i] < vl[start]:
            start = i
    v2 = vl.copy()
    cur = vl[start]
    for _lap in range(2):
        for s in range(n):
            i = (start + s) % n
            j = (i + 1) % n
            a = _accel(cur, kap[i], mu[i], p, gears, rpm_t, torque_t)
            nxt = min(vl[j], max(cur + 2.0 * d[i] * a, 0.25))
            v2[j] = nxt
            cur = nxt
    cur = v2[start]
    for _lap in range(2):
        for s in range(n):
            j = (start - s) % n
            i = (j - 1) % n
            b = _decel(cur, kap[j], mu[j], p)
            prv = min(v2[i], cur + 2.0 * d[i] * b)
            v2[i] = prv
            cur = prv
    return v2
