"""Benchmark: what the gearbox's shifts cost a lap in the car model and in the simulated car
(issue 17's road-car gap of bench_car_model's `limit_%`).

    python bench/bench_shifts.py [--tracks Spa,Monza] [--cars road] [--json PATH]

For each track (default all 13) and benchmark car, on its drive line (`margin_line` under the
car model), the time the up-shifts cost a lap, each against the same car with shifts that take
no time (`shift_time_s = 0`):

- `model_s`: the car model (`lap_time(..., model="car")`): each up-shift's lost drive spread
  over the speeds of its band (`kernels.envelope.shift_loss`), charged where the forward
  pass's gearbox shifts into the band (`kernels.envelope.gearbox_step`);
- `limit_s`: the simulated car's quasi-steady limit (sim/limit.py, no driver): no drive for
  `shift_time_s` after each up-shift, with the gearbox's hysteresis (down at shift_down_rpm),
  so that a corner whose slowest speed stays above the down-shift speed is left in the gear
  it was entered in and costs no shift;
- `over_%`: (model_s - limit_s) / the car model's lap: how much slower the shifts make the
  model than the car (it adds to limit_%, negative there).

Last, the same on a straight of each length between two 15 m hairpins, where every climb shifts
through all the gears: what a band charges against what the shift costs the car, with nothing
of the gearbox's state in the way. Before the gearbox was a state of the forward pass (the
bands charged wherever the speed was in one and the car accelerated), the road car's shifts
cost the model 0.06-0.32 % of the lap more than the car (median 0.16 %): the corners left in
the gear they were entered in, and those whose slowest speed is inside a band.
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

from racingline import Vehicle
from racingline.laptime import lap_time
from racingline.sim import dynamics_for, margin_line
from racingline.sim.limit import limit_lap_time_s

STRAIGHTS_M = (100.0, 400.0, 3000.0)
HAIRPIN_M = 15.0


def shift_costs(line: np.ndarray, vehicle: Vehicle) -> dict[str, float]:
    """The car model's and the limit's lap times and what the shifts cost in each."""
    still = vehicle.replace(dynamics=replace(dynamics_for(vehicle), shift_time_s=0.0))
    car_s = lap_time(line, vehicle, model="car").time_s
    free = limit_lap_time_s(line, still)
    return {"car_s": car_s,
            "model_s": car_s - lap_time(line, still, model="car").time_s,
            "limit_s": limit_lap_time_s(line, vehicle) - free}


def straight(length_m: float) -> np.ndarray:
    """A closed line: two straights of length_m joined by hairpins of HAIRPIN_M, 2 m apart."""
    r = HAIRPIN_M
    pts = [(x, -r) for x in np.arange(0.0, length_m, 2.0)]
    pts += [(length_m + r * np.cos(a), r * np.sin(a)) for a in np.arange(-np.pi / 2, np.pi / 2,
                                                                          2.0 / r)]
    pts += [(x, r) for x in np.arange(length_m, 0.0, -2.0)]
    pts += [(r * np.cos(a), r * np.sin(a)) for a in np.arange(np.pi / 2, 3 * np.pi / 2, 2.0 / r)]
    return np.array(pts)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tracks", help="comma-separated shared tracks (default all 13)")
    ap.add_argument("--cars", help=f"comma-separated cars (default {','.join(CARS)})")
    ap.add_argument("--json", help="also write the results as JSON to this path ('-': stdout)")
    args = ap.parse_args()
    require_shared()
    out = sys.stderr if args.json == "-" else sys.stdout
    header(out)
    cols = [Col("track", width=11), Col("car", width=7), Col("car_s", ".3f"),
            Col("model_s", ".3f"), Col("limit_s", ".3f"), Col("over_%", "+.3f")]
    table = Table(cols, out, "what the up-shifts cost a lap of the drive line: the car model "
                  "against the simulated car's limit")
    cars = names(args.cars, CARS)
    for tname in names(args.tracks, all_tracks()):
        tr = track(tname)
        for cname in cars:
            vehicle = car(cname)
            c = shift_costs(margin_line(tr, vehicle, model="car"), vehicle)
            table.row(track=tname, car=cname, **c,
                      **{"over_%": 100.0 * (c["model_s"] - c["limit_s"]) / c["car_s"]})
    for cname in cars:
        rows = [r for r in table.rows if r["car"] == cname]
        over = [r["over_%"] for r in rows]
        print(f"{cname}: the model's shifts cost {min(over):+.3f} to {max(over):+.3f} % of the "
              f"lap more than the car's (median {float(np.median(over)):+.3f})", file=out)
    print(file=out)
    cols2 = [Col("straight_m", ".0f"), Col("car", width=7), Col("car_s", ".3f"),
             Col("model_s", ".3f"), Col("limit_s", ".3f")]
    table2 = Table(cols2, out, f"the same between two {HAIRPIN_M:g} m hairpins: every climb "
                   "shifts through the gears")
    for length in STRAIGHTS_M:
        line = straight(length)
        for cname in cars:
            c = shift_costs(line, car(cname))
            table2.row(straight_m=length, car=cname, **c)
    write_json(args.json, {"rows": table.rows, "straights": table2.rows})


if __name__ == "__main__":
    main()
