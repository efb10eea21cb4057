"""Benchmark: where racingline's robot loses to its plan in TORCS, and whether its gains move it.

    python bench/bench_torcs_gap.py [--tracks g-track-1,e-track-2] [--classes car1-trb1]
                                    [--grip 0.90] [--variants "OUT0=0.6;K_P=0.06"]

For each track and class: the car model's plan (`racingline torcs race --grip G`: mintime's
line at grip factor G over the track's heights with the caps, the car model's wings) raced
once (3 laps from a standing start) with the robot's own gains and once with each variant
(`RACINGLINE_GAINS`, the robot's tuning knobs: lift when wide, traction control, slip
feed-forward, lateral feedback). Columns: the plan's estimate, the raced best lap and its gap
to the plan (`plan_gap_pct`), and on the best lap of the telemetry the time lost to the
plan's speed, the integral of (1 - v / v_plan) dt (it approximates the gap: the robot's own
path differs a little from the plan's line), split by what the robot was doing: full
throttle (`full_s`), part throttle or coasting (`part_s`) and braking (`brake_s`); `wide_m`
the furthest the car ran outside its line in a curve on that lap, `clean` the calibration's
judgement. What it isolates: if the driver (its gains) were what loses to the plan, some
variant would close the gap; where none does, the car falls short of what the plan asks of
it. Needs TORCS and `racingline torcs setup`.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np
from _common import Col, Table, header, write_json

from racingline.torcs.calibration import CAR_SETTINGS, choose_wings
from racingline.torcs.car import torcs_car
from racingline.torcs.install import setup
from racingline.torcs.plan import SPACING_M, plan_line, resample_heights, run_test
from racingline.torcs.tracks import export_track, track_heights

VARIANTS = ("OUT0=0.6", "OUT_RANGE=3", "SLIP_CAP=0.12", "K_AY=0.0045", "TC_FRAC=1.2",
            "K_P=0.06")


def best_lap_losses(tele: dict[str, np.ndarray]) -> dict[str, float]:
    """On the fastest complete lap after the first: the time lost to the plan's speed by
    phase (full throttle, part throttle, braking) and the furthest the car ran wide."""
    lap = tele["lap"].astype(int)
    t = tele["t_s"]
    best, best_dur = None, np.inf
    for k in np.unique(lap)[1:-1]:  # the first lap starts from rest; the last is cut off
        m = lap == k
        dur = t[m][-1] - t[m][0]
        if m.sum() > 10 and dur < best_dur:
            best, best_dur = k, dur
    if best is None:
        return {}
    m = np.flatnonzero(lap == best)
    dt = np.diff(t[m], append=t[m][-1] + np.median(np.diff(t[m])))
    loss = dt * (1.0 - tele["v_mps"][m] / np.maximum(tele["v_ref_mps"][m], 1.0))
    brake = tele["brake"][m] > 0.02
    full = (tele["throttle"][m] > 0.98) & ~brake
    part = ~full & ~brake
    # wide: outside the line in a curve (the steering over 0.05 of its lock), the lateral
    # error against the steering's direction (the robot's own sign: left positive)
    steer = tele["steer"][m]
    wide = np.where(np.abs(steer) > 0.05, -tele["lateral_error_m"][m] * np.sign(steer), 0.0)
    return {"full_s": float(loss[full].sum()), "part_s": float(loss[part].sum()),
            "brake_s": float(loss[brake].sum()), "wide_m": float(max(wide.max(), 0.0))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tracks", default="g-track-1,e-track-2,wheel-1",
                    help="comma-separated TORCS road tracks (default g-track-1,e-track-2,"
                    "wheel-1: three of the largest gaps to the plan in bench_torcs)")
    ap.add_argument("--classes", default="car1-trb1,car1-ow1", help="comma-separated cars")
    ap.add_argument("--grip", type=float, default=0.90,
                    help="the plans' grip factor (default 0.90: the car model's cornering "
                    "speeds are TORCS's there on g-track-1)")
    ap.add_argument("--variants", default=";".join(VARIANTS),
                    help="';'-separated RACINGLINE_GAINS settings raced beside the robot's own")
    ap.add_argument("--json", help="also write the results as JSON to this path ('-': stdout)")
    args = ap.parse_args()
    header(sys.stdout)
    torcs = setup(progress=False)
    variants = ["-"] + [v for v in args.variants.split(";") if v]
    cols = [Col("track", width=12), Col("car", width=9), Col("gains", width=14),
            Col("estimate_s", ".3f"), Col("raced_s", ".3f"), Col("plan_gap_pct", "+.2f"),
            Col("full_s", "+.3f"), Col("part_s", "+.3f"), Col("brake_s", "+.3f"),
            Col("wide_m", ".2f"), Col("clean", width=5), Col("wall_s", ".1f")]
    table = Table(cols, sys.stdout, f"the car model's plan at grip {args.grip:g} raced by "
                  "racingline's robot with its gains and variants; the best lap's loss to the "
                  "plan's speed by phase")
    saved = os.environ.get("RACINGLINE_GAINS")
    try:
        for car_name in args.classes.split(","):
            for name in args.tracks.split(","):
                raw = export_track(torcs, name)
                track = raw.resample(SPACING_M)
                z_m = resample_heights(raw, track_heights(torcs, name), track)
                wings = choose_wings(torcs, track, car_name, z_m=z_m, settings=CAR_SETTINGS)
                vehicle = torcs_car(torcs.datadir, car_name, wings).vehicle
                plan = plan_line(track, vehicle, args.grip, z_m=z_m, wings_deg=wings,
                                 model="car")
                for gains in variants:
                    t0 = time.perf_counter()
                    os.environ["RACINGLINE_GAINS"] = "" if gains == "-" else gains
                    test = run_test(torcs, name, car_name, plan, 3)
                    best = test.result.best_lap_s
                    row = {"track": name, "car": car_name,
                           "gains": "own" if gains == "-" else gains,
                           "estimate_s": plan.estimate_s, "raced_s": best,
                           "plan_gap_pct": None if best is None else
                           100.0 * (best / plan.estimate_s - 1.0),
                           "clean": "yes" if test.clean else "no"}
                    if test.result.telemetry is not None:
                        row.update(best_lap_losses(test.result.telemetry))
                    row["wall_s"] = time.perf_counter() - t0
                    table.row(**row)
    finally:
        if saved is None:
            os.environ.pop("RACINGLINE_GAINS", None)
        else:
            os.environ["RACINGLINE_GAINS"] = saved
    for car_name in args.classes.split(","):
        for name in args.tracks.split(","):
            rows = [r for r in table.rows if r["car"] == car_name and r["track"] == name
                    and r["raced_s"] is not None]
            own = [r for r in rows if r["gains"] == "own"]
            if not own or len(rows) < 2:
                continue
            best = min(rows, key=lambda r: r["raced_s"])
            print(f"{name} / {car_name}: own gains {own[0]['plan_gap_pct']:+.2f} % over the "
                  f"plan (full throttle {own[0].get('full_s', float('nan')):+.3f} s); the best "
                  f"of {len(rows)} variants {best['gains']} {best['plan_gap_pct']:+.2f} %")
    write_json(args.json, {"grip": args.grip, "rows": table.rows})


if __name__ == "__main__":
    main()
