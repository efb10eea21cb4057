"""The car: a dynamic single-track (bicycle) model, compiled with numba.

States (body frame, x forward, y to the left, yaw counter-clockwise): position, yaw, the
velocities vx and vy, the yaw rate r, the road-wheel steering angle, the gear. Per step:

- **Aero** (thesis 2.9, 2.12): drag 1/2 rho S c_d v^2 against the motion, downforce
  1/2 rho S c_df v^2 on the axles by `aero_front_fraction`.
- **Axle loads**: static share by the centre of gravity plus longitudinal load transfer
  m a_x h / L (a_x of the previous step, which avoids an algebraic loop). Lateral load transfer
  is not modelled: with D = mu F_z the tyre's peak force is linear in its load, so moving load
  from the inner to the outer wheel does not change an axle's grip (a load-sensitive tyre would
  lose some; the optimizer's point mass assumes none either).
- **Tyres**: lateral force from Pacejka's Magic Formula of the slip angle with D = mu F_z (the
  peak friction is the vehicle's mu, times the track's `mu_scale` under the car); the
  longitudinal force is what engine and brakes ask for, clipped to mu F_z; combined slip by the
  friction ellipse, F_y = F_y0 sqrt(1 - (F_x / mu F_z)^2); with the driving aids on (ABS and
  traction control) the longitudinal force is instead cut to sqrt((mu F_z)^2 - F_y0^2), so
  braking or power never takes the cornering force away. Wheel spin is not a state (a wheel's
  rotation is about a hundred times faster than the chassis and would need a far smaller time
  step); a demand beyond grip saturates and takes the lateral force away, which is how
  too much throttle or brake in a corner shows.
- **Engine and gearbox**: torque = torque curve(rpm) x throttle; automatic shifting at
  `shift_up_rpm` / `shift_down_rpm` (only where the other gear's rpm is in range; also down
  where the lower gear would be under shift_up_rpm `shift_down_margin_mps` faster), no drive
  during `shift_time_s`, a rev limiter; the clutch slips below the curve's lowest rpm. The CVT
  mode gives drive force P / v at full throttle, the optimizer's constant power (5.4).
- **Brakes**: the pedal times `brake_force_n`, split by `brake_front_fraction`.
- **A 3-D road** (`step`'s `road`: the slope, banking, vertical curvature and heading of the
  track under the car, `racingline.road`): the body frame lies in the road plane and the yaw
  rate r is about the road's normal; gravity's share in that plane (g sin(slope) along the
  track, g cos(slope) sin(bank) across it) acts on the car; the weight on the axles is
  g cos(slope) cos(bank) per unit mass, plus kappa_v cos(bank) v^2 and the share of the turn's
  acceleration that the banking turns into load (v_x r tan(bank)), as the lap-time model's
  normal load (`racingline.road`); the ground-plane motion is the road-plane velocity along
  and across the track scaled by cos(slope) and cos(bank). A flat road (an empty array)
  runs the flat equations bit for bit.
- **Integrator**: Heun's method (second order) at a fixed step (default 1 ms); below 1 m/s the
  slip angles use vx = 1 m/s and the lateral forces fade out, so the car can start from rest.

Inputs, as the thesis's (6, SetThrottleInput / SetSteeringInput): throttle in [-1, 1] (below 0
brakes with that pedal pressure) and steering in [-1, 1] of `steer_max_rad` times the speed
curve (`steer_speed_kmh`, `steer_speed_factor`; UE4's vehicle template's by default),
positive to the left (counter-clockwise, this project's right-handed frame; the thesis's
Unreal Engine frame is left-handed, hence its "negative = left").
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..dynamics import DRIVES, dynamics_for
from ..errors import InputError
from ..road import road_of
from ..track import Track
from ..vehicle import RHO, G

# car parameter vector
M, IZ, LF, LR, H, MU, KDRAG, KDF, AEROF, TB, TC, TE, SMAX, SRATE, DRIVE, CVT, FINAL, RW, \
    UP, DOWN, SHIFT_T, BRAKE, BRAKE_F, POWER, TBR, QLS, N_STEER, DOWN_MARGIN = range(28)
STEER_CURVE = 28  # then N_STEER speeds (m/s) and N_STEER factors
MAX_STEER_KEYS = 8
N_CAR = STEER_CURVE + 2 * MAX_STEER_KEYS
# state vector
X, Y, PSI, VX, VY, R, STEER, GEAR, SHIFT_LEFT, AX, RPM = range(11)
N_STATE = 11

VX_MIN = 1.0  # m/s: below it the slip angles use this speed and lateral forces fade


def car_arrays(vehicle) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(parameters, gear ratios, engine rpm, torque in N m) of a Vehicle, for the kernels; the
    steering's speed curve rides in the parameter vector (STEER_CURVE, up to 8 keys)."""
    d = dynamics_for(vehicle)
    p = np.zeros(N_CAR)
    m = vehicle.mass_kg
    p[M] = m
    p[IZ] = d.yaw_inertia_kgm2
    p[LF] = d.wheelbase_m * (1.0 - d.front_weight_fraction)
    p[LR] = d.wheelbase_m * d.front_weight_fraction
    p[H] = d.cg_height_m
    p[MU] = vehicle.mu
    p[KDRAG] = 0.5 * RHO * vehicle.frontal_area_m2 * vehicle.drag_coefficient
    p[KDF] = 0.5 * RHO * vehicle.frontal_area_m2 * vehicle.downforce_coefficient
    p[AEROF] = d.aero_front_fraction
    p[TB], p[TBR], p[TC], p[TE] = d.tyre_b, d.tyre_b_rear, d.tyre_c, d.tyre_e
    p[QLS] = d.tyre_load_sensitivity
    p[SMAX], p[SRATE] = d.steer_max_rad, d.steer_rate_radps
    p[DRIVE] = DRIVES.index(d.drive)
    p[CVT] = 1.0 if d.transmission == "cvt" else 0.0
    p[FINAL], p[RW] = d.final_drive, d.wheel_radius_m
    p[UP], p[DOWN], p[SHIFT_T] = d.shift_up_rpm, d.shift_down_rpm, d.shift_time_s
    p[DOWN_MARGIN] = d.shift_down_margin_mps
    p[BRAKE], p[BRAKE_F] = d.brake_force_n, d.brake_front_fraction
    p[POWER] = vehicle.power_w
    keys = len(d.steer_speed_kmh)
    if keys > MAX_STEER_KEYS:
        raise InputError(f"vehicle '{vehicle.name}': at most {MAX_STEER_KEYS} steer_speed_kmh keys")
    p[N_STEER] = keys
    p[STEER_CURVE:STEER_CURVE + keys] = np.array(d.steer_speed_kmh) / 3.6
    p[STEER_CURVE + MAX_STEER_KEYS:STEER_CURVE + MAX_STEER_KEYS + keys] = d.steer_speed_factor
    rpm = np.array(d.engine_rpm, dtype=np.float64)
    shape = np.array(d.torque_shape, dtype=np.float64)
    # the torque curve scaled so that its largest power (sampled finely) is the vehicle's
    fine = np.linspace(rpm[0], rpm[-1], 2001)
    peak = float(np.max(np.interp(fine, rpm, shape) * fine * 2.0 * math.pi / 60.0))
    torque = shape * vehicle.power_w / peak
    return p, np.array(d.gear_ratios, dtype=np.float64), rpm, torque


@njit(cache=True)
def _interp(x, xs, ys):
    n = xs.shape[0]
    if x <= xs[0]:
        return ys[0]
    if x >= xs[n - 1]:
        return ys[n - 1]
    i = 0
    while xs[i + 1] < x:
        i += 1
    f = (x - xs[i]) / (xs[i + 1] - xs[i])
    return ys[i] + f * (ys[i + 1] - ys[i])


@njit(cache=True)
def steer_reach(v, p):
    """The steering input's reach at speed v: the fraction of steer_max_rad (the speed curve)."""
    k = int(p[N_STEER])
    s0 = STEER_CURVE
    f0 = STEER_CURVE + MAX_STEER_KEYS
    if v <= p[s0]:
        return p[f0]
    for i in range(k - 1):
        if v <= p[s0 + i + 1]:
            t = (v - p[s0 + i]) / (p[s0 + i + 1] - p[s0 + i])
            return p[f0 + i] + t * (p[f0 + i + 1] - p[f0 + i])
    return p[f0 + k - 1]


@njit(cache=True)
def engine_rpm(vx, gear, p, gears):
    return max(vx, 0.0) / p[RW] * gears[gear] * p[FINAL] * 30.0 / math.pi


@njit(cache=True)
def down_shift_due(vx, gear, p, gears):
    """Does the automatic want a lower gear than `gear` (> 0) at speed vx: its rpm under
    `shift_down_rpm`, or (`shift_down_margin_mps`) the lower gear under `shift_up_rpm` even
    that much faster?"""
    if engine_rpm(vx, gear, p, gears) < p[DOWN]:
        return True
    return p[DOWN_MARGIN] > 0.0 and engine_rpm(vx + p[DOWN_MARGIN], gear - 1, p, gears) < p[UP]


def start_gear(v: float, p: np.ndarray, gears: np.ndarray) -> int:
    """The lowest gear whose rpm at speed v is below the up-shift point (the top gear if
    none is)."""
    g = 0
    while g < len(gears) - 1 and engine_rpm(v, g, p, gears) > p[UP]:
        g += 1
    return g


@njit(cache=True)
def drive_force(vx, state, p, gears, rpm_t, torque_t, throttle):
    """Drive force at the driven wheels for this throttle (>= 0) in the current gear, N."""
    if throttle <= 0.0:
        return 0.0
    if p[CVT] > 0.5:
        return throttle * p[POWER] / max(vx, VX_MIN)
    if state[SHIFT_LEFT] > 0.0:
        return 0.0
    g = int(state[GEAR])
    rpm = engine_rpm(vx, g, p, gears)
    if rpm > rpm_t[rpm_t.shape[0] - 1]:
        return 0.0  # rev limiter
    torque = _interp(max(rpm, rpm_t[0]), rpm_t, torque_t)
    return throttle * torque * gears[g] * p[FINAL] / p[RW]


@njit(cache=True)
def axle_loads(v2, ax, p):
    """(front, rear) normal loads, N, at speed^2 v2 and longitudinal acceleration ax."""
    return weighed_axle_loads(v2, ax, p, G)


@njit(cache=True, inline="always")
def weighed_axle_loads(v2, ax, p, gn):
    """`axle_loads` under the weight gn per unit mass normal to the road (g on a flat one)."""
    L = p[LF] + p[LR]
    m = p[M]
    fdf = p[KDF] * v2
    fzf = m * gn * p[LR] / L - m * ax * p[H] / L + fdf * p[AEROF]
    fzr = m * gn * p[LF] / L + m * ax * p[H] / L + fdf * (1.0 - p[AEROF])
    return max(fzf, 0.0), max(fzr, 0.0)


#: the road under the car (`step`'s `road`): slope, banking (rad), vertical curvature (1/m),
#: the track's heading (rad)
RD_SLOPE, RD_BANK, RD_KV, RD_HEADING = range(4)
N_ROAD = 4


@njit(cache=True, inline="always")
def road_weight(v2, vx, r, road):
    """The weight per unit mass normal to the road at speed^2 v2, forward speed vx and yaw
    rate r: g on a flat road (road empty); on a 3-D one g cos(slope) cos(bank) + kappa_v
    cos(bank) v^2 - v_x r tan(bank) (the turn's share the banking makes load)."""
    if road.shape[0] == 0:
        return G
    cb = math.cos(road[RD_BANK])
    return G * math.cos(road[RD_SLOPE]) * cb + road[RD_KV] * cb * v2 \
        - vx * r * math.tan(road[RD_BANK])


def road_arrays(track: Track) -> np.ndarray:
    """The simulator's road at each of `track`'s vertices (`model.N_ROAD` rows: slope,
    banking, vertical curvature as `road.road_of` gives them, and the track's heading); an
    empty array for a flat track."""
    road = road_of(track)
    if road is None:
        return np.zeros((0, track.n))
    t = track.tangents
    out = np.empty((N_ROAD, track.n))
    out[RD_SLOPE] = road.slope_rad
    out[RD_BANK] = road.banking_rad
    out[RD_KV] = road.vertical_curvature_1pm
    out[RD_HEADING] = np.arctan2(t[:, 1], t[:, 0])
    return out


@njit(cache=True, inline="always")
def road_under(troad, i, j, f, out):
    """The road at fraction f from vertex i to j of `road_arrays` into out (the heading's
    difference taken the short way round)."""
    for k in range(troad.shape[0]):
        a = troad[k, i]
        b = troad[k, j]
        if k == RD_HEADING:
            b = a + math.atan2(math.sin(b - a), math.cos(b - a))
        out[k] = a + f * (b - a)


@njit(cache=True)
def _magic(alpha, b, p):
    ba = b * alpha
    return math.sin(p[TC] * math.atan(ba - p[TE] * (ba - math.atan(ba))))


@njit(cache=True)
def _ellipse(fx, fy0, fmax, aids):
    """An axle's (longitudinal, lateral) force on its friction ellipse of radius fmax."""
    if fmax <= 0.0:
        return 0.0, 0.0
    if aids:
        cap = math.sqrt(max(0.0, fmax * fmax - fy0 * fy0))
        return min(max(fx, -cap), cap), fy0
    fx = min(max(fx, -fmax), fmax)
    return fx, fy0 * math.sqrt(max(0.0, 1.0 - (fx / fmax) ** 2))


@njit(cache=True)
def _derivs(vx, vy, r, psi, delta, fdrive, fbrake, ax, mu, aids, p, road, out):
    """d/dt of (x, y, psi, vx, vy, r) into out[0:6] on a flat road (road empty) or on the
    3-D road `road` (N_ROAD values under the car); returns the longitudinal acceleration the
    tyres and the air give (what transfers load)."""
    v2 = vx * vx + vy * vy
    v = math.sqrt(v2)
    road3 = road.shape[0] > 0
    fzf, fzr = weighed_axle_loads(v2, ax, p, road_weight(v2, vx, r, road))
    vxe = max(vx, VX_MIN)
    af = math.atan2(vy + p[LF] * r, vxe) - delta
    ar = math.atan2(vy - p[LR] * r, vxe)
    muf = mu * fzf
    mur = mu * fzr
    # load sensitivity: the stiffness factor falls as the load rises above the static load
    L = p[LF] + p[LR]
    f0 = p[M] * G * p[LR] / L
    r0 = p[M] * G * p[LF] / L
    bf = p[TB] * (f0 / fzf) ** p[QLS] if fzf > 0.0 else p[TB]
    br = p[TBR] * (r0 / fzr) ** p[QLS] if fzr > 0.0 else p[TBR]
    fyf0 = -_magic(af, bf, p) * muf
    fyr0 = -_magic(ar, br, p) * mur
    drive = int(p[DRIVE])
    if drive == 0:
        fxf, fxr = 0.0, fdrive
    elif drive == 1:
        fxf, fxr = fdrive, 0.0
    else:
        share = fzf / (fzf + fzr) if fzf + fzr > 0.0 else 0.5
        fxf, fxr = fdrive * share, fdrive * (1.0 - share)
    if fbrake > 0.0 and vx > 0.0:
        fxf -= fbrake * p[BRAKE_F]
        fxr -= fbrake * (1.0 - p[BRAKE_F])
    # friction ellipse per axle. Without aids the longitudinal demand comes first and the
    # lateral force gets what is left (a locked or spinning wheel does not steer); with ABS
    # and traction control (aids) each axle's longitudinal force is cut to what the ellipse
    # leaves beside the lateral force of its slip angle, as slip control does wheel by wheel
    fxf, fyf = _ellipse(fxf, fyf0, muf, aids)
    fxr, fyr = _ellipse(fxr, fyr0, mur, aids)
    fade = min(1.0, v / VX_MIN)
    fyf *= fade
    fyr *= fade
    cd, sd = math.cos(delta), math.sin(delta)
    fd = p[KDRAG] * v
    fx = fxf * cd - fyf * sd + fxr - fd * vx
    fy = fxf * sd + fyf * cd + fyr - fd * vy
    mz = p[LF] * (fxf * sd + fyf * cd) - p[LR] * fyr
    m = p[M]
    out[5] = mz / p[IZ]
    if road3:
        # gravity in the road plane, along and across the track, into the body frame (at the
        # car's heading to the track); the ground-plane velocity from the road plane's
        cb = math.cos(road[RD_BANK])
        ct = math.cos(road[RD_SLOPE])
        rel = psi - road[RD_HEADING]
        cr, sr = math.cos(rel), math.sin(rel)
        g_t = -G * math.sin(road[RD_SLOPE])
        g_n = -G * ct * math.sin(road[RD_BANK])
        u_t = (vx * cr - vy * sr) * ct
        u_n = (vx * sr + vy * cr) * cb
        ch, sh = math.cos(road[RD_HEADING]), math.sin(road[RD_HEADING])
        out[0] = u_t * ch - u_n * sh
        out[1] = u_t * sh + u_n * ch
        out[2] = r / (ct * cb)
        out[3] = fx / m + vy * r + g_t * cr + g_n * sr
        out[4] = fy / m - vx * r - g_t * sr + g_n * cr
        return fx / m
    c, s = math.cos(psi), math.sin(psi)
    out[0] = vx * c - vy * s
    out[1] = vx * s + vy * c
    out[2] = r
    out[3] = fx / m + vy * r
    out[4] = fy / m - vx * r
    return fx / m


@njit(cache=True)
def step(state, p, gears, rpm_t, torque_t, throttle, steer, mu, aids, dt, k1, k2, road):
    """Advance `state` by dt in place under the inputs throttle, steer in [-1, 1] and the
    local friction coefficient mu; aids: ABS and traction control on. k1, k2: scratch
    arrays of 6. `road`: the 3-D road under the car (N_ROAD values; empty: flat)."""
    throttle = min(max(throttle, -1.0), 1.0)
    steer = min(max(steer, -1.0), 1.0)
    # steering actuator: towards the command at most steer_rate_radps
    target = steer * p[SMAX] * steer_reach(math.sqrt(state[VX] ** 2 + state[VY] ** 2), p)
    dmax = p[SRATE] * dt
    state[STEER] += min(max(target - state[STEER], -dmax), dmax)
    delta = state[STEER]
    vx = state[VX]
    # gearbox
    if p[CVT] < 0.5:
        if state[SHIFT_LEFT] > 0.0:
            state[SHIFT_LEFT] = max(0.0, state[SHIFT_LEFT] - dt)
        else:
            g = int(state[GEAR])
            rpm = engine_rpm(vx, g, p, gears)
            ng = gears.shape[0]
            if rpm > p[UP] and g < ng - 1 and engine_rpm(vx, g + 1, p, gears) > p[DOWN]:
                state[GEAR] = g + 1
                state[SHIFT_LEFT] = p[SHIFT_T]
            elif g > 0 and engine_rpm(vx, g - 1, p, gears) < p[UP] and down_shift_due(
                    vx, g, p, gears):
                state[GEAR] = g - 1
                state[SHIFT_LEFT] = p[SHIFT_T]
        state[RPM] = engine_rpm(vx, int(state[GEAR]), p, gears)
    fdrive = drive_force(vx, state, p, gears, rpm_t, torque_t, max(throttle, 0.0))
    fbrake = max(-throttle, 0.0) * p[BRAKE]
    ax = state[AX]
    x0, y0, psi0, vy0, r0 = state[X], state[Y], state[PSI], state[VY], state[R]
    _derivs(vx, vy0, r0, psi0, delta, fdrive, fbrake, ax, mu, aids, p, road, k1)
    vx1 = vx + dt * k1[3]
    if vx1 < 0.0 and fbrake > 0.0:
        vx1 = 0.0  # the brakes hold the car, they do not drive it backwards
    a1 = _derivs(vx1, vy0 + dt * k1[4], r0 + dt * k1[5], psi0 + dt * k1[2], delta, fdrive,
                 fbrake, ax, mu, aids, p, road, k2)
    state[X] = x0 + 0.5 * dt * (k1[0] + k2[0])
    state[Y] = y0 + 0.5 * dt * (k1[1] + k2[1])
    state[PSI] = psi0 + 0.5 * dt * (k1[2] + k2[2])
    vxn = vx + 0.5 * dt * (k1[3] + k2[3])
    if vxn < 0.0 and fbrake > 0.0:
        vxn = 0.0
    state[VX] = vxn
    state[VY] = vy0 + 0.5 * dt * (k1[4] + k2[4])
    state[R] = r0 + 0.5 * dt * (k1[5] + k2[5])
    state[AX] = a1
