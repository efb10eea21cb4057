"""Drivers that follow a planned line: the thesis's (7.1-7.2) and a tracking driver, compiled.

A line is a closed polyline P_0 .. P_{n-1} with its arc length s_i and the lap-time estimate's
speed v_i at each vertex (the plan).

**The thesis's driver**, exactly as spec 7:

- progress tracking (7.1): with u the last node passed, a = unit(P_{u+1} - P_u), b = Q - P_u,
  s_progress = s(P_u) + (b . a) lengthScale_u, lengthScale_u = (s(P_{u+1}) - s(P_u)) /
  |P_{u+1} - P_u| (7.1; 1 on this project's polyline lines, where arc length is the chord);
  u advances when s_progress passes s(P_{u+1});
- throttle (7.2.1): x = (|v_target| - |v|) k_throttle clamped to [-1, 1], v_target the plan's
  speed at P_{u+1}; input sign(x) sqrt(|x|). The plan is the speed profile this car can drive
  on the line (reference.py, with `plan_grip`), as for the tracking driver: the lap-time
  estimate's point-mass profile asks for more than a two-axle car with load transfer has, and
  either driver following it spins or runs off at the first corners;
- steering (7.2.2): x = (unit(v) x unit(P(s_progress + k_target) - Q))_z, input
  sign(x) sqrt(|x|) (clamped to [-1, 1]).

**The tracking driver** (the default), of this project's design:

- the reference: the car model's speed profile on the line with mu times `plan_grip` (a
  margin for control: at its full grip the car has nothing left to correct a slide with) on
  the first lap; after each lap it re-plans with a grip fraction per vertex that it learns
  from the lap (`learned_grip`: more where the lap stayed clean, less where the car slid or
  came near an edge);
- speed: feed-forward of the reference's acceleration v dv/ds at the car's progress plus
  `t_preview` seconds, plus feedback k_v (v_plan - v); the wanted force m a + drag is turned
  into throttle (by the engine's force at full throttle in the current gear) or brake pedal (by
  the brakes' force, pressed further where an axle's ABS holds its share back, so that the other
  axle gives the rest, as the car model's braking limit assumes); the car's ABS and traction
  control (model.py) keep the tyres' cornering force: the driver is made for them. Load
  transfer caps that force: no more acceleration than leaves the front axle the load
  its share of the cornering force needs at `margin` of mu, no more braking than leaves the rear
  its share (and never forced acceleration when the rear is already at its limit);
- steering, after Kapania & Gerdes, "Design of a feedback-feedforward steering controller for
  accurate path tracking and stability at the limits of handling", Vehicle System Dynamics
  53 (2015): feed-forward atan(L kappa) plus the front minus the rear slip angle the plan's
  lateral force needs (kappa `t_steer` seconds ahead), feedback -k_p (e + x_la (dpsi +
  beta_ss)) on the lateral error e and the heading error dpsi against the plan's steady-state
  sideslip beta_ss, and optional yaw-rate damping k_r (r - v kappa); the slip angles are the
  Magic Formula's inverse at the axle's load with the tyre's curvature factor E
  (`tyre.slip_angle`: with E = 0 the AV21's rear slip, E = -1.41, came out 0.03 rad large,
  which the feedback held as 0.3-0.8 m inside the line through every steady turn). The
  line is read as the smooth curve through its vertices that its curvature describes: the
  vertex headings are that curve's tangents (`line_plan`) and e is taken from it, not from
  the chords (which cut inside it by kappa d^2 / 8 at a chord's middle), so that the
  feedback does not fight the feed-forward where the vertices are coarse or unevenly spaced.

Why by hand: these are the thesis's own algorithms and a small controller around this
project's model; no control library offers them for this car model and line format.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..track import loop_curvature
from ..tyre import side_force_share, slip_angle, slip_drag
from ..vehicle import G
from .model import (
    AEROF,
    AX,
    BRAKE,
    BRAKE_F,
    KDF,
    KDRAG,
    LF,
    LR,
    PSI,
    QLS,
    RD_BANK,
    RD_SLOPE,
    SMAX,
    STEER,
    TB,
    TBR,
    TC,
    TE,
    VX,
    VY,
    H,
    M,
    R,
    X,
    Y,
    drive_force,
    road_weight,
    steer_reach,
    weighed_axle_loads,
)

THESIS, TRACKING = 0, 1
DRIVERS = {"thesis": THESIS, "tracking": TRACKING}

#: driver parameters by name, in the order of the kernels' parameter vector, with defaults
THESIS_PARAMS = {"k_throttle": 0.211, "k_target": 10.7, "plan_grip": 0.62}
#: the thesis driver's parameters per benchmark car, and the room its default line leaves on
#: each side (m): the best of a seeded random search on the 13 shared tracks, 3 laps each
#: (k_target in [4, 35] m, k_throttle in [0.05, 3] log-uniform, plan_grip in [0.6, 0.95],
#: margin 0.6, 1.5 or 2.5 m; 80 draws per car, then 15 log-normal steps of 15 % around the
#: best), ranked by the number of drives that stay on the track throughout, then by the mean
#: gap to the prediction. Its aim at a point k_target ahead cuts every corner by metres, and
#: its sqrt laws have no gain to spare: it stays on the track only well below the car's grip
#: (61-75 % of it), and its laps are 21-33 % slower than the prediction.
THESIS_BY_CAR = {"formula": {"k_throttle": 0.201, "k_target": 4.73, "plan_grip": 0.745},
                 "gt": {"k_throttle": 0.211, "k_target": 10.7, "plan_grip": 0.62},
                 "road": {"k_throttle": 1.80, "k_target": 11.9, "plan_grip": 0.607}}
THESIS_MARGIN_M = 2.5
THESIS_MARGIN_BY_CAR = {"formula": 1.5, "gt": 2.5, "road": 2.5}
#: the tracking driver's; plan_grip 0.95: its first lap on the car model's speeds keeps 5 % of
#: the grip for control, the margin that is safe everywhere; a uniform 0.97 lost the line with
#: examples/hatch.toml (front drive, 0.5 m centre of gravity) on club, 0.98 on the demo's track
#: made from GPS, 0.99 went 0.5 m off the track on Budapest/gt. From there it learns, lap by
#: lap, where it may plan with more (learned_grip; learn_step 0: never): on the 13 shared
#: tracks x 3 cars its best of 8 laps is -0.01 to +1.28 % from the car model's prediction, its
#: first lap (a uniform 0.95) +0.05 to +3.49 % (bench/bench_car_model.py --all)
TRACKING_PARAMS = {"t_preview": 0.0, "k_v": 4.5, "t_steer": 0.08, "k_p": 0.125, "x_la": 23.5,
                   "k_r": 0.17, "plan_grip": 0.95, "margin": 1.0, "learn_step": 0.01,
                   "learn_max": 1.0, "learn_err_m": 0.25, "learn_clear_m": 0.25,
                   "learn_slip": 0.985, "learn_hold_m": 0.05, "learn_window_s": 3.0,
                   "learn_ramp": 0.0005, "learn_slide_m": 1.0, "learn_brake_mps": 0.1}


@njit(cache=True)
def locate(s, sl, length):
    """(segment, fraction along it) of arc length s on a closed line with vertex arc lengths
    sl (n + 1 of them, sl[n] = length), by bisection; s wraps."""
    s = s % length
    lo, hi = 0, sl.shape[0] - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if sl[mid] <= s:
            lo = mid
        else:
            hi = mid
    return lo, (s - sl[lo]) / (sl[lo + 1] - sl[lo])


@njit(cache=True)
def point_at(s, pts, sl, length):
    """The line's point at arc length s (wrapping)."""
    lo, f = locate(s, sl, length)
    j = (lo + 1) % pts.shape[0]
    return (pts[lo, 0] + f * (pts[j, 0] - pts[lo, 0]), pts[lo, 1] + f * (pts[j, 1] - pts[lo, 1]),
            lo, f)


@njit(cache=True)
def project(qx, qy, pts, sl, idx):
    """Nearest-segment projection of Q, searching from segment idx along the line (local, so
    a loop that passes near itself does not confuse it). Returns (segment, fraction along
    it, lateral offset to the left of the line, arc length)."""
    n = pts.shape[0]
    best_i, best_d2, best_f, best_lat = idx, 1e300, 0.0, 0.0
    for k in range(15):
        i = (idx + (k if k < 12 else 11 - k)) % n  # ahead first, then up to 3 back
        j = (i + 1) % n
        ex, ey = pts[j, 0] - pts[i, 0], pts[j, 1] - pts[i, 1]
        l2 = ex * ex + ey * ey
        f = ((qx - pts[i, 0]) * ex + (qy - pts[i, 1]) * ey) / l2
        fc = min(max(f, 0.0), 1.0)
        dx, dy = qx - pts[i, 0] - fc * ex, qy - pts[i, 1] - fc * ey
        d2 = dx * dx + dy * dy
        if d2 < best_d2 - 1e-12:
            best_i, best_d2, best_f = i, d2, fc
            best_lat = (ex * (qy - pts[i, 1]) - ey * (qx - pts[i, 0])) / math.sqrt(l2)
    s = sl[best_i] + best_f * (sl[best_i + 1] - sl[best_i])
    if s >= sl[n]:
        s -= sl[n]
    return best_i, best_f, best_lat, s


@njit(cache=True)
def _sqrt_sign(x):
    x = min(max(x, -1.0), 1.0)
    return math.copysign(math.sqrt(abs(x)), x)


@njit(cache=True)
def thesis_driver(state, track_state, pts, sl, v_plan, length, prm):
    """Spec 7.1-7.2. track_state = [u, lap, s_progress]; returns (throttle, steer)."""
    n = pts.shape[0]
    u = int(track_state[0])
    qx, qy = state[X], state[Y]
    j = (u + 1) % n
    ax_, ay_ = pts[j, 0] - pts[u, 0], pts[j, 1] - pts[u, 1]
    chord = math.sqrt(ax_ * ax_ + ay_ * ay_)
    scale = (sl[u + 1] - sl[u]) / chord  # lengthScale_u (7.1)
    d = ((qx - pts[u, 0]) * ax_ + (qy - pts[u, 1]) * ay_) / chord * scale
    s_prog = sl[u] + d
    if s_prog > sl[u + 1]:
        u += 1
        if u >= n:
            u = 0
            track_state[1] += 1
    track_state[0] = u
    track_state[2] = s_prog
    # throttle and brake (7.2.1)
    c, s = math.cos(state[PSI]), math.sin(state[PSI])
    vx_w = state[VX] * c - state[VY] * s
    vy_w = state[VX] * s + state[VY] * c
    v = math.sqrt(vx_w * vx_w + vy_w * vy_w)
    v_target = v_plan[(u + 1) % n]
    x = (abs(v_target) - v) * prm[0]
    throttle = _sqrt_sign(x)
    # steering (7.2.2)
    tx, ty, _i, _f = point_at(s_prog + prm[1], pts, sl, length)
    dx, dy = tx - qx, ty - qy
    dn = math.sqrt(dx * dx + dy * dy)
    if v > 1e-3:
        cx, cy = vx_w / v, vy_w / v
    else:
        cx, cy = c, s
    x = cx * (dy / dn) - cy * (dx / dn) if dn > 0.0 else 0.0
    return throttle, _sqrt_sign(x)


@njit(cache=True)
def plan_at(s, sl, arr, length):
    """A per-vertex quantity of the line, interpolated at arc length s."""
    lo, f = locate(s, sl, length)
    return arr[lo] + f * (arr[(lo + 1) % arr.shape[0]] - arr[lo])


@njit(cache=True)
def _slip(fy, fmax, fz, b0, fz0, p):
    """The slip angle at which the Magic Formula (its curvature factor E included: the AV21's
    -1.41 needs 0.03 rad less rear slip in a hairpin than E = 0 says, which the heading
    feedback's x_la turned into 0.7 m inside the line) gives lateral force fy of at most
    fmax, with the model's load-sensitive stiffness factor."""
    if fmax <= 0.0 or fz <= 0.0:
        return 0.0
    u = min(fy / fmax, 0.999)
    b = b0 * (fz0 / fz) ** p[QLS]
    return slip_angle(u, b, p[TC], p[TE])


@njit(cache=True)
def _cornering_drag(fy, fzf, fzr, mu, p):
    """The tyres' drag (N) in a steady turn with cornering force fy: each axle's share of it
    (front L_r / L, rear L_f / L) at the slip angle the Magic Formula needs at its load
    (`tyre.slip_drag`, with the load-sensitive stiffness factor)."""
    L = p[LF] + p[LR]
    f0, r0 = p[M] * G * p[LR] / L, p[M] * G * p[LF] / L
    bf = p[TB] * (f0 / max(fzf, 1.0)) ** p[QLS]
    br = p[TBR] * (r0 / max(fzr, 1.0)) ** p[QLS]
    return slip_drag(fy * p[LR] / L, mu * fzf, bf, p[TC], p[TE]) \
        + slip_drag(fy * p[LF] / L, mu * fzr, br, p[TC], p[TE])


@njit(cache=True)
def _brake_pedal(fb, state, fzf, fzr, mu, p):
    """The brake pedal (0-1) that gives the braking force fb where the ABS lets each axle
    brake only with what its friction ellipse leaves beside its present side force: the
    brakes split the pedal's force by the balance, so where one axle's ABS holds it back (the
    rear, cornering, at the entry of a turn) the pedal goes further for the other's, as the
    car model's braking limit assumes (each axle at most its share of the brakes' force and
    what its ellipse leaves). Without this the car brakes short of the plan there, arrives
    too fast and runs wide. (With the aids off a held-back axle would lock instead: the
    tracking driver is made for the ABS.)"""
    lf, lr = _axles_left(state, fzf, fzr, mu, p)
    bf = p[BRAKE_F] * p[BRAKE]
    br = (1.0 - p[BRAKE_F]) * p[BRAKE]
    u = fb / p[BRAKE]  # both axles within their ellipses
    uf, ur = lf / bf if bf > 0.0 else 1e300, lr / br if br > 0.0 else 1e300
    if u > ur and ur <= uf:  # the rear's ABS holds first
        u = (fb - lr) / bf if bf > 0.0 else 1.0
        if u > uf:
            u = 1.0  # both held: the pedal cannot give more
    elif u > uf:  # the front's first
        u = (fb - lf) / br if br > 0.0 else 1.0
        if u > ur:
            u = 1.0
    return min(max(u, 0.0), 1.0)


@njit(cache=True)
def _axles_left(state, fzf, fzr, mu, p):
    """(front, rear) longitudinal force each axle's friction ellipse leaves beside the side
    force of its present slip angle (the Magic Formula at its load, peak mu F_z), N."""
    vx = max(state[VX], 1.0)
    L = p[LF] + p[LR]
    af = math.atan2(state[VY] + p[LF] * state[R], vx) - state[STEER]
    ar = math.atan2(state[VY] - p[LR] * state[R], vx)
    bf = p[TB] * (p[M] * G * p[LR] / L / max(fzf, 1.0)) ** p[QLS]
    br = p[TBR] * (p[M] * G * p[LF] / L / max(fzr, 1.0)) ** p[QLS]
    cf, cr = mu * fzf, mu * fzr
    yf = cf * side_force_share(abs(af), bf, p[TC], p[TE])
    yr = cr * side_force_share(abs(ar), br, p[TC], p[TE])
    return math.sqrt(max(cf * cf - yf * yf, 0.0)), math.sqrt(max(cr * cr - yr * yr, 0.0))


@njit(cache=True, inline="always")
def _road_side(v, kap, rd):
    """The side force per unit mass (signed, to the left) a ground curvature kap asks of the
    tyres at speed v on the 3-D road rd (`model.road_under`), the lap-time model's
    v^2 kap cos^2(slope) cos(bank) + g cos(slope) sin(bank) (the banking carries part of it,
    or adds to it)."""
    ct = math.cos(rd[RD_SLOPE])
    return v * v * kap * ct * ct * math.cos(rd[RD_BANK]) + G * ct * math.sin(rd[RD_BANK])


@njit(cache=True, inline="always")
def _side_force(m, v, kap, rd):
    """The side force (N, magnitude) a curvature kap asks of the tyres at speed v: m v^2
    |kap| on a flat road (rd empty), m |`_road_side`| on a 3-D one."""
    if rd.shape[0] == 0:
        return m * v * v * abs(kap)
    return m * abs(_road_side(v, kap, rd))


@njit(cache=True)
def tracking_driver(state, seg, frac, s_now, lat, sl, v_plan, a_plan, k_plan, hd_plan, length, prm,
                    p, gears, rpm_t, torque_t, mu, rd):
    """The tracking driver on segment seg (fraction frac along it) at progress s_now (arc
    length) and lateral offset lat (left of the line positive), on a flat road (rd empty) or
    the 3-D road rd under the car (`model.road_under`: it knows the weight and side force
    the road gives, and gravity along it). Returns (throttle, steer input)."""
    t_prev, k_v, t_steer, k_p, x_la, k_r, margin = prm[0], prm[1], prm[2], prm[3], prm[4], \
        prm[5], prm[7]
    vx, vy = state[VX], state[VY]
    v = math.sqrt(vx * vx + vy * vy)
    # speed: feed-forward plus feedback
    sp = s_now + max(v, 1.0) * t_prev
    v_ref = plan_at(sp, sl, v_plan, length)
    a_ff = plan_at(sp, sl, a_plan, length)
    a_cmd = a_ff + k_v * (v_ref - v)
    force = p[M] * a_cmd + p[KDRAG] * v * v
    kap = plan_at(s_now, sl, k_plan, length)
    gw = road_weight(v * v, vx, state[R], rd)  # the weight per unit mass normal to the road
    if rd.shape[0] > 0:
        force += p[M] * G * math.sin(rd[RD_SLOPE])  # a climb asks for more drive
    fzf, fzr = weighed_axle_loads(v * v, state[AX], p, gw)
    L = p[LF] + p[LR]
    # load transfer: accelerating unloads the front axle, braking the rear; keep each axle's
    # load above what its share of the cornering force needs (else the car runs wide on
    # power or spins under braking)
    m = p[M]
    fy = _side_force(m, v, kap, rd)
    need_f = fy * p[LR] / L / (mu * margin)
    need_r = fy * p[LF] / L / (mu * margin)
    dff = p[KDF] * v * v
    ax_max = (m * gw * p[LR] / L + dff * p[AEROF] - need_f) * L / (m * p[H])
    ax_min = -(m * gw * p[LF] / L + dff * (1.0 - p[AEROF]) - need_r) * L / (m * p[H])
    # the drag: the air's, and the tyres' while cornering (each axle's side force, across a
    # wheel that runs at a slip angle to its path, resists the motion by |F_y| sin a, as the
    # car model charges it): the drive gives both, and the cap on accelerating is on the net
    # acceleration. The cap on braking lets the car coast, the tyres' drag slowing it: where
    # the rear is at its limit and the car too fast, holding the speed against that drag
    # would keep it too fast (the gt on club at 0.98 of its grip: 1.3 m/s over, 16 m wide)
    air = p[KDRAG] * v * v
    drag = air + _cornering_drag(fy, fzf, fzr, mu, p)
    force += drag - air
    force = min(max(force, m * min(ax_min, 0.0) + air), m * max(ax_max, 0.0) + drag)
    if force >= 0.0:
        full = drive_force(vx, state, p, gears, rpm_t, torque_t, 1.0)
        throttle = force / full if full > 0.0 else 1.0
    else:
        throttle = -_brake_pedal(-force, state, fzf, fzr, mu, p)
    # steering (Kapania & Gerdes 2015, "lookahead" feedback-feedforward): feed-forward of the
    # curvature, kinematic plus the tyres' slip angles for the lateral force it needs; feedback
    # on the lateral error projected x_la ahead along the heading error, the heading error
    # taken against the steady-state sideslip beta_ss of the plan (not the measured one, whose
    # fast response to the steering would close a loop that chatters), plus yaw-rate damping
    ks = plan_at(s_now + v * t_steer, sl, k_plan, length)
    fy_need = _side_force(p[M], v, ks, rd)
    slip_f = _slip(fy_need * p[LR] / L, mu * fzf, fzf, p[TB], p[M] * G * p[LR] / L, p)
    slip_r = _slip(fy_need * p[LF] / L, mu * fzr, fzr, p[TBR], p[M] * G * p[LF] / L, p)
    n = hd_plan.shape[0]
    h0 = hd_plan[seg]
    dh = (hd_plan[(seg + 1) % n] - h0 + math.pi) % (2.0 * math.pi) - math.pi
    hd = h0 + frac * dh  # the vertex headings interpolated: no jump from segment to segment
    dpsi = (state[PSI] - hd + math.pi) % (2.0 * math.pi) - math.pi
    if rd.shape[0] > 0:  # the rear's slip for its share of the side force the road asks
        ct = math.cos(rd[RD_SLOPE])
        side = _road_side(v, kap, rd)
        beta_ss = p[LR] * kap * ct * ct * math.cos(rd[RD_BANK]) - math.copysign(
            _slip(p[M] * abs(side) * p[LF] / L, mu * fzr, fzr, p[TBR], p[M] * G * p[LF] / L,
                  p), side)
    else:
        beta_ss = p[LR] * kap - math.copysign(_slip(p[M] * v * v * abs(kap) * p[LF] / L,
                                                    mu * fzr, fzr, p[TBR],
                                                    p[M] * G * p[LF] / L, p), kap)
    # the lateral error from the smooth curve through the vertices that the curvature
    # describes, not from the chord: a chord of length d cuts inside the arc by
    # kappa d^2 f (1 - f) / 2 at the fraction f along it (0.17 m on Norisring's hairpin, where
    # following the chords put the car half a metre inside the line at the apex)
    d = sl[seg + 1] - sl[seg]
    e = lat + 0.5 * kap * d * d * frac * (1.0 - frac)
    if rd.shape[0] > 0:
        # on a 3-D road the yaw rate is about the road's normal, cos^2(slope) cos(bank) of the
        # ground's, and the tyres' side force may point up the banking in a slow turn
        ct = math.cos(rd[RD_SLOPE])
        cs = ct * ct * math.cos(rd[RD_BANK])
        delta = math.atan(L * ks * cs) + math.copysign(slip_f - slip_r, _road_side(v, ks, rd)) \
            - k_p * (e + x_la * (dpsi + beta_ss)) - k_r * (state[R] - v * kap * cs)
    else:
        delta = math.atan(L * ks) + math.copysign(slip_f - slip_r, ks) \
            - k_p * (e + x_la * (dpsi + beta_ss)) - k_r * (state[R] - v * kap)
    # never past the front tyres' peak: more lock there only loses cornering force
    beta_f = math.atan2(vy + p[LF] * state[R], max(vx, 1.0))
    peak = slip_angle(1.0, p[TB] * (p[M] * G * p[LR] / L / max(fzf, 1.0)) ** p[QLS], p[TC],
                      p[TE])
    delta = min(max(delta, beta_f - peak), beta_f + peak)
    return throttle, delta / (p[SMAX] * steer_reach(v, p))


@njit(cache=True)
def _usage(alpha, b, p):
    """The Magic Formula's force at slip angle alpha as a fraction of its peak, rising on
    past the peak (2 - the fraction there), so that it orders slip angles."""
    peak = slip_angle(1.0, b, p[TC], p[TE])
    f = side_force_share(abs(alpha), b, p[TC], p[TE])
    return f if abs(alpha) <= peak else 2.0 - f


@njit(cache=True)
def tyre_usage(state, p, rd):
    """(front, rear) axle's cornering force as a fraction of its peak at its load (1: the
    peak; past it, more, though the force falls: the front pushes, the rear lets go), from the
    axles' slip angles and the Magic Formula (E = 0 for the peak's slip angle), on the road rd
    under the car (`model.road_under`; empty: flat). The learning driver watches the rear's
    (drive.py)."""
    vx = max(state[VX], 1.0)
    v2 = state[VX] ** 2 + state[VY] ** 2
    fzf, fzr = weighed_axle_loads(v2, state[AX], p, road_weight(v2, state[VX], state[R], rd))
    L = p[LF] + p[LR]
    af = math.atan2(state[VY] + p[LF] * state[R], vx) - state[STEER]
    ar = math.atan2(state[VY] - p[LR] * state[R], vx)
    bf = p[TB] * (p[M] * G * p[LR] / L / max(fzf, 1.0)) ** p[QLS]
    br = p[TBR] * (p[M] * G * p[LF] / L / max(fzr, 1.0)) ** p[QLS]
    return _usage(af, bf, p), _usage(ar, br, p)


def line_plan(points: np.ndarray, v_mps: np.ndarray) -> tuple[np.ndarray, ...]:
    """(points, s with the closing length, v, a = v dv/ds, signed curvature, heading) at the
    vertices of a closed line, the arrays the drivers read."""
    pts = np.ascontiguousarray(points, dtype=np.float64)
    nxt = np.roll(pts, -1, axis=0)
    seg = nxt - pts
    d = np.hypot(seg[:, 0], seg[:, 1])
    sl = np.concatenate([[0.0], np.cumsum(d)])
    v = np.ascontiguousarray(v_mps, dtype=np.float64)
    a = (np.roll(v, -1) ** 2 - v**2) / (2.0 * d)
    # the heading at each vertex: the tangent there of the circle through the vertex and its
    # two neighbours, the incoming chord's heading turned by the share d_in / (d_in + d_out)
    # of the turn to the outgoing one. (The chord from the vertex before to the one after is
    # the tangent at the middle of that arc, kappa (d_out - d_in) / 2 off the vertex's where
    # the segments differ in length: 0.03 rad on Norisring's line, which the heading feedback's
    # x_la turned into 0.09 rad of steering and the formula car's rear past its peak.)
    out_h = np.arctan2(seg[:, 1], seg[:, 0])
    in_h = np.roll(out_h, 1)
    d_in = np.roll(d, 1)
    turn = (out_h - in_h + np.pi) % (2.0 * np.pi) - np.pi
    heading = in_h + turn * d_in / (d_in + d)
    return pts, sl, v, a, loop_curvature(pts), heading



#: the rear tyres' usage (fraction of the peak force) on the first lap above which the learning
#: never raises the grip there: the safe margin already takes the car to its limit
REAR_AT_PEAK = 0.995
#: the columns of the per-vertex evidence a lap leaves (drive.py's loop fills them)
STAT_ERR, STAT_ROOM, STAT_SLIP_F, STAT_SLIP_R, STAT_BRAKE_OVER = range(5)


def lap_stats(n: int) -> np.ndarray:
    """An empty record of a lap's per-vertex evidence: (n, 5), the maxima at 0 (the speed
    over the plan at a full brake pedal: -inf), the room at +inf (a vertex the car did not
    reach keeps them)."""
    out = np.zeros((n, 5))
    out[:, STAT_BRAKE_OVER] = -np.inf
    out[:, STAT_ROOM] = np.inf
    return out


def _ahead(flag: np.ndarray, sl: np.ndarray, reach: np.ndarray) -> np.ndarray:
    """Per vertex i: whether a flagged vertex lies within reach[i] ahead of it along the closed
    line (vertex arc lengths sl, n + 1 of them) or at it."""
    n = flag.shape[0]
    length = sl[-1]
    at = sl[:-1][flag]
    if at.size == 0:
        return np.zeros(n, dtype=bool)
    marks = np.concatenate([at, at + length])
    j = np.searchsorted(marks, sl[:-1])
    return marks[np.minimum(j, marks.size - 1)] - sl[:-1] <= reach


def learned_grip(grip: np.ndarray, cap: np.ndarray, stats: np.ndarray, first: np.ndarray,
                 sl: np.ndarray, v_mps: np.ndarray, prm: dict[str, float]
                 ) -> tuple[np.ndarray, np.ndarray]:
    """The tracking driver's lesson from a lap (iterative learning, as Kapania and Gerdes's
    Shelley learns a track lap by lap): the fraction of the grip its next lap plans with at
    each vertex of the line, from the lap's per-vertex evidence `stats` (lap_stats) and the
    first lap's `first` (planned at plan_grip, the margin that is safe everywhere).

    - trouble within `learn_window_s` of driving after a vertex (where a too-fast entry shows):
      the lateral error grew `learn_err_m` over the first lap's (over `learn_slide_m` where the
      first lap itself slid wider, with a tyre past its peak force: a slide is trouble on any
      lap; a line as wide as the first lap's with the tyres below their peak is not: the
      formula car's steering lock at Norisring's first hairpin), or the footprint came within
      `learn_clear_m` of an edge (and 5 cm nearer than on the first lap): its grip drops below
      plan_grip by `learn_step` and stays at most there;
    - a warning within half that window: the rear tyres past `learn_slip` of their peak force
      and more than on the first lap, or within 0.5 % of it already on the first lap (a car
      that the safe margin takes to its limit there: examples/hatch.toml on club), the error
      or the edge `learn_hold_m` worse than on the first lap, or the footprint nearer an edge
      than on the first lap and within `learn_hold_m` of it (where the first lap passed
      close, 5 cm worse is beyond the edge: Norisring/gt's hairpin, 5 mm on lap 5), or the
      car more than `learn_brake_mps` above the plan's speed with the brake pedal full down
      (the plan asks for more braking than the ABS finds: the AV21 on the flat Mount
      Panorama at 0.96 of its grip, trail-braking into the hairpin at 1.75 km, slid 6 m wide
      at 0.97; on any lap, the first included: measured against the first lap's, the gt at
      Norisring's hairpin went 0.2 mm over the edge): its grip stays where it is, for good;
    - elsewhere it rises by `learn_step`, up to `learn_max`.

    The ceilings change by at most `learn_ramp` per metre along the line (a step in the grip
    would ask for braking in the middle of a corner), and never fall below plan_grip less five
    steps. Returns (grip, ceiling)."""
    step = prm["learn_step"]
    err, room, rear = stats[:, STAT_ERR], stats[:, STAT_ROOM], stats[:, STAT_SLIP_R]
    err0, room0, rear0 = first[:, STAT_ERR], first[:, STAT_ROOM], first[:, STAT_SLIP_R]
    window = v_mps * prm["learn_window_s"]
    # trouble: the car left the line or came close to an edge; grip falls there
    past_peak = np.maximum(stats[:, STAT_SLIP_F], rear) > 1.0
    slid = (err > err0 + prm["learn_err_m"]) \
        | ((err > np.minimum(err0, prm["learn_slide_m"]) + prm["learn_err_m"]) & past_peak)
    bad = _ahead(slid | (room < np.minimum(prm["learn_clear_m"], room0 - 0.05)), sl, window)
    # a warning: the rear near its peak, the error or the room a little worse than on the
    # first lap; grip stays where it is
    warn = _ahead(((rear > prm["learn_slip"]) & ((rear > rear0 + 0.01) | (rear0 > REAR_AT_PEAK)))
                  | (err > err0 + prm["learn_hold_m"]) | (room < room0 - prm["learn_hold_m"])
                  | ((room < room0) & (room < prm["learn_hold_m"]))
                  | (stats[:, STAT_BRAKE_OVER] > prm["learn_brake_mps"]),
                  sl, 0.5 * window)
    # trouble sends the grip below the first lap's at once (the first lap was clean there)
    low = np.minimum(grip, prm["plan_grip"]) - step
    cap = np.where(bad, np.minimum(cap, low), np.where(warn, np.minimum(cap, grip), cap))
    cap = _ramped(np.maximum(cap, prm["plan_grip"] - 5.0 * step), sl, prm["learn_ramp"])
    grip = np.minimum(np.where(bad, low, grip + step), cap)
    return grip, cap


def _ramped(cap: np.ndarray, sl: np.ndarray, per_m: float) -> np.ndarray:
    """The largest values <= cap that change by at most per_m per metre along the closed line
    (a dip in the ceiling spreads to its neighbours: a step in the grip would ask for a step in
    the speed, braking in the middle of a corner)."""
    d = np.diff(sl)
    out = cap.copy()
    n = out.shape[0]
    for _ in range(2):  # twice round: the closing segment carries the ramp across the start
        for i in range(1, n + 1):
            out[i % n] = min(out[i % n], out[i - 1] + per_m * d[i - 1])
        for i in range(n - 1, -1, -1):
            out[i] = min(out[i], out[(i + 1) % n] + per_m * d[i])
    return out
