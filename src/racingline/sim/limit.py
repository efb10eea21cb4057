"""The simulated car's own quasi-steady limit on a line: a check of the car model, computed
vertex by vertex from `model.py`'s force laws, with the yaw moment that the g-g-V envelope
leaves out.

The car model (`racingline.envelope`, `lap_time(..., model="car")`) tabulates the car's steady
limits once and is what the drivers and the optimizers use. This module computes the same car's
limits directly on the line, by the thesis's forward and backward passes (5.3), as the simulator's
car would reach them at each vertex with speed v and curvature kappa, with each axle's share of
the cornering force F_y = m v^2 kappa (rear L_f / L, front L_r / L) and loads F_z(a_x) = static +
downforce share -+ m a_x h / L:

- the cornering limit: v^2 such that neither axle's share exceeds mu F_z;
- the largest acceleration: the front keeps F_z,f >= F_y,f / mu; the driven axle's force is at
  most sqrt((mu F_z)^2 - F_y^2) (traction control); the engine gives the force of the gear the
  automatic gearbox holds (the lowest below `shift_up_rpm`; nothing past the rev limiter);
- the largest deceleration: the rear keeps F_z,r >= F_y,r / mu; each axle brakes with its share
  of `brake_force_n` (`brake_front_fraction`), at most sqrt((mu F_z)^2 - F_y^2) (the ABS);

the tyres' cornering drag (`tyre.slip_drag`, with the simulator's load-sensitive
Magic Formula; unless the car's `cornering_drag` is "none"), which the drive must also give,
helps the brakes, and lowers the cornering limit to where the driven axle still holds it and
the air's drag (a steady corner); no drive for `shift_time_s` after each up-shift (over the
distance v T_s the car covers meanwhile: the envelope spreads that loss over the speeds after
the shift, where its forward pass's gearbox shifts), and, unlike the
envelope, the yaw moment I_z v^2 dkappa/ds a change of curvature needs, which loads one axle
and unloads the other (the car has to start turning before the apex and stop turning after
it). The load transfer depends on the acceleration it limits; a few fixed-point
steps settle it (40: with a driven front axle it converges slowly).
`bench/bench_car_limit.py` compares it with the car model's prediction.
Written by hand for the same reason as the estimate's passes: it is this check's own recursion.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..dynamics import dynamics_for
from ..road import Road
from ..tyre import slip_drag
from ..vehicle import G
from .model import (
    AEROF,
    BRAKE,
    BRAKE_F,
    CVT,
    DRIVE,
    FINAL,
    IZ,
    KDF,
    KDRAG,
    LF,
    LR,
    POWER,
    QLS,
    RW,
    SHIFT_T,
    TB,
    TBR,
    TC,
    TE,
    UP,
    H,
    M,
    _interp,
    axle_loads,
    down_shift_due,
    engine_rpm,
    weighed_axle_loads,
)


@njit(cache=True)
def _tyre_drag(fyf, fyr, fzf, fzr, mu, p):
    """Both axles' cornering drag (N, tyre.slip_drag) at side forces fyf, fyr and loads fzf,
    fzr, with the simulator's load-sensitive stiffness B (F_z0 / F_z)^q (model.py)."""
    L = p[LF] + p[LR]
    out = 0.0
    for fy, fz, fz0, b0 in ((fyf, fzf, p[M] * G * p[LR] / L, p[TB]),
                            (fyr, fzr, p[M] * G * p[LF] / L, p[TBR])):
        if fz > 0.0:
            out += slip_drag(fy, mu * fz, b0 * (fz0 / fz) ** p[QLS], p[TC], p[TE])
    return out


@njit(cache=True)
def _held_gear(v, p, gears):
    """The gear the automatic holds at speed v while accelerating: the lowest below the
    up-shift rpm (the top gear past it)."""
    g = 0
    while g < gears.shape[0] - 1 and engine_rpm(v, g, p, gears) > p[UP]:
        g += 1
    return g


@njit(cache=True)
def _engine_force(v, g, p, gears, rpm_t, torque_t):
    """The drive force at speed v at full throttle in gear g, N (the CVT: P / v)."""
    if p[CVT] > 0.5:
        return p[POWER] / max(v, 1.0)
    rpm = engine_rpm(v, g, p, gears)
    if rpm > rpm_t[rpm_t.shape[0] - 1]:
        return 0.0  # the rev limiter
    return _interp(max(rpm, rpm_t[0]), rpm_t, torque_t) * gears[g] * p[FINAL] / p[RW]


@njit(cache=True, inline="always")
def _side(c, v2, rc):
    """An axle's side force (N) at speed^2 v2: c v2 on a flat road (rc empty), else
    |c v2 + rc| (rc: gravity's share across the banking)."""
    return c * v2 if rc.shape[0] == 0 else abs(c * v2 + rc[0])


@njit(cache=True, inline="always")
def _loads(v2, ax, p, rw):
    """The axle loads at speed^2 v2 and acceleration ax: flat (rw empty), or under the weight
    rw[0] + rw[1] v2 per unit mass normal to a 3-D road."""
    if rw.shape[0] == 0:
        return axle_loads(v2, ax, p)
    return weighed_axle_loads(v2, ax, p, rw[0] + rw[1] * v2)


@njit(cache=True)
def _accel(v2, cf, cr, mu, p, gears, rpm_t, torque_t, g, cd, rf, rr, rw):
    """The largest longitudinal acceleration at speed^2 v2 where the axles' lateral forces are
    cf v2 and cr v2 in gear g (>= 0, or the least deceleration if none is possible); on a 3-D
    road (rf, rr, rw not empty: `_road_terms`) with gravity's shares across it and the weight
    it gives (gravity along it is the caller's)."""
    m = p[M]
    L = p[LF] + p[LR]
    v = math.sqrt(v2)
    fyf, fyr = _side(cf, v2, rf), _side(cr, v2, rr)
    drag = p[KDRAG] * v2
    feng = _engine_force(v, g, p, gears, rpm_t, torque_t)
    ax = (feng - drag) / m
    fzf0, _ = _loads(v2, 0.0, p, rw)
    # the front keeps the load its cornering share needs
    ax_load = (fzf0 - fyf / mu) * L / (m * p[H])
    for _ in range(40):
        fzf, fzr = _loads(v2, ax, p, rw)
        drive = int(p[DRIVE])
        capr = math.sqrt(max(0.0, (mu * fzr) ** 2 - fyr * fyr))
        capf = math.sqrt(max(0.0, (mu * fzf) ** 2 - fyf * fyf))
        cap = capr if drive == 0 else (capf if drive == 1 else capf + capr)
        ax = (min(feng, cap) - drag - cd * _tyre_drag(fyf, fyr, fzf, fzr, mu, p)) / m
        ax = min(ax, ax_load)
    return ax


@njit(cache=True)
def _decel(v2, cf, cr, mu, p, cd, rf, rr, rw):
    """The largest deceleration (> 0) at speed^2 v2 with axle lateral forces cf v2, cr v2 (on
    a 3-D road as `_accel`)."""
    m = p[M]
    L = p[LF] + p[LR]
    fyf, fyr = _side(cf, v2, rf), _side(cr, v2, rr)
    drag = p[KDRAG] * v2
    _, fzr0 = _loads(v2, 0.0, p, rw)
    # the rear keeps the load its cornering share needs
    dec_load = (fzr0 - fyr / mu) * L / (m * p[H])
    dec = dec_load
    for _ in range(40):
        fzf, fzr = _loads(v2, -dec, p, rw)
        capf = math.sqrt(max(0.0, (mu * fzf) ** 2 - fyf * fyf))
        capr = math.sqrt(max(0.0, (mu * fzr) ** 2 - fyr * fyr))
        brk = min(capf, p[BRAKE_F] * p[BRAKE]) + min(capr, (1.0 - p[BRAKE_F]) * p[BRAKE])
        dec = min((brk + drag + cd * _tyre_drag(fyf, fyr, fzf, fzr, mu, p)) / m,
                  max(dec_load, 0.0))
    return max(dec, drag / m)


@njit(cache=True)
def _vlim2(cf, cr, mu, p, vtop2):
    """The cornering limit: speed^2 at which an axle's lateral force (cf v^2, cr v^2) reaches
    mu F_z."""
    m = p[M]
    L = p[LF] + p[LR]
    out = vtop2
    for c, static, aero in ((cf, m * G * p[LR] / L, p[AEROF]),
                            (cr, m * G * p[LF] / L, 1.0 - p[AEROF])):
        den = c - mu * p[KDF] * aero
        if den > 0.0:
            out = min(out, mu * static / den)
    return out


@njit(cache=True)
def _holds(v2, cf, cr, mu, p, cd, rf, rr, rw, gt):
    """Can the car corner steadily at speed^2 v2 (axle side forces cf v2, cr v2; a_x = 0):
    each axle within mu F_z and the driven axle(s) also giving the drag, the air's and the
    tyres' own, and on a 3-D road gravity along it, gt per unit mass (the car slows
    otherwise, and its speed there is no steady limit)?"""
    fzf, fzr = _loads(v2, 0.0, p, rw)
    fyf, fyr = _side(cf, v2, rf), _side(cr, v2, rr)
    lf = (mu * fzf) ** 2 - fyf * fyf
    lr = (mu * fzr) ** 2 - fyr * fyr
    if lf < 0.0 or lr < 0.0:
        return False
    need = p[KDRAG] * v2 + cd * _tyre_drag(fyf, fyr, fzf, fzr, mu, p)
    if rw.shape[0] > 0 and gt > 0.0:
        need += p[M] * gt
    drive = int(p[DRIVE])
    have = math.sqrt(lr) if drive == 0 else (math.sqrt(lf) if drive == 1
                                              else math.sqrt(lf) + math.sqrt(lr))
    return have >= need


@njit(cache=True)
def _vlim2_3d(cf, cr, mu, p, vtop2, rf, rr, rw):
    """`_vlim2` on a 3-D road: the largest speed^2 at which neither axle's side force
    |c v^2 + r| exceeds mu F_z under the road's weight rw[0] + rw[1] v^2 (each side of the
    absolute value a linear bound in v^2)."""
    m = p[M]
    L = p[LF] + p[LR]
    out = vtop2
    for c, rc, share, aero in ((cf, rf[0], p[LR] / L, p[AEROF]),
                               (cr, rr[0], p[LF] / L, 1.0 - p[AEROF])):
        # mu (m share (w0 + w1 v2) + k_df aero v2) >= +-(c v2 + rc)
        for sg in (1.0, -1.0):
            den = sg * c - mu * (m * share * rw[1] + p[KDF] * aero)
            num = mu * m * share * rw[0] - sg * rc
            if den > 0.0:
                out = min(out, max(num, 0.0) / den)
    return out


@njit(cache=True)
def _steady_vlim2(cf, cr, mu, p, vtop2, cd, rf, rr, rw, gt):
    """The cornering limit (`_vlim2`, `_vlim2_3d` on a 3-D road) lowered, by bisection, to the
    highest speed^2 at which the car also holds its speed there (`_holds`)."""
    hi = _vlim2(cf, cr, mu, p, vtop2) if rw.shape[0] == 0 else _vlim2_3d(cf, cr, mu, p, vtop2,
                                                                         rf, rr, rw)
    if _holds(hi, cf, cr, mu, p, cd, rf, rr, rw, gt):
        return hi
    lo = 0.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if _holds(mid, cf, cr, mu, p, cd, rf, rr, rw, gt):
            lo = mid
        else:
            hi = mid
    return lo


@njit(cache=True)
def reference_profile(kap, dkap, d, mu, p, gears, rpm_t, torque_t, cd, road):
    """Speed^2 at each vertex of a closed line (signed curvature kap and its rate dkap along
    the line, segment lengths d, friction mu per vertex, already times the margin): periodic
    forward and backward passes from the slowest vertex. The axles' lateral forces are the
    steady shares of m v^2 kappa plus the yaw moment I_z d(r)/dt = I_z v^2 dkappa/ds that a
    change of curvature needs (front + , rear -, each over the wheelbase). `road`
    (`road_rows` of a 3-D road, (4, n): slope, banking, vertical curvature, unused; empty:
    flat) adds the lap-time model's terms (`racingline.road`): the side force's shares of
    kappa cos^2(slope) cos(bank) v^2 + g cos(slope) sin(bank), the weight g cos(slope)
    cos(bank) + (kappa_v cos(bank) - kappa cos^2(slope) sin(bank)) v^2, gravity along the path
    and the path's length (d are the ground's)."""
    n = kap.shape[0]
    vtop2 = 200.0 ** 2
    L = p[LF] + p[LR]
    cf = np.empty(n)
    cr = np.empty(n)
    vl = np.empty(n)
    start = 0
    road3 = road.shape[0] > 0
    nr = 1 if road3 else 0
    rfs = np.zeros((n, nr))  # gravity's share across the road on each axle (N)
    rrs = np.zeros((n, nr))
    rws = np.zeros((n, 2 * nr))  # the weight per unit mass: w0 + w1 v^2
    gts = np.zeros(n)  # gravity along the path
    if road3:
        d = d.copy()
    for i in range(n):
        if road3:
            ct = math.cos(road[0, i])
            cb = math.cos(road[1, i])
            sb = math.sin(road[1, i])
            c = ct * ct * cb
            gy = G * ct * sb
            rfs[i, 0] = p[M] * gy * p[LR] / L
            rrs[i, 0] = p[M] * gy * p[LF] / L
            rws[i, 0] = G * ct * cb
            rws[i, 1] = road[2, i] * cb - kap[i] * ct * ct * sb
            gts[i] = G * math.sin(road[0, i])
            d[i] /= ct
            cf[i] = (p[M] * kap[i] * p[LR] + p[IZ] * dkap[i]) * c / L
            cr[i] = (p[M] * kap[i] * p[LF] - p[IZ] * dkap[i]) * c / L
        else:
            cf[i] = abs(p[M] * kap[i] * p[LR] + p[IZ] * dkap[i]) / L
            cr[i] = abs(p[M] * kap[i] * p[LF] - p[IZ] * dkap[i]) / L
        vl[i] = _steady_vlim2(cf[i], cr[i], mu[i], p, vtop2, cd, rfs[i], rrs[i], rws[i], gts[i])
        if vl[i] < vl[start]:
            start = i
    v2 = vl.copy()
    cur = vl[start]
    shift_left = 0.0  # m still to drive without drive after an up-shift
    gear = _held_gear(math.sqrt(cur), p, gears)
    for _lap in range(2):
        for s in range(n):
            i = (start + s) % n
            j = (i + 1) % n
            a = _accel(cur, cf[i], cr[i], mu[i], p, gears, rpm_t, torque_t, gear, cd, rfs[i],
                       rrs[i], rws[i])
            if road3:
                a -= gts[i]
            if shift_left > 0.0:  # shifting over part of the segment: no drive, only drag
                share = min(shift_left / d[i], 1.0)
                a = (1.0 - share) * a - share * p[KDRAG] * cur / p[M]
                shift_left -= d[i]
            nxt = min(vl[j], max(cur + 2.0 * d[i] * a, 0.25))
            if p[CVT] < 0.5:  # the automatic: up past shift_up_rpm, down below shift_down_rpm
                v = math.sqrt(nxt)
                held = _held_gear(v, p, gears)
                if held > gear:
                    gear = held
                    shift_left = v * p[SHIFT_T]
                elif gear > 0 and down_shift_due(v, gear, p, gears):
                    gear = max(held, gear - 1)
            v2[j] = nxt
            cur = nxt
    cur = v2[start]
    for _lap in range(2):
        for s in range(n):
            j = (start - s) % n
            i = (j - 1) % n
            b = _decel(cur, cf[j], cr[j], mu[j], p, cd, rfs[j], rrs[j], rws[j])
            if road3:
                b += gts[j]
            prv = min(v2[i], cur + 2.0 * d[i] * b)
            v2[i] = prv
            cur = prv
    return v2


def _road_rows(road: Road | None, n: int) -> np.ndarray:
    """`reference_profile`'s road argument: slope, banking and vertical curvature per vertex
    (empty for a flat road)."""
    if road is None:
        return np.zeros((0, n))
    return np.ascontiguousarray(np.vstack([road.slope_rad, road.banking_rad,
                                           road.vertical_curvature_1pm]), dtype=np.float64)


def limit_speed_profile(points: np.ndarray, vehicle, mu: np.ndarray, yaw: bool = True,
                        road: Road | None = None) -> np.ndarray:
    """The speed (m/s) the simulated `vehicle` can drive at each vertex of the closed line
    `points` with friction `mu` per vertex, on a flat road or the 3-D road `road` under the
    line's points (`road.road_at`); yaw=False leaves out the yaw-inertia term."""
    from .driver import line_plan
    from .model import car_arrays

    _p, sl, _v, _a, kap, _h = line_plan(points, np.ones(len(points)))
    d = np.diff(sl)
    dkap = np.zeros(len(kap))
    if yaw:
        # central differences of the curvature along the line, smoothed over 5 vertices
        raw = (np.roll(kap, -1) - np.roll(kap, 1)) / (d + np.roll(d, 1))
        dkap = sum(np.roll(raw, k) for k in range(-2, 3)) / 5.0
    p, gears, rpm, torque = car_arrays(vehicle)
    # the tyres' cornering drag as the car's [dynamics] says ("none": the estimate's
    # assumption, for the cross-checks that take its effects away one by one)
    cd = 0.0 if dynamics_for(vehicle).cornering_drag == "none" else 1.0
    return np.sqrt(reference_profile(kap, dkap, d, np.asarray(mu, dtype=np.float64), p, gears,
                                     rpm, torque, cd, _road_rows(road, len(points))))


def limit_lap_time_s(points: np.ndarray, vehicle, mu: np.ndarray | None = None,
                   yaw: bool = True, road: Road | None = None) -> float:
    """The lap time of limit_speed_profile on the closed line (grip `mu` per vertex, default the
    vehicle's; on the 3-D `road` under its points, None: flat): the simulated car's own limit
    there, before any driver."""
    mu = np.full(len(points), vehicle.mu) if mu is None else mu
    v = limit_speed_profile(points, vehicle, mu, yaw=yaw, road=road)
    d = np.hypot(*(np.roll(points, -1, axis=0) - points).T)
    if road is not None:
        d = d / np.cos(road.slope_rad)  # the path's length
    return float(np.sum(2.0 * d / (v + np.roll(v, -1))))
