"""The car's own lap-time model: its g-g-V envelope, tabulated once per vehicle from `[dynamics]`.

The thesis's point mass shares one friction circle mu (g + k_df v^2) between cornering and
accelerating and drives with constant power. A car does not: its axles carry different loads
(the centre of gravity's position, the aero balance), accelerating moves load to the rear and
braking to the front (m a_x h / L), cornering moves load to the outer wheels (m a_y h / t,
split between the axles by the roll stiffness), a tyre's friction falls with its load (TORCS's
law, `Dynamics.tyre_load_factor_*`), only the driven axle puts power down, the brakes split
their force by the brake balance (each axle kept below its limit by the ABS), and the engine
gives its torque curve through the gear the gearbox holds. At each vertical load per unit mass
gn (g on a flat road), speed v and lateral acceleration a_y, the car's limits are then:

- `ay_max(gn, v^2)`: the largest a_y in steady cornering: each axle's share of the cornering
  force (front m a_y L_r / L, rear m a_y L_f / L: the yaw moment balanced) within its grip,
  the driven axle also holding the drag;
- `A(gn, v^2, a_y)`: the driven axle(s)' largest force (per unit mass) with the other axle
  still holding its cornering share, under the load transfer of the acceleration it gives
  (a fixed point, found by bisection);
- `B(gn, v^2, a_y)`: the largest braking force, each axle at most its share of the brakes'
  force and what its friction ellipse leaves beside its cornering force, both axles still
  holding their cornering shares;
- `F(v)`: the engine's drive force in the gear an automatic gearbox holds at v (the lowest
  gear below the up-shift rpm; the clutch slips below the curve's first rpm; the rev limiter),
  or, with `transmission = "cvt"`, P / v; and the time each up-shift costs (no drive for
  `shift_time_s`), charged over the second of acceleration after it
  (`kernels.envelope.shift_loss`) where the forward pass's gearbox, the simulator's automatic
  with its hysteresis, shifts (`kernels.envelope.gearbox_step`, `_gearbox_thresholds`).

The tables (`kernels.envelope` reads them) span gn from 0.25 g to 3 g (for 3-D roads; g itself
is a node) and v^2
up to 1.1^2 times the top speed^2, with a_y as a share f^2 = (a_y / ay_max)^2 in 17 steps.
These are the simulator car's own force laws (`sim.model`): with the same data the simulator
and the estimate agree, up to what a quasi-steady model leaves out (the yaw moment a change of
curvature needs, the shift itself resolved in time: `bench/bench_car_limit.py` and
`bench/bench_shifts.py` measure them).
The builder is a numba loop (about 70 000 bisections), written by hand because it is this
model's own fixed point; the envelope is cached per vehicle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numba import njit, prange

from .dynamics import CORNERING_DRAGS, DIFFERENTIALS, DRIVES, Dynamics, dynamics_for
from .errors import InputError
from .kernels.envelope import (
    E_A2,
    E_AY,
    E_AYTOP,
    E_B2,
    E_DGN,
    E_DV2,
    E_DVE,
    E_FE,
    E_GDN,
    E_GI,
    E_GN0,
    E_GRD,
    E_GRN,
    E_GTOP,
    E_GUP,
    E_HEADER,
    E_IDV2,
    E_IDVE,
    E_KC,
    E_KDF,
    E_MU,
    E_NE,
    E_NF,
    E_NG,
    E_NGB,
    E_NV,
    E_SB,
    E_TB,
    E_TS,
    E_VTOP2,
    ay_max,
    car_accel,
    car_brake,
)
from .tyre import slip_drag
from .vehicle import RHO, G, Vehicle

#: the load axis (multiples of g: from, step, nodes below g, nodes above), the speed^2 nodes,
#: the lateral-share nodes, the engine table
GN_AXIS = (0.25, 3, 8)
NV = 161
NF = 17
NE = 1025
BISECT = 48
#: s: the up-shift's lost drive is spread over the speeds gained in this time after it
SHIFT_BAND_S = 1.0
#: m/s: the engine's force and the shifts' bands are averaged over this much speed
SMOOTH_MPS = 1.0
#: m/s: a corner's slowest speed this far below a down-shift speed charges the next up-shift
#: whole (0 at the down-shift speed, a ramp between: `kernels.envelope.gearbox_step`)
DOWN_RAMP_MPS = 1.0
#: m/s: below the highest speed since an up-shift, its band's charge ramps to 0 over this
#: (`kernels.envelope.shift_charge`)
CHARGED_RAMP_MPS = 0.5

# the builder's parameter vector
(P_M, P_LF, P_LR, P_H, P_KDF, P_AEROF, P_KD, P_TW, P_ROLLF, P_MU, P_LFMIN, P_LFMAX, P_OPF,
 P_OPR, P_DRIVE, P_BF, P_BRAKE, P_HRC, P_DIFF, P_BIAS, P_CD, P_TBF, P_TBR, P_TC, P_TE,
 P_Q) = range(26)
N_P = 26


@dataclass(frozen=True, eq=False)
class Envelope:
    """A car's g-g-V envelope (see the module): the flat array the kernels read, and what it
    was made of."""

    vehicle: Vehicle
    dynamics: Dynamics
    table: np.ndarray  # the kernels' flat array (kernels.envelope)

    @property
    def v_top_mps(self) -> float:
        """The top speed: where the engine's force in its gear meets the drag."""
        return math.sqrt(self.table[E_VTOP2])

    def ay_max_mps2(self, v_mps: float, gn_mps2: float = G) -> float:
        """The largest steady lateral acceleration at speed v (and vertical load gn)."""
        return float(_lookup_ay(self.table, gn_mps2, v_mps * v_mps))

    def ax_limits_mps2(self, v_mps: float, ay_mps2: float = 0.0, gn_mps2: float = G
                       ) -> tuple[float, float]:
        """(largest forward acceleration, largest deceleration) at speed v while cornering at
        ay (drag included): the passes' limits (the forward one as just after an up-shift,
        where a shift band's cost applies)."""
        w = v_mps * v_mps
        k = ay_mps2 / w if w > 0 else 0.0
        return _lookup_ax(self.table, w, k, gn_mps2, self.vehicle.k_drag)


@njit(cache=True)
def _lookup_ay(env, gn, w):
    a, _ = ay_max(env, gn, w)
    return a


@njit(cache=True)
def _lookup_ax(env, w, k, gn, kd):
    # the forward limit as just after an up-shift (its band's cost charged whole, charge 1)
    return (car_accel(w, k, 1.0, gn, env[E_KDF], kd, env, 1.0),
            car_brake(w, k, 1.0, gn, env[E_KDF], kd, env))


@njit(cache=True, inline="always")
def _factor(fz, op, lo, hi):
    if lo == hi:
        return 1.0
    return lo + (hi - lo) * math.exp(math.log((1.0 - lo) / (hi - lo)) * fz / op)


@njit(cache=True, inline="always")
def _pair(fz, dfz, op, p):
    """An axle's peak force (over mu): its two wheels at fz / 2 -+ dfz (the inner one lifted
    at 0), each with its load factor."""
    fo = 0.5 * fz + dfz
    fi = 0.5 * fz - dfz
    if fi < 0.0:
        fo, fi = fz, 0.0
    lo, hi = p[P_LFMIN], p[P_LFMAX]
    return p[P_MU] * (fo * _factor(fo, op, lo, hi) + fi * _factor(fi, op, lo, hi))


@njit(cache=True, inline="always")
def _axles(gn, w, ax, ay, p):
    """(front cap, rear cap, front lateral need, rear lateral need, front load, rear load), N,
    at load gn, speed^2 w, accelerations ax (forward) and ay."""
    m = p[P_M]
    L = p[P_LF] + p[P_LR]
    fzf = m * gn * p[P_LR] / L - m * ax * p[P_H] / L + p[P_KDF] * w * p[P_AEROF]
    fzr = m * gn * p[P_LF] / L + m * ax * p[P_H] / L + p[P_KDF] * w * (1.0 - p[P_AEROF])
    fzf = max(fzf, 0.0)
    fzr = max(fzr, 0.0)
    lat = m * abs(ay) * p[P_HRC] / p[P_TW]
    capf = _pair(fzf, lat * p[P_ROLLF], p[P_OPF], p)
    capr = _pair(fzr, lat * (1.0 - p[P_ROLLF]), p[P_OPR], p)
    return capf, capr, m * abs(ay) * p[P_LR] / L, m * abs(ay) * p[P_LF] / L, fzf, fzr


@njit(cache=True, inline="always")
def _left(cap, fy):
    """What an axle's friction ellipse leaves for a longitudinal force beside fy; -1 if fy
    alone is beyond it."""
    x = cap * cap - fy * fy
    return math.sqrt(x) if x >= 0.0 else -1.0


@njit(cache=True, inline="always")
def _cornering_drag(gn, w, ay, p):
    """The tyres' drag while cornering at ay (N; 0 unless p[P_CD]): each axle's side force
    F_y, at the slip angle the Magic Formula needs for it with the axle's peak force, resists
    the motion by |F_y| sin a (`tyre.slip_drag`, as the simulator's car feels it), the
    stiffness factor load-sensitive as the simulator's, B (F_z,static / F_z)^q, at the loads
    of steady cornering (a_x = 0)."""
    if p[P_CD] == 0.0:
        return 0.0
    capf, capr, fyf, fyr, fzf, fzr = _axles(gn, w, 0.0, ay, p)
    m = p[P_M]
    L = p[P_LF] + p[P_LR]
    out = 0.0
    if fzf > 0.0:
        b = p[P_TBF] * (m * gn * p[P_LR] / L / fzf) ** p[P_Q]
        out += slip_drag(fyf, capf, b, p[P_TC], p[P_TE])
    if fzr > 0.0:
        b = p[P_TBR] * (m * gn * p[P_LF] / L / fzr) ** p[P_Q]
        out += slip_drag(fyr, capr, b, p[P_TC], p[P_TE])
    return out


@njit(cache=True, inline="always")
def _split_left(fz, dfz, op, fy, left, p):
    """What a driven axle gives for drive beside its cornering force fy through a differential
    of torque bias ratio r = p[P_BIAS] (1: open): its two wheels' peak forces c_o >= c_i (at
    fz / 2 -+ dfz, as `_pair`), the drive split x_o <= r x_i. Where c_o <= r c_i the ellipse's
    own split (each wheel's drive in proportion to its grip) is allowed and the axle gives
    `left`, its whole ellipse's; else the bias binds, x_o = r x_i, and the largest x_i is where
    the wheels' side forces sqrt(c_i^2 - x_i^2) + sqrt(c_o^2 - r^2 x_i^2) just hold fy (the
    root of a quadratic, written without cancellation at r = 1)."""
    r = p[P_BIAS]
    fo = 0.5 * fz + dfz
    fi = 0.5 * fz - dfz
    if fi < 0.0:
        fo, fi = fz, 0.0
    lo, hi = p[P_LFMIN], p[P_LFMAX]
    co = p[P_MU] * fo * _factor(fo, op, lo, hi)
    ci = p[P_MU] * fi * _factor(fi, op, lo, hi)
    if co <= r * ci:
        return left
    k = co * co - r * r * ci * ci  # > 0: what the outer wheel has left with x_i = c_i
    if fy * fy <= k:
        return (1.0 + r) * ci  # the inner wheel's whole grip to drive, no side force
    d = r * r * fy * fy - (r * r - 1.0) * k
    a = (fy * fy - k) / (fy + math.sqrt(d))  # the inner wheel's side force
    return (1.0 + r) * math.sqrt(max(ci * ci - a * a, 0.0))


@njit(cache=True)
def _drive_ok(gn, w, ay, fx, cd, p):
    """Can the driven axle(s) give the force fx (N) while both axles hold their cornering
    shares, under the load transfer of the net acceleration (fx - drag - cd) / m (cd: the
    tyres' cornering drag at ay, `_cornering_drag`, N)? With an open or limited-slip
    differential (p[P_DIFF] > 0) a driven axle gives what `_split_left` allows."""
    m = p[P_M]
    # the load transfer of the net acceleration: the tyres' cornering drag acts at the road
    ax = (fx - p[P_KD] * w - cd) / m
    capf, capr, fyf, fyr, fzf, fzr = _axles(gn, w, ax, ay, p)
    lf = _left(capf, fyf)
    lr = _left(capr, fyr)
    if lf < 0.0 or lr < 0.0:
        return False
    drive = int(p[P_DRIVE])
    if p[P_DIFF] > 0.0:
        lat = m * abs(ay) * p[P_HRC] / p[P_TW]
        if drive != 1:
            lr = _split_left(fzr, lat * (1.0 - p[P_ROLLF]), p[P_OPR], fyr, lr, p)
        if drive != 0:
            lf = _split_left(fzf, lat * p[P_ROLLF], p[P_OPF], fyf, lf, p)
    if drive == 0:
        return fx <= lr
    if drive == 1:
        return fx <= lf
    return fx <= lf + lr


@njit(cache=True)
def _brake_ok(gn, w, ay, fb, cd, p):
    """Can the brakes give fb (N) with each axle at most its share of the brakes' force and
    what its ellipse leaves (the ABS), both axles holding their cornering shares (cd as in
    `_drive_ok`)?"""
    m = p[P_M]
    ax = -(fb + p[P_KD] * w + cd) / m
    capf, capr, fyf, fyr, fzf, fzr = _axles(gn, w, ax, ay, p)
    lf = _left(capf, fyf)
    lr = _left(capr, fyr)
    if lf < 0.0 or lr < 0.0:
        return False
    bf = p[P_BF] * p[P_BRAKE]
    br = (1.0 - p[P_BF]) * p[P_BRAKE]
    return fb <= min(lf, bf) + min(lr, br)


@njit(cache=True)
def _max_true(kind, gn, w, ay, cd, lo, hi, p):
    """The largest x in [lo, hi] for which the predicate `kind` holds (bisection from a lo
    where it holds; cd the cornering drag at ay); -1 if it fails at lo."""
    if not (_drive_ok(gn, w, ay, lo, cd, p) if kind == 0 else _brake_ok(gn, w, ay, lo, cd, p)):
        return -1.0
    for _ in range(BISECT):
        mid = 0.5 * (lo + hi)
        ok = _drive_ok(gn, w, ay, mid, cd, p) if kind == 0 else _brake_ok(gn, w, ay, mid, cd, p)
        if ok:
            lo = mid
        else:
            hi = mid
    return lo


@njit(cache=True)
def _ay_limit(gn, w, p):
    """The largest steady a_y: both axles' cornering shares within their grip, the driven
    axle also giving the drag (net a_x = 0); 0 if even straight ahead it cannot."""
    m = p[P_M]
    drag = p[P_KD] * w
    top = 4.0 * p[P_MU] * (gn + p[P_KDF] * w / m) + 1.0
    if not _drive_ok(gn, w, 0.0, drag, 0.0, p):  # no side force, no cornering drag
        return 0.0
    lo, hi = 0.0, top
    for _ in range(BISECT):
        mid = 0.5 * (lo + hi)
        cd = _cornering_drag(gn, w, mid, p)
        if _drive_ok(gn, w, mid, drag + cd, cd, p):
            lo = mid
        else:
            hi = mid
    return lo


@njit(cache=True, parallel=True)
def _fill(p, gns, dv2, nv, nf, fe, ay, a2, b2):
    """The tables (see the module); `fe`, the engine's force per unit mass at the speed
    nodes, is folded into A^2 where the tyres' cornering drag is on (p[P_CD]): A is then
    min(tyres, engine) less that drag, which the passes' min(A, engine) keeps wherever the
    engine limits too; B has the drag added (it slows the car beside the brakes)."""
    m = p[P_M]
    for g in prange(gns.shape[0]):
        gn = gns[g]
        for j in range(nv):
            w = j * dv2
            am = _ay_limit(gn, w, p)
            ay[g, j] = am
            top = 4.0 * p[P_MU] * (m * gn + p[P_KDF] * w) + p[P_KD] * w + 1.0
            for i in range(nf):
                a_y = am * math.sqrt(i / (nf - 1.0))
                drag = p[P_KD] * w
                cd = _cornering_drag(gn, w, a_y, p)  # N, 0 unless p[P_CD]
                fx = _max_true(0, gn, w, a_y, cd, drag, top, p)
                if fx < 0.0:
                    fx = _max_true(0, gn, w, a_y, cd, 0.0, top, p)
                fb = _max_true(1, gn, w, a_y, cd, 0.0, top + p[P_BRAKE], p)
                if p[P_CD] == 0.0:
                    a2[g, j, i] = (max(fx, 0.0) / m) ** 2
                    b2[g, j, i] = (max(fb, 0.0) / m) ** 2
                else:
                    a2[g, j, i] = max(min(max(fx, 0.0) / m, fe[j]) - cd / m, 0.0) ** 2
                    b2[g, j, i] = (max(fb, 0.0) / m + cd / m) ** 2


def _engine_table(vehicle: Vehicle, d: Dynamics, w: np.ndarray) -> np.ndarray:
    """The engine's drive force per unit mass at speeds^2 w (see the module)."""
    v = np.sqrt(w)
    if d.transmission == "cvt":
        return vehicle.power_w / np.maximum(v, 1.0) / vehicle.mass_kg
    rpm_t = np.array(d.engine_rpm)
    shape = np.array(d.torque_shape)
    fine = np.linspace(rpm_t[0], rpm_t[-1], 2001)
    peak = float(np.max(np.interp(fine, rpm_t, shape) * fine * 2.0 * math.pi / 60.0))
    torque_t = shape * vehicle.power_w / peak  # as sim.model.car_arrays scales it
    gears = np.array(d.gear_ratios)
    rpm = v[:, None] / d.wheel_radius_m * gears[None, :] * d.final_drive * 30.0 / math.pi
    ok = rpm <= d.shift_up_rpm
    ok[:, -1] = True
    gear = np.argmax(ok, axis=1)
    r = rpm[np.arange(len(w)), gear]
    torque = np.interp(np.maximum(r, rpm_t[0]), rpm_t, torque_t)
    force = torque * gears[gear] * d.final_drive / d.wheel_radius_m
    force[r > rpm_t[-1]] = 0.0  # the rev limiter
    return force / vehicle.mass_kg


def _shift_bands(vehicle: Vehicle, d: Dynamics, w: np.ndarray, force: np.ndarray
                 ) -> np.ndarray:
    """1 at the speeds^2 w the car gains in SHIFT_BAND_S after each up-shift (at its net
    acceleration there), 0 elsewhere: where `kernels.envelope.shift_loss` charges the shift."""
    band = np.zeros(len(w))
    if d.transmission == "cvt" or d.shift_time_s <= 0.0:
        return band
    v = np.sqrt(w)
    net = force - vehicle.k_drag * w
    v_up = d.shift_up_rpm * _mps_per_rpm(d)[:-1]
    for v_s, v_next in zip(v_up, np.append(v_up[1:], np.inf), strict=True):
        after = float(np.interp(v_s * v_s, w, net, right=0.0))
        if after > 0.0:
            band[(v >= v_s) & (v < min(v_s + after * SHIFT_BAND_S, v_next))] = 1.0
    return band


def _mps_per_rpm(d: Dynamics) -> np.ndarray:
    """The road speed (m/s) per engine rpm in each gear."""
    return math.pi / 30.0 * d.wheel_radius_m / (np.array(d.gear_ratios) * d.final_drive)


def _gearbox_thresholds(d: Dynamics) -> tuple[np.ndarray, np.ndarray]:
    """The speeds^2 where the forward pass's gearbox (`kernels.envelope.gearbox_step`) shifts:
    up out of gear k where band k's smoothed charge begins (SMOOTH_MPS / 2 below the up-shift
    speed, so that the up-shift begins where the band's charge is still 0), down out of gear g
    below its `shift_down_rpm` speed or, with `shift_down_margin_mps`, below the lower gear's
    up-shift speed less that margin where that is higher (kept below the lower gear's
    up-shift, so that no speed shifts both ways). None with a CVT or shifts that take no time:
    no band is ever charged."""
    if d.transmission == "cvt" or d.shift_time_s <= 0.0:
        return np.zeros(0), np.zeros(0)
    per_rpm = _mps_per_rpm(d)
    up = np.maximum(d.shift_up_rpm * per_rpm[:-1] - 0.5 * SMOOTH_MPS, 0.0)
    down = d.shift_down_rpm * per_rpm
    if d.shift_down_margin_mps > 0.0:
        down[1:] = np.maximum(down[1:], d.shift_up_rpm * per_rpm[:-1] - d.shift_down_margin_mps)
    down[1:] = np.minimum(down[1:], up)
    down[0] = 0.0
    return up * up, down * down


def _smoothed(table: np.ndarray, w: np.ndarray) -> np.ndarray:
    """`table` (at the speeds^2 w) averaged over SMOOTH_MPS of speed: the steps where a gear
    changes or a shift's band begins become ramps, which the optimizer's gradient can follow
    (a step within one cell of the table made mintime's line searches backtrack)."""
    v = np.sqrt(w)
    fine = np.arange(0.0, v[-1] + SMOOTH_MPS, SMOOTH_MPS / 20.0)
    vals = np.interp(fine, v, table)
    k = 21
    padded = np.concatenate([np.full(k // 2, vals[0]), vals, np.full(k // 2, vals[-1])])
    avg = np.convolve(padded, np.full(k, 1.0 / k), "valid")
    return np.interp(v, fine, avg)


def _check(vehicle: Vehicle, d: Dynamics) -> None:
    """One-line errors for a `[dynamics]` whose envelope would be empty or non-physical."""
    src = f"vehicle '{vehicle.name}' [dynamics]"
    L = d.wheelbase_m
    lr = L * d.front_weight_fraction  # the centre of gravity's distance to the rear axle
    lf = L - lr
    mu = d.tyre_mu or vehicle.mu
    if mu * d.cg_height_m >= lf:
        raise InputError(f"{src}: field 'cg_height_m' = {d.cg_height_m:g} m tips the car over "
                         f"its front axle under full braking (mu h = {mu * d.cg_height_m:.2f} m "
                         f"is beyond the {lf:.2f} m from the centre of gravity to it)")
    if d.drive == "rear" and mu * d.cg_height_m >= lr:
        raise InputError(f"{src}: field 'cg_height_m' = {d.cg_height_m:g} m lifts the front "
                         f"wheels under full power (mu h = {mu * d.cg_height_m:.2f} m is beyond "
                         f"the {lr:.2f} m from the centre of gravity to the rear axle)")


@lru_cache(maxsize=32)
def _build(vehicle: Vehicle, d: Dynamics) -> np.ndarray:
    _check(vehicle, d)
    m = vehicle.mass_kg
    L = d.wheelbase_m
    p = np.zeros(N_P)
    p[P_M] = m
    p[P_LF] = L * (1.0 - d.front_weight_fraction)
    p[P_LR] = L * d.front_weight_fraction
    p[P_H] = d.cg_height_m
    p[P_HRC] = d.cg_height_m - d.roll_centre_height_m
    c_df = d.aero_downforce_coefficient or vehicle.downforce_coefficient
    mu = d.tyre_mu or vehicle.mu
    p[P_KDF] = 0.5 * RHO * vehicle.frontal_area_m2 * c_df
    p[P_KD] = 0.5 * RHO * vehicle.frontal_area_m2 * vehicle.drag_coefficient
    p[P_AEROF] = d.aero_front_fraction
    p[P_TW] = d.track_width_m
    p[P_ROLLF] = d.roll_stiffness_front_fraction
    p[P_MU] = mu
    p[P_LFMIN], p[P_LFMAX] = d.tyre_load_factor_min, d.tyre_load_factor_max
    static = (m * G * d.front_weight_fraction / 2.0, m * G * (1.0 - d.front_weight_fraction) / 2.0)
    op = d.tyre_operating_load_n
    p[P_OPF] = op if op > 0 else 1.2 * static[0]
    p[P_OPR] = op if op > 0 else 1.2 * static[1]
    p[P_DRIVE] = DRIVES.index(d.drive)
    p[P_BF] = d.brake_front_fraction
    p[P_BRAKE] = d.brake_force_n
    # the differential: 0 locked (the axle's whole ellipse), else the torque bias ratio's
    p[P_DIFF] = DIFFERENTIALS.index(d.differential)
    p[P_BIAS] = 1.0 if d.differential == "open" else d.differential_bias_ratio
    # the tyres' cornering drag: on or off, and the Magic Formula's B (each axle), C, E and
    # the stiffness's load sensitivity q (as the simulator's tyres)
    p[P_CD] = CORNERING_DRAGS.index(d.cornering_drag)
    p[P_TBF], p[P_TBR], p[P_TC], p[P_TE] = d.tyre_b, d.tyre_b_rear, d.tyre_c, d.tyre_e
    p[P_Q] = d.tyre_load_sensitivity
    # the top speed: the engine's force meets the drag (on a fine grid up to 150 m/s)
    wf = np.linspace(0.0, 150.0 ** 2, 20001)
    net = _engine_table(vehicle, d, wf) - vehicle.k_drag * wf
    below = np.flatnonzero((net < 0.0) & (wf > 1.0))
    if len(below) == 0:
        raise InputError(f"vehicle '{vehicle.name}': no top speed below 150 m/s (drag_coefficient "
                         "or the gearing)")
    if below[0] == 0 or wf[below[0]] < 4.0:
        raise InputError(f"vehicle '{vehicle.name}' [dynamics]: the engine cannot overcome the "
                         "drag (torque_shape, gear_ratios, final_drive)")
    i = below[0]
    vtop2 = wf[i - 1] + (wf[i] - wf[i - 1]) * net[i - 1] / (net[i - 1] - net[i])
    w_max = 1.21 * vtop2
    dv2 = w_max / (NV - 1)
    step_g, below, above = GN_AXIS
    gns = G + step_g * G * np.arange(-below, above + 1)
    ng = len(gns)
    ay = np.zeros((ng, NV))
    a2 = np.zeros((ng, NV, NF))
    b2 = np.zeros((ng, NV, NF))
    we = np.linspace(0.0, w_max, NE)
    fe = _engine_table(vehicle, d, we)
    bands = _shift_bands(vehicle, d, we, fe)
    if d.transmission != "cvt":  # the CVT's P / v has no steps
        fe, bands = _smoothed(fe, we), _smoothed(bands, we)
    _fill(p, gns, dv2, NV, NF, np.interp(np.arange(NV) * dv2, we, fe), ay, a2, b2)
    g_index = below
    if not (ay[g_index, 0] > 0.0 and a2[g_index, 0, 0] > 0.0 and b2[g_index, 0, 0] > 0.0):
        raise InputError(f"vehicle '{vehicle.name}' [dynamics]: the car's envelope is empty at "
                         "rest (no grip to corner, drive or brake: check mu and the loads)")
    head = np.zeros(E_HEADER)
    head[E_NV], head[E_DV2], head[E_NG] = NV, dv2, ng
    head[E_GN0], head[E_DGN], head[E_GI], head[E_NF] = G, step_g * G, below, NF
    head[E_MU], head[E_VTOP2], head[E_KDF] = vehicle.mu, vtop2, vehicle.k_downforce
    head[E_NE], head[E_DVE] = NE, we[1] - we[0]
    head[E_IDV2], head[E_IDVE] = 1.0 / dv2, 1.0 / (we[1] - we[0])
    head[E_AY] = E_HEADER
    head[E_A2] = E_HEADER + ay.size
    head[E_B2] = head[E_A2] + a2.size
    head[E_FE] = head[E_B2] + b2.size
    head[E_KC] = head[E_FE] + fe.size
    head[E_SB] = head[E_KC] + NV
    head[E_TS] = 0.0 if d.transmission == "cvt" else d.shift_time_s
    head[E_TB] = SHIFT_BAND_S
    up2, down2 = _gearbox_thresholds(d)
    # where each band's smoothed charge ends: the first speed^2 above its up-shift with none
    tops = np.empty(len(up2))
    for i, u in enumerate(up2):
        past = (we > (math.sqrt(u) + SMOOTH_MPS) ** 2) & (bands <= 0.0)
        tops[i] = we[np.argmax(past)] if past.any() else we[-1]
    head[E_NGB] = len(up2)
    head[E_GUP] = head[E_SB] + NE
    head[E_GDN] = head[E_GUP] + len(up2)
    head[E_GTOP] = head[E_GDN] + len(down2)
    head[E_GRD], head[E_GRN] = DOWN_RAMP_MPS, CHARGED_RAMP_MPS
    head[E_AYTOP] = ay[:, -1].min()  # the least ay_max at the top speed, over the loads
    wv = np.arange(NV) * dv2
    with np.errstate(divide="ignore"):
        kc = np.where(wv > 0, ay[below] / np.where(wv > 0, wv, 1.0), np.inf)
    table = np.concatenate([head, ay.ravel(), a2.ravel(), b2.ravel(), fe, kc, bands, up2, down2,
                            tops])
    table.setflags(write=False)
    return table


def car_envelope(vehicle: Vehicle) -> Envelope:
    """The g-g-V envelope of `vehicle` from its `[dynamics]` (its preset's, else gt's scaled
    to its mass: `dynamics.dynamics_for`), built once per vehicle."""
    d = dynamics_for(vehicle)
    return Envelope(vehicle, d, _build(vehicle, d))
