"""Benchmark: what the point mass leaves out. The lap time the simulator's car can drive on its
line, with each of the single-track car's effects in turn taken away, against the estimate.

    python bench/bench_car_limit.py [--tracks Spa,Monza] [--all] [--cars gt] [--json PATH]

For each track and benchmark car the line is the one `racingline drive` follows (mintime's with
LINE_MARGIN_M to spare); `predicted_s` is its lap-time estimate (the point mass: one friction
circle for the whole car, power P / v). The other columns are the lap time of the speed profile
the simulated car can follow on that line (sim/limit.py, full grip, no driver), in % against
the prediction:

- `car_%`: the car as it drives by default (load transfer, its driven axle, the gearbox, the
  yaw moment a change of curvature needs);
- `no_yaw_%`: without the yaw-moment term;
- `no_transfer_%`: with no load transfer (centre of gravity on the ground);
- `awd_%`: all four wheels driven, each axle as far as its grip allows;
- `cvt_%`: the CVT (the estimate's constant power) instead of the gearbox;
- `no_tyre_drag_%`: without the tyres' cornering drag (`cornering_drag = "none"`);
- `matched_%`: all of the last four together and no yaw term: the estimate's own assumptions,
  which should bring the car back to the point mass (what is left is each axle's share of the
  cornering force against its share of the downforce).

No driver can beat `car_%`; bench_drive.py measures how close the drivers come to it.
"""

from __future__ import annotations

import argparse
import sys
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

from racingline.laptime import lap_time
from racingline.sim import dynamics_for, margin_line
from racingline.sim.limit import limit_lap_time_s

VARIANTS = {"car_%": ({}, True), "no_yaw_%": ({}, False),
            "no_transfer_%": ({"cg_height_m": 1e-6}, True), "awd_%": ({"drive": "all"}, True),
            "cvt_%": ({"transmission": "cvt"}, True),
            "no_tyre_drag_%": ({"cornering_drag": "none"}, True),
            "matched_%": ({"cg_height_m": 1e-6, "drive": "all", "transmission": "cvt",
                           "cornering_drag": "none"}, False)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tracks", help="comma-separated shared tracks (default Budapest,Monza,Spa)")
    ap.add_argument("--all", action="store_true", help="all 13 shared tracks")
    ap.add_argument("--cars", help=f"comma-separated cars (default {','.join(CARS)})")
    ap.add_argument("--json", help="also write the results as JSON to this path ('-': stdout)")
    args = ap.parse_args()
    require_shared()
    out = sys.stderr if args.json == "-" else sys.stdout
    header(out)
    cols = [Col("track", width=11), Col("car", width=7), Col("predicted_s", ".3f")]
    cols += [Col(k, "+.2f") for k in VARIANTS]
    table = Table(cols, out, "the simulated car's own limit on its drive line (no driver), % "
                  "against the point-mass estimate of that line")
    tnames = all_tracks() if args.all else names(args.tracks, ("Budapest", "Monza", "Spa"))
    for tname in tnames:
        tr = track(tname)
        for cname in names(args.cars, CARS):
            vehicle = car(cname)
            line = margin_line(tr, vehicle)
            pred = lap_time(line, vehicle).time_s
            row = {"track": tname, "car": cname, "predicted_s": pred}
            for key, (change, yaw) in VARIANTS.items():
                v = vehicle.replace(dynamics=replace(dynamics_for(vehicle), **change))
                row[key] = 100.0 * (limit_lap_time_s(line, v, yaw=yaw) / pred - 1.0)
            table.row(**row)
    for key in VARIANTS:
        vals = [r[key] for r in table.rows]
        print(f"{key:14s} {min(vals):+.2f} to {max(vals):+.2f} % (median "
              f"{float(np.median(vals)):+.2f} %)", file=out)
    write_json(args.json, {"rows": table.rows})


if __name__ == "__main__":
    main()
