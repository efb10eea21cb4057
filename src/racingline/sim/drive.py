"""Drive a simulated car along a line: `drive(track, vehicle, line)` -> DriveResult.

The car (model.py) and its driver (driver.py) run in one compiled loop at a fixed step, in
chunks of simulated time so that a progress bar can follow and Ctrl-C stops cleanly between
chunks. The car starts on the line's first vertex, along it, at the plan's speed there (a
flying start: every lap is a flying lap) in the gear whose rpm suits that speed. A lap is
counted when the car's progress along the line passes its start; the time is interpolated
between steps. The run ends after `laps` laps, or early when the car has lost the line (more
than `LOST_M` from it), is stuck (below 1 m/s for 5 s) or the time limit passes; then
`completed` is false. Off track means the car's footprint (its width; length and yaw angle
are not counted) is outside the track's edges, by `off_track_m`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numba import njit

from ..errors import InputError
from ..laptime import lap_time, model_table
from ..road import road_at
from ..track import Track
from ..vehicle import Vehicle
from . import model as single_track
from .driver import (
    DRIVERS,
    THESIS_BY_CAR,
    THESIS_MARGIN_BY_CAR,
    THESIS_MARGIN_M,
    THESIS_PARAMS,
    TRACKING,
    TRACKING_PARAMS,
    lap_stats,
    learned_grip,
    line_plan,
    plan_at,
    project,
    thesis_driver,
    tracking_driver,
    tyre_usage,
)
from .model import GEAR, MU, PSI, RPM, STEER, VX, VY, X, Y

LOST_M = 25.0  # the car has lost the line when it is this far from it
#: room left on each side when drive() optimizes the line itself: the optimal line touches the
#: track's edges, and a driven car is never exactly on it
LINE_MARGIN_M = 0.6
#: telemetry columns, in the order of the log array
COLUMNS = ("t_s", "lap", "s_m", "x_m", "y_m", "yaw_rad", "v_mps", "throttle", "brake", "steer",
           "gear", "lateral_error_m", "off_track_m", "rpm")
# the loop's bookkeeping vector
A_T, A_LAP, A_LIDX, A_TIDX, A_SPREV, A_LOG, A_MAXOFF, A_MAXLAT, A_STATUS, A_SLOW, A_STEP, \
    A_TLAST = range(12)
DONE, LOST, STUCK, TIMEOUT = 1, 2, 3, 4
STATUS = {0: "running", DONE: "completed", LOST: "lost the line", STUCK: "stuck",
          TIMEOUT: "time limit"}


@njit(cache=True)
def _loop(state, aux, tstate, laps_t, log, n_steps, laps, dt, log_every, t_max, kind, dprm,
          p, gears, rpm_t, torque_t, pts, sl, v_plan, a_plan, k_plan, hd_plan, length,
          tpts, tsl, twl, twr, tmu, half_width, aids, vstat, lap_stop, troad):
    """Run up to n_steps steps (or until aux[A_STATUS] is set; with lap_stop, until a lap is
    completed). Everything persists in the arrays, so the caller can run it in chunks.
    vstat[i] collects, over the steps on the line's segment i: the largest lateral error, the
    smallest room between the footprint and the edges, the largest front and rear slip as a
    fraction of the peak's, and the largest excess of the speed over the plan's while the
    brake pedal is full down (the learning driver's evidence, collected only with lap_stop).
    troad (`model.road_arrays`): a 3-D track's road at its vertices (empty: flat)."""
    k1 = np.empty(6)
    k2 = np.empty(6)
    rd = np.empty(troad.shape[0])
    n_log = log.shape[0]
    for _ in range(n_steps):
        if aux[A_STATUS] != 0.0:
            break
        li = int(aux[A_LIDX])
        seg, frac, lat, s_now = project(state[X], state[Y], pts, sl, li)
        aux[A_LIDX] = seg
        ti = int(aux[A_TIDX])
        tseg, tf, tlat, _ts = project(state[X], state[Y], tpts, tsl, ti)
        aux[A_TIDX] = tseg
        tj = (tseg + 1) % tpts.shape[0]
        mu = p[MU] * (tmu[tseg] + tf * (tmu[tj] - tmu[tseg]))
        wl = twl[tseg] + tf * (twl[tj] - twl[tseg])
        wr = twr[tseg] + tf * (twr[tj] - twr[tseg])
        room = min(wl - tlat - half_width, wr + tlat - half_width)
        if troad.shape[0] > 0:
            single_track.road_under(troad, tseg, tj, tf, rd)
        off = max(0.0, -room)
        # lap counting: progress passes the start
        t = aux[A_T]
        sprev = aux[A_SPREV]
        if sprev > 0.75 * length and s_now < 0.25 * length:
            cross = (length - sprev) / (length - sprev + s_now)
            tc = t - dt + cross * dt
            lap = int(aux[A_LAP])
            if lap < laps_t.shape[0]:
                laps_t[lap] = tc - aux[A_TLAST]
            aux[A_TLAST] = tc
            aux[A_LAP] = lap + 1
            if lap + 1 >= laps:
                aux[A_STATUS] = DONE
            elif lap_stop:
                aux[A_SPREV] = s_now
                break
        aux[A_SPREV] = s_now
        if kind == 0:
            thr, steer = thesis_driver(state, tstate, pts, sl, v_plan, length, dprm)
        else:
            thr, steer = tracking_driver(state, seg, frac, s_now, lat, sl, v_plan, a_plan, k_plan,
                                         hd_plan, length, dprm, p, gears, rpm_t, torque_t, mu,
                                         rd)
        thr = min(max(thr, -1.0), 1.0)
        steer = min(max(steer, -1.0), 1.0)
        v = math.sqrt(state[VX] ** 2 + state[VY] ** 2)
        aux[A_MAXOFF] = max(aux[A_MAXOFF], off)
        aux[A_MAXLAT] = max(aux[A_MAXLAT], abs(lat))
        if lap_stop:  # the learning driver's evidence (only it reads vstat)
            st = vstat[seg]
            st[0] = max(st[0], abs(lat))
            st[1] = min(st[1], room)
            uf, ur = tyre_usage(state, p, rd)
            st[2] = max(st[2], uf)
            st[3] = max(st[3], ur)
            if kind == TRACKING and thr <= -1.0:  # the pedal full down: how far above the plan
                st[4] = max(st[4], v - plan_at(s_now, sl, v_plan, length))
        step_i = int(aux[A_STEP])
        if step_i % log_every == 0:
            w = int(aux[A_LOG])
            if w < n_log:
                row = log[w]
                row[0] = t
                row[1] = aux[A_LAP]
                row[2] = s_now
                row[3] = state[X]
                row[4] = state[Y]
                row[5] = state[PSI]
                row[6] = v
                row[7] = max(thr, 0.0)
                row[8] = max(-thr, 0.0)
                row[9] = steer
                row[10] = state[GEAR] + 1.0
                row[11] = lat
                row[12] = off
                row[13] = state[RPM]
                aux[A_LOG] = w + 1
        if aux[A_STATUS] != 0.0:
            break
        if abs(lat) > LOST_M:
            aux[A_STATUS] = LOST
            break
        if v < 1.0:
            aux[A_SLOW] += dt
            if aux[A_SLOW] > 5.0:
                aux[A_STATUS] = STUCK
                break
        else:
            aux[A_SLOW] = 0.0
        if t > t_max:
            aux[A_STATUS] = TIMEOUT
            break
        single_track.step(state, p, gears, rpm_t, torque_t, thr, steer, mu, aids, dt, k1, k2,
                          rd)
        aux[A_T] = t + dt
        aux[A_STEP] = step_i + 1


@dataclass(frozen=True)
class DriveResult:
    """What a drive gives: telemetry (a dict of arrays, COLUMNS), the lap times, the plan."""

    telemetry: dict[str, np.ndarray] = field(repr=False)
    lap_times_s: tuple[float, ...]
    predicted_lap_s: float
    completed: bool
    status: str
    max_off_track_m: float
    max_lateral_error_m: float
    sim_time_s: float
    wall_s: float
    driver: str
    line_xy: np.ndarray = field(repr=False)
    line_v_mps: np.ndarray = field(repr=False)
    #: the car model's lap time of the speeds each lap aimed at (the tracking driver learns
    #: them lap by lap; the thesis's keeps its first)
    lap_plan_s: tuple[float, ...] = ()
    #: the mean fraction of the grip each lap's plan used (plan_grip on the first)
    lap_grip: tuple[float, ...] = ()
    #: the fraction of the grip the last lap's plan used at each vertex of the line
    grip_fraction: np.ndarray | None = field(default=None, repr=False)

    @property
    def best_lap_s(self) -> float | None:
        return min(self.lap_times_s) if self.lap_times_s else None

    @property
    def real_time_factor(self) -> float:
        return self.sim_time_s / self.wall_s if self.wall_s > 0 else math.inf

    def laps_json(self) -> dict:
        """The figures of laps.json."""
        return {"lap_times_s": list(self.lap_times_s), "best_lap_s": self.best_lap_s,
                "predicted_lap_s": self.predicted_lap_s, "completed": self.completed,
                "status": self.status, "max_off_track_m": self.max_off_track_m,
                "max_lateral_error_m": self.max_lateral_error_m, "driver": self.driver,
                "sim_time_s": self.sim_time_s, "real_time_factor": self.real_time_factor,
                "lap_plan_s": list(self.lap_plan_s), "lap_grip": list(self.lap_grip)}


def _driver_params(driver: str, params: dict | None, car: str = "") -> dict[str, float]:
    """The driver's parameters: its defaults (per car for the thesis driver) under `params`,
    checked, in the kernels' order."""
    table = THESIS_PARAMS if driver == "thesis" else TRACKING_PARAMS
    base = THESIS_BY_CAR.get(car, {}) if driver == "thesis" else {}
    params = {**base, **(params or {})}
    unknown = sorted(set(params) - set(table))
    if unknown:
        raise InputError(f"driver '{driver}': unknown parameter '{unknown[0]}' "
                         f"(allowed: {', '.join(table)})")
    values = {**table, **params}
    for k, v in values.items():
        if not isinstance(v, int | float) or not math.isfinite(v):
            raise InputError(f"driver '{driver}': parameter '{k}' must be a finite number")
    if not 0.0 < values["plan_grip"] <= 1.0:
        raise InputError(f"driver '{driver}': plan_grip must be in (0, 1], got "
                         f"{values['plan_grip']}")
    if driver == "tracking":
        if not 0.0 <= values["learn_step"] <= 0.05:
            raise InputError(f"driver 'tracking': learn_step must be in [0, 0.05], got "
                             f"{values['learn_step']}")
        if not values["plan_grip"] <= values["learn_max"] <= 1.5:
            raise InputError(f"driver 'tracking': learn_max must be in [plan_grip, 1.5], got "
                             f"{values['learn_max']}")
        for k in ("learn_err_m", "learn_hold_m", "learn_slip", "learn_window_s", "learn_ramp",
                  "learn_slide_m", "learn_brake_mps"):
            if not values[k] > 0.0:
                raise InputError(f"driver 'tracking': {k} must be > 0, got {values[k]}")
    return {k: float(values[k]) for k in table}


def line_margin_m(driver: str, car: str = "") -> float:
    """The room a driver's default line leaves on each side: LINE_MARGIN_M for the tracking
    driver; for the thesis's, which cuts corners by metres (it aims at a point k_target ahead),
    its per-car figure from THESIS_MARGIN_BY_CAR."""
    return THESIS_MARGIN_BY_CAR.get(car, THESIS_MARGIN_M) if driver == "thesis" else LINE_MARGIN_M


def margin_line(track: Track, vehicle: Vehicle, margin_m: float = LINE_MARGIN_M,
                model: str = "point-mass") -> np.ndarray:
    """The default optimizer's line under `model` for the car with `margin_m` to spare on each
    side (it is optimized for a car 2 margin_m wider), the line drive() follows when given
    none (with drive's model)."""
    from ..optimize import optimize

    return optimize(track, vehicle.widened(margin_m), model=model).points


def drive(track: Track, vehicle: Vehicle, line: np.ndarray | None = None, *, laps: int = 3,
          driver: str = "tracking", driver_params: dict | None = None, dt: float = 0.001,
          log_dt: float = 0.01, aids: bool = True, plan_vehicle: Vehicle | None = None,
          callback: Callable[[dict], Any] | None = None,
          chunk_s: float = 5.0, model: str = "car") -> DriveResult:
    """Drive `laps` laps of the closed `line` ((n, 2) points; None: `margin_line`, the default
    optimizer's line with `line_margin_m(driver, car)` to spare on each side) on `track` with
    `vehicle` and a driver ('tracking', the default, or 'thesis'), the car's ABS and traction
    control on (`aids`) or off. `plan_vehicle` (default: the same car) is the car the drivers
    believe they drive: its estimate is `predicted_lap_s` and its mu sets the speeds they aim
    for (a plan with more grip than the car has shows as the car running wide, off track, or
    not completing). `model` is the lap-time model of the prediction and of the speeds the
    drivers aim for (`laptime.MODELS`): the car's own by default, whose speeds the car can
    follow; the point mass's are out of its reach (bench/bench_car_limit.py).
    `callback(info)` after each chunk of simulated time (progress bars)."""
    if driver not in DRIVERS:
        raise InputError(f"unknown driver '{driver}' (drivers: {', '.join(DRIVERS)})")
    model_table(vehicle, model)  # checks the name (and builds the car's envelope once)
    if not track.closed:
        raise InputError(f"track '{track.name}': the simulator drives closed tracks only")
    if not (isinstance(laps, int) and laps >= 1):
        raise InputError(f"laps must be a whole number >= 1, got {laps}")
    if not (0.0 < dt <= 0.002):
        raise InputError(f"dt must be in (0, 0.002] s, got {dt}")
    if not (dt <= log_dt):
        raise InputError(f"log_dt must be at least dt ({dt} s), got {log_dt}")
    params = _driver_params(driver, driver_params, vehicle.name)
    prm = np.array(list(params.values()))
    if line is None:
        line = margin_line(track, vehicle, line_margin_m(driver, vehicle.name), model)
    line = np.asarray(line, dtype=np.float64)
    if line.ndim != 2 or line.shape[1] != 2 or len(line) < 4 or not np.isfinite(line).all():
        raise InputError("line: needs an (n >= 4, 2) array of finite points")
    mu_line = track.mu_scale_at(line)  # the plan's grip: the nearest track vertex's
    planner = vehicle if plan_vehicle is None else plan_vehicle
    road = road_at(track, line)  # the road under the line's points: the drivers plan on it
    plan = lap_time(line, planner, mu_scale=mu_line, model=model, road=road)
    p, gears, rpm_t, torque_t = single_track.car_arrays(vehicle)
    # both drivers follow the model's speed profile on the line with plan_grip of the grip;
    # the tracking driver then learns, lap by lap, how much of it each vertex allows
    aiming = vehicle.replace(mu=planner.mu * params["plan_grip"])
    v_ref = lap_time(line, aiming, mu_scale=mu_line, model=model, road=road)
    lap_plans = [float(v_ref.time_s)]
    lap_grips = [params["plan_grip"]]
    pts, sl, v_plan, a_plan, k_plan, hd_plan = line_plan(line, v_ref.v_mps)
    learning = driver == "tracking" and laps > 1 and params["learn_step"] > 0.0
    grip = np.full(len(line), params["plan_grip"])
    ceiling = np.full(len(line), params["learn_max"]) if learning else grip
    stats = lap_stats(len(line))
    first = None
    length = float(sl[-1])
    tpts = np.ascontiguousarray(track.xy, dtype=np.float64)
    tseg = np.hypot(*(np.roll(tpts, -1, axis=0) - tpts).T)
    tsl = np.concatenate([[0.0], np.cumsum(tseg)])
    tmu = (np.ones(track.n) if track.mu_scale is None
           else np.ascontiguousarray(track.mu_scale, dtype=np.float64))
    twl = np.ascontiguousarray(track.width_left_m, dtype=np.float64)
    twr = np.ascontiguousarray(track.width_right_m, dtype=np.float64)
    troad = single_track.road_arrays(track)

    state = np.zeros(single_track.N_STATE)
    state[X], state[Y] = pts[0]
    state[PSI] = hd_plan[0]
    state[VX] = v_plan[0]
    if p[single_track.CVT] < 0.5:
        state[GEAR] = single_track.start_gear(v_plan[0], p, gears)
        state[RPM] = single_track.engine_rpm(v_plan[0], int(state[GEAR]), p, gears)
    state[STEER] = 0.0
    aux = np.zeros(12)
    d0 = np.hypot(*(tpts - pts[0]).T)
    aux[A_TIDX] = int(np.argmin(d0))
    aux[A_SPREV] = 0.0
    tstate = np.zeros(3)
    laps_t = np.zeros(laps)
    t_max = laps * plan.time_s * 2.0 + 30.0
    log_every = max(1, int(round(log_dt / dt)))
    log = np.zeros((int(t_max / (dt * log_every)) + 2, len(COLUMNS)))
    half_width = vehicle.width_m / 2.0
    chunk = max(1, int(round(chunk_s / dt)))
    kind = DRIVERS[driver]
    t0 = time.perf_counter()
    lap_seen = 0
    while aux[A_STATUS] == 0.0:
        _loop(state, aux, tstate, laps_t, log, chunk, laps, dt, log_every, t_max, kind, prm,
              p, gears, rpm_t, torque_t, pts, sl, v_plan, a_plan, k_plan, hd_plan, length,
              tpts, tsl, twl, twr, tmu, half_width, aids, stats, learning, troad)
        if learning and aux[A_STATUS] == 0.0 and int(aux[A_LAP]) > lap_seen:
            # a lap is done: re-plan the next one with what it showed, from where the car is
            lap_seen = int(aux[A_LAP])
            first = stats.copy() if first is None else first
            grip, ceiling = learned_grip(grip, ceiling, stats, first, sl, v_plan, params)
            scale = grip / params["plan_grip"]
            v_ref = lap_time(line, aiming, model=model, road=road,
                             mu_scale=scale if mu_line is None else mu_line * scale)
            lap_plans.append(float(v_ref.time_s))
            lap_grips.append(float(grip.mean()))
            _p, _s, v_plan, a_plan, _k, _h = line_plan(line, v_ref.v_mps)
            stats = lap_stats(len(line))
        if callback is not None:
            callback({"t_s": aux[A_T], "lap": int(aux[A_LAP]), "laps": laps,
                      "predicted_lap_s": plan.time_s})
    wall = time.perf_counter() - t0
    n_log = int(aux[A_LOG])
    tele = {c: log[:n_log, i].copy() for i, c in enumerate(COLUMNS)}
    tele["lap"] = tele["lap"].astype(np.int64)
    tele["gear"] = tele["gear"].astype(np.int64)
    done = int(aux[A_LAP])
    status = int(aux[A_STATUS])
    return DriveResult(
        telemetry=tele, lap_times_s=tuple(float(x) for x in laps_t[:min(done, laps)]),
        predicted_lap_s=float(plan.time_s), completed=status == DONE, status=STATUS[status],
        max_off_track_m=float(aux[A_MAXOFF]), max_lateral_error_m=float(aux[A_MAXLAT]),
        sim_time_s=float(aux[A_T]), wall_s=wall, driver=driver, line_xy=pts,
        line_v_mps=np.asarray(plan.v_mps[:len(line)], dtype=np.float64),
        lap_plan_s=_per_lap(lap_plans, min(done, laps)),
        lap_grip=_per_lap(lap_grips, min(done, laps)), grip_fraction=grip)


def _per_lap(values: list[float], laps: int) -> tuple[float, ...]:
    """A figure per completed lap (at least one) from those of the plans: without learning
    every lap drove the first plan."""
    n = max(1, laps)
    return tuple((values + [values[-1]] * n)[:n])

