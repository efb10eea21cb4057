"""Benchmark: where the car model's plan loses in TORCS to a plan the car does not follow.

    python bench/bench_torcs_corners.py [--track e-track-4] [--car car1-ow1]
                                        [--grip 1.02] [--pm-grip 0.94] [--step 250]

Two plans on one TORCS road track and class, each raced once (3 laps from a standing start,
racingline's robot, the car model's wings where they differ): the car model's
(`racingline torcs race --grip G`: its mintime line over the track's heights with the caps),
which the car follows to 1-2 %, and the point mass's at its own grip without the heights,
which it does not follow (the robot at the car's limit where the plan asks more). On each
one's fastest lap: the time through each stretch of `--step` metres of the track, the
difference, the running difference, and the least speed of the car and of its plan in the
stretch. What it isolates: a lap-time model within 2 % over a lap can still be 10-20 % off
in a corner (a crest, a corner entered at the end of a long straight); where the car
model's plan is slower through a stretch and its car at the plan's speed, the model is the
limit there, not the driver. Needs TORCS and `racingline torcs setup`.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
from _common import Col, Table, header, write_json

from racingline.torcs.calibration import CAR_SETTINGS, choose_wings
from racingline.torcs.car import torcs_car
from racingline.torcs.install import setup
from racingline.torcs.plan import SPACING_M, plan_line, resample_heights, run_test
from racingline.torcs.tracks import export_track, track_heights


def fastest_lap(tele: dict[str, np.ndarray]) -> np.ndarray | None:
    """The telemetry samples of the fastest complete lap after the first (None: none)."""
    lap = tele["lap"].astype(int)
    t, d = tele["t_s"], tele["dist_m"]
    best, best_dur = None, np.inf
    for k in np.unique(lap)[1:]:
        m = np.flatnonzero(lap == k)
        if len(m) < 10 or d[m][0] > 50.0 or d[m].max() < 0.97 * d.max():
            continue  # not a whole lap (the race's last samples, a lap cut short)
        dur = t[m][-1] - t[m][0]
        if dur < best_dur:
            best, best_dur = m, dur
    return best


def stretches(tele: dict[str, np.ndarray], lap: np.ndarray, edges: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Through each stretch [edges[i], edges[i+1]) of the lap: the time, the car's least
    speed and the plan's (the robot's reference) least speed."""
    d = tele["dist_m"][lap]
    order = np.argsort(d)
    t = np.interp(edges, d[order], (tele["t_s"][lap] - tele["t_s"][lap][0])[order])
    v_min, ref_min = [], []
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        k = (d >= lo) & (d < hi)
        v_min.append(tele["v_mps"][lap][k].min() if k.any() else np.nan)
        ref_min.append(tele["v_ref_mps"][lap][k].min() if k.any() else np.nan)
    return np.diff(t), np.asarray(v_min), np.asarray(ref_min)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--track", default="e-track-4", help="TORCS road track (default e-track-4)")
    ap.add_argument("--car", default="car1-ow1", help="TORCS car (default car1-ow1)")
    ap.add_argument("--grip", type=float, default=1.02,
                    help="the car model's plan's grip factor (default 1.02)")
    ap.add_argument("--pm-grip", type=float, default=0.94,
                    help="the point mass's plan's grip factor (default 0.94)")
    ap.add_argument("--step", type=float, default=250.0, help="stretch length, m (250)")
    ap.add_argument("--json", help="also write the results as JSON to this path ('-': stdout)")
    args = ap.parse_args()
    header(sys.stdout)
    torcs = setup(progress=False)
    raw = export_track(torcs, args.track)
    track = raw.resample(SPACING_M)
    z_m = resample_heights(raw, track_heights(torcs, args.track), track)
    wings = choose_wings(torcs, track, args.car, z_m=z_m, settings=CAR_SETTINGS)
    vehicle = torcs_car(torcs.datadir, args.car, wings).vehicle
    plans = {"car": plan_line(track, vehicle, args.grip, z_m=z_m, wings_deg=wings,
                              model="car"),
             "point-mass": plan_line(track, vehicle, args.pm_grip, z_m=z_m, wings_deg=wings,
                                     model="point-mass", profile="flat")}
    laps, teles = {}, {}
    for key, plan in plans.items():
        test = run_test(torcs, args.track, args.car, plan, 3)
        tele = test.result.telemetry
        lap = None if tele is None else fastest_lap(tele)
        best = test.result.best_lap_s
        gap = "-" if best is None else f"{100.0 * (best / plan.estimate_s - 1.0):+.2f} %"
        print(f"{key:10s} plan: grip {plan.grip:g}, profile {plan.profile}, estimate "
              f"{plan.estimate_s:.3f} s, raced {best} s ({gap} over it), {test.why}")
        if lap is None:
            print(f"no whole lap of the {key} plan to compare")
            return
        laps[key], teles[key] = lap, tele
    length = min(teles[k]["dist_m"][laps[k]].max() for k in plans)
    edges = np.append(np.arange(0.0, length, args.step), length)
    t_car, v_car, ref_car = stretches(teles["car"], laps["car"], edges)
    t_pm, v_pm, ref_pm = stretches(teles["point-mass"], laps["point-mass"], edges)
    cols = [Col("from_m", ".0f"), Col("car_s", ".2f"), Col("pm_s", ".2f"),
            Col("loss_s", "+.2f"), Col("running_s", "+.2f"), Col("car_vmin", ".1f"),
            Col("car_plan_vmin", ".1f"), Col("pm_vmin", ".1f"), Col("pm_plan_vmin", ".1f")]
    table = Table(cols, sys.stdout,
                  f"{args.track} / {args.car}: the car model's plan (grip {args.grip:g}) "
                  f"against the point mass's (grip {args.pm_grip:g}), each one's fastest lap, "
                  f"by stretches of {args.step:g} m; loss_s: the car model's plan's time "
                  "minus the point mass's")
    running = np.cumsum(t_car - t_pm)
    for i in range(len(t_car)):
        table.row(from_m=edges[i], car_s=t_car[i], pm_s=t_pm[i], loss_s=t_car[i] - t_pm[i],
                  running_s=running[i], car_vmin=v_car[i], car_plan_vmin=ref_car[i],
                  pm_vmin=v_pm[i], pm_plan_vmin=ref_pm[i])
    worst = np.argsort(t_pm - t_car)[:3]
    print("the car model's plan loses most from " + ", ".join(
        f"{edges[i]:.0f} m ({t_car[i] - t_pm[i]:+.2f} s: the car at least {v_car[i]:.1f} "
        f"m/s, its plan {ref_car[i]:.1f}; the point mass's car {v_pm[i]:.1f})"
        for i in worst))
    write_json(args.json, {"track": args.track, "car": args.car, "grip": args.grip,
                           "pm_grip": args.pm_grip, "rows": table.rows})


if __name__ == "__main__":
    main()
