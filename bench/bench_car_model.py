"""Benchmark: the car's own lap-time model against the car that drives it, and the time its line
wins when driven.

    python bench/bench_car_model.py [--tracks Spa,Monza] [--all] [--cars gt] [--laps 8]
                                    [--json PATH]

For each track and benchmark car, on the drive line (mintime's under the car model with
LINE_MARGIN_M to spare each side, as `racingline drive` makes it):

- `car_s`: the car model's prediction of that line (`lap_time(..., model="car")`);
- `pm_s`: the thesis's point mass on the same line, and `pm_%` its gap to `car_s`;
- `limit_%`: the simulated car's quasi-steady limit on the line, vertex by vertex from the
  simulator's force laws with the yaw moment and discrete gear shifts (sim/limit.py, no
  driver), against `car_s`; `noshift_%` the same with shifts that take no time, in both
  (what is left once the two ways of charging a shift are taken out);
- `drive_s`, `drive_%`: the tracking driver's best of `--laps` laps from a flying start on the
  car line, against `car_s`. Its first lap aims at the car model's speeds at plan_grip (0.95)
  of the grip (`lap1_%`, today's driver without learning); after each lap it re-plans with a
  grip fraction per vertex learned from that lap (sim/driver.py, learned_grip); `best` is the
  best lap's number, `grip` the mean grip fraction its plan used. `plan_%` is the car model's
  lap of the speeds the best lap aimed at (the margin the driver kept: `drive_%` - `plan_%`
  is what its tracking loses); `off_m` the largest distance of the car's footprint outside
  the edges over all the laps;
- `pm_line_s`: the same driver, car, model and laps on the point mass's mintime line with the
  same margin (its best lap), and `win_s` = `pm_line_s` - `drive_s`: what the car model's line
  gains when driven.

Last, `cornering drag`: what the simulated car's tyres cost in steady cornering at 97 % of its
grip (at 30 and 70 m/s), which the car model charges (`cornering_drag`, racingline.tyre, as
sim/limit.py does; "none" leaves it out): a tyre's force is square to its wheel,
which runs at a slip angle to its path, so a cornering force pulls the car back by F_y sin(alpha)
(sim/model.py's force laws, solved for the steady turn, coasting; against the aero drag there).

The last lines count the issue's targets: `limit_%` within 0.5 %, `drive_%` within 1.5 % on the
track throughout (all laps completed, `off_m` 0), and the car line driven faster than the
point-mass line.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import replace

import numpy as np
from _common import (
    CARS,
    Col,
    Table,
    all_tracks,
    car,
    header,
    names,
    require_shared,
    track,
    write_json,
)
from scipy.optimize import fsolve

from racingline import Vehicle
from racingline.laptime import lap_time
from racingline.sim import drive, dynamics_for, margin_line
from racingline.sim import model as sim
from racingline.sim.driver import TRACKING_PARAMS
from racingline.sim.limit import limit_lap_time_s
from racingline.vehicle import G


def cornering_drag(vehicle: Vehicle, v: float, frac: float = 0.97) -> tuple[float, float, float]:
    """(lateral acceleration, the tyres' drag along the path, the aero drag), m/s^2, of the
    simulated car coasting in a steady turn at speed v and `frac` of its cornering limit: the
    body slip and the steering angle solved so that the lateral and yaw accelerations vanish
    (the rear short of its peak), the derivatives taken by one sim/model.py step of 1 us."""
    p, gears, rpm_t, torque_t = sim.car_arrays(vehicle)
    ay = frac * vehicle.mu * (p[sim.M] * G + p[sim.KDF] * v * v) / p[sim.M]
    k1, k2, dt = np.empty(6), np.empty(6), 1e-6

    def rates(x: np.ndarray) -> np.ndarray:
        vy, delta = x
        st = np.zeros(sim.N_STATE)
        st[sim.VX], st[sim.VY], st[sim.R], st[sim.STEER] = math.sqrt(v * v - vy * vy), vy, \
            ay / v, delta
        st[sim.GEAR] = sim.start_gear(v, p, gears) if p[sim.CVT] < 0.5 else 0.0
        before = st.copy()
        sim.step(st, p, gears, rpm_t, torque_t, 0.0, delta / (p[sim.SMAX] *
                 sim.steer_reach(v, p)), vehicle.mu, True, dt, k1, k2, np.empty(0))
        return (st[[sim.VX, sim.VY, sim.R]] - before[[sim.VX, sim.VY, sim.R]]) / dt

    # from the kinematic steering angle: the other root is a drift, the rear past its peak
    vy, delta = fsolve(lambda x: rates(x)[1:], [0.0, (p[sim.LF] + p[sim.LR]) * ay / v / v])
    vx = math.sqrt(v * v - vy * vy)
    along = vx * rates(np.array([vy, delta]))[0] / v
    aero = -p[sim.KDRAG] * v * v / p[sim.M]
    return ay, along - aero, aero


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tracks", help="comma-separated shared tracks (default Budapest,Monza,Spa)")
    ap.add_argument("--all", action="store_true", help="all 13 shared tracks")
    ap.add_argument("--cars", help=f"comma-separated cars (default {','.join(CARS)})")
    ap.add_argument("--laps", type=int, default=8, help="laps per drive (default 8: the "
                    "tracking driver's learning settles in about 6)")
    ap.add_argument("--json", help="also write the results as JSON to this path ('-': stdout)")
    args = ap.parse_args()
    require_shared()
    out = sys.stderr if args.json == "-" else sys.stdout
    header(out)
    cols = [Col("track", width=11), Col("car", width=7), Col("car_s", ".3f"),
            Col("pm_s", ".3f"), Col("pm_%", "+.2f"), Col("limit_%", "+.2f"),
            Col("noshift_%", "+.2f"), Col("drive_s", ".3f"), Col("drive_%", "+.2f"),
            Col("lap1_%", "+.2f"), Col("best", "d"), Col("grip", ".3f"),
            Col("plan_%", "+.2f"), Col("off_m", ".2f"),
            Col("pm_line_s", ".3f"), Col("win_s", "+.3f"), Col("wall_s", ".1f")]
    table = Table(cols, out, "the car model's prediction of its drive line against the point "
                  "mass, the simulated car's limit (no driver) and the tracking driver; win_s: "
                  "the car line's lap against the point-mass line's, both driven")
    tnames = all_tracks() if args.all else names(args.tracks, ("Budapest", "Monza", "Spa"))
    for tname in tnames:
        tr = track(tname)
        for cname in names(args.cars, CARS):
            t0 = time.perf_counter()
            vehicle = car(cname)
            line = margin_line(tr, vehicle, model="car")
            car_s = lap_time(line, vehicle, model="car").time_s
            pm_s = lap_time(line, vehicle).time_s
            limit = limit_lap_time_s(line, vehicle)
            still = vehicle.replace(dynamics=replace(dynamics_for(vehicle), shift_time_s=0.0))
            noshift = limit_lap_time_s(line, still) / lap_time(line, still, model="car").time_s
            own = drive(tr, vehicle, line, laps=args.laps)
            other = drive(tr, vehicle, margin_line(tr, vehicle), laps=args.laps)
            best = int(np.argmin(own.lap_times_s)) if own.lap_times_s else 0
            lap = own.best_lap_s if own.completed else float("nan")
            lap_pm = other.best_lap_s if other.completed else float("nan")
            lap1 = own.lap_times_s[0] if own.lap_times_s else float("nan")
            plan = own.lap_plan_s[best]
            grip = own.lap_grip[best]
            table.row(track=tname, car=cname, car_s=car_s, pm_s=pm_s,
                      **{"pm_%": 100 * (pm_s / car_s - 1), "limit_%": 100 * (limit / car_s - 1),
                         "noshift_%": 100 * (noshift - 1), "drive_%": 100 * (lap / car_s - 1),
                         "lap1_%": 100 * (lap1 / car_s - 1), "plan_%": 100 * (plan / car_s - 1)},
                      drive_s=lap, best=best + 1, grip=grip, off_m=own.max_off_track_m,
                      pm_line_s=lap_pm, win_s=lap_pm - lap, wall_s=time.perf_counter() - t0)
    rows = table.rows
    n = len(rows)
    lim = [r["limit_%"] for r in rows]
    drv = [r["drive_%"] for r in rows]
    print(f"limit_% {min(lim):+.2f} to {max(lim):+.2f} (median {float(np.median(lim)):+.2f}); "
          f"within 0.5 %: {sum(abs(x) <= 0.5 for x in lim)} of {n}", file=out)
    ok = sum(abs(r["drive_%"]) <= 1.5 and r["off_m"] == 0.0 for r in rows)
    print(f"drive_% (best lap) {np.nanmin(drv):+.2f} to {np.nanmax(drv):+.2f} (median "
          f"{float(np.nanmedian(drv)):+.2f}); within 1.5 % and on the track: {ok} of {n}; "
          f"off the track on {sum(r['off_m'] > 0.0 for r in rows)} of {n}, not completed on "
          f"{sum(bool(np.isnan(r['drive_%'])) for r in rows)}", file=out)
    first = [r["lap1_%"] for r in rows]
    print(f"lap1_% (the first lap, at plan_grip {TRACKING_PARAMS['plan_grip']}) "
          f"{np.nanmin(first):+.2f} to {np.nanmax(first):+.2f}; within 1.5 %: "
          f"{sum(abs(x) <= 1.5 for x in first)} of {n}", file=out)
    wins = [r["win_s"] for r in rows]
    print(f"win_s {np.nanmin(wins):+.3f} to {np.nanmax(wins):+.3f} s; the car line driven "
          f"faster: {sum(w > 0 for w in wins)} of {n}", file=out)
    ns = [r["noshift_%"] for r in rows]
    print(f"noshift_% {min(ns):+.2f} to {max(ns):+.2f}; within 0.5 %: "
          f"{sum(abs(x) <= 0.5 for x in ns)} of {n}", file=out)
    loss = [r["drive_%"] - r["plan_%"] for r in rows]
    print(f"the driver's tracking loss (drive_% - plan_%) {np.nanmin(loss):+.2f} to "
          f"{np.nanmax(loss):+.2f}; its plan's margin (plan_%) "
          f"{min(r['plan_%'] for r in rows):+.2f} to {max(r['plan_%'] for r in rows):+.2f}",
          file=out)
    pm = [r["pm_%"] for r in rows]
    print(f"pm_% (the point mass against the car model) {min(pm):+.2f} to {max(pm):+.2f}",
          file=out)
    for cname in names(args.cars, CARS):
        drags = [cornering_drag(car(cname), v) for v in (30.0, 70.0)]
        print(f"cornering drag, {cname}: " + "; ".join(
            f"{v:.0f} m/s, a_y {ay:.1f}: tyres {-d:.2f} m/s^2 ({-100 * d / ay:.1f} % of a_y), "
            f"aero {-a:.2f}" for v, (ay, d, a) in zip((30, 70), drags, strict=True)), file=out)
    write_json(args.json, {"rows": rows})


if __name__ == "__main__":
    main()
