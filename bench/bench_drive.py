"""Benchmark: the simulated drive of each car's mintime line, per track and car, both drivers.

    python bench/bench_drive.py [--tracks Spa,Monza] [--all] [--cars gt] [--laps 3] [--json PATH]

For each track and benchmark car: `line0_s`, the estimate of its mintime line, and the lines
driven: mintime's for the car with room to spare on each side (the optimal line touches the edges;
a driven car is never exactly on it): LINE_MARGIN_M (0.6 m) for the tracking driver, the thesis
driver's per-car margin (it cuts corners by metres) for the thesis's (both lines the point mass's
mintime; `bench_car_model.py` drives the car model's). `predicted_s` / `thesis_pred_s` is the
estimate of each under the car model, drive's default, whose speeds both drivers aim at (`line0_s`
is the point mass's); `car_ref_s` the simulated car's quasi-steady limit on the tracking line at
full grip (sim/limit.py, no driver: what load transfer, the driven axle and the gearbox cost; see
bench_car_limit.py for each effect alone), `cvt_ref_s` the same with the CVT (the optimizer's
constant power) instead of the gearbox. Then for each driver the best completed lap of `--laps` (a
flying start, so every lap is a flying lap; the tracking driver learns the track lap by lap, its
first lap at 95 % of the grip, see bench_car_model.py), its gap to the prediction in % (`_gap_%`)
and to the car's own limit on that line (`_vs_car_%`), the largest distance of the car's footprint
outside the track edges, the largest distance from the line, whether all laps were completed, and
the real-time
factor (simulated time / wall time, one core, after the compile). The last lines count the issue's
targets: laps completed with the footprint on the track, within 5 % (thesis) and 1.5 % (tracking)
of the prediction, and the real-time factor against 500.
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

from racingline.circuits import builtin_track
from racingline.optimize import optimize
from racingline.sim import LINE_MARGIN_M, drive, dynamics_for, line_margin_m, margin_line
from racingline.sim.limit import limit_lap_time_s


def car_reference_s(points: np.ndarray, vehicle, cvt: bool = False) -> float:
    """The lap time of the speed profile the simulated car can drive on the line (grip 1);
    cvt: with its CVT instead of its gearbox."""
    if cvt:
        vehicle = vehicle.replace(dynamics=replace(dynamics_for(vehicle), transmission="cvt"))
    return limit_lap_time_s(points, vehicle)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tracks", help="comma-separated shared tracks (default Budapest,Monza,Spa)")
    ap.add_argument("--all", action="store_true", help="all 13 shared tracks")
    ap.add_argument("--cars", help=f"comma-separated cars (default {','.join(CARS)})")
    ap.add_argument("--laps", type=int, default=3, help="laps per drive (default 3)")
    ap.add_argument("--json", help="also write the results as JSON to this path ('-': stdout)")
    args = ap.parse_args()
    require_shared()
    out = sys.stderr if args.json == "-" else sys.stdout
    header(out)
    warm = builtin_track("oval")  # compile off the clock
    for d in ("tracking", "thesis"):
        drive(warm, car("gt"), margin_line(warm, car("gt"), line_margin_m(d, "gt")), laps=1,
              driver=d)
    cols = [Col("track", width=11), Col("car", width=7), Col("line0_s", ".3f"),
            Col("predicted_s", ".3f"),
            Col("car_ref_s", ".3f"), Col("cvt_ref_s", ".3f")]
    for d in ("tracking", "thesis"):
        if d == "thesis":
            cols += [Col("thesis_pred_s", ".3f")]
        cols += [Col(f"{d}_s", ".3f"), Col(f"{d}_gap_%", ".2f"), Col(f"{d}_vs_car_%", ".2f"),
                 Col(f"{d}_off_m", ".2f"),
                 Col(f"{d}_lat_m", ".2f"), Col(f"{d}_done", width=6)]
    cols += [Col("realtime_x", ".0f")]
    table = Table(cols, out, f"simulated drives of the mintime line with {LINE_MARGIN_M} m "
                  "margin (tracking) and the thesis driver's margin per car, "
                  f"{args.laps} laps from a flying start; lap = the best completed one")
    tnames = all_tracks() if args.all else names(args.tracks, ("Budapest", "Monza", "Spa"))
    for tname in tnames:
        tr = track(tname)
        for cname in names(args.cars, CARS):
            vehicle = car(cname)
            row = {"track": tname, "car": cname,
                   "line0_s": optimize(tr, vehicle).time_s}
            for d in ("tracking", "thesis"):
                line = margin_line(tr, vehicle, line_margin_m(d, cname))
                r = drive(tr, vehicle, line, laps=args.laps, driver=d)
                pred = "predicted_s" if d == "tracking" else "thesis_pred_s"
                row[pred] = r.predicted_lap_s
                lap = r.best_lap_s
                ref = car_reference_s(line, vehicle)
                if d == "tracking":
                    row["car_ref_s"] = ref
                    row["cvt_ref_s"] = car_reference_s(line, vehicle, cvt=True)
                row[f"{d}_s"] = lap
                row[f"{d}_gap_%"] = (None if lap is None
                                     else 100.0 * (lap / r.predicted_lap_s - 1.0))
                row[f"{d}_vs_car_%"] = None if lap is None else 100.0 * (lap / ref - 1.0)
                row[f"{d}_off_m"] = r.max_off_track_m
                row[f"{d}_lat_m"] = r.max_lateral_error_m
                row[f"{d}_done"] = "yes" if r.completed else "no"
                if d == "tracking":
                    row["realtime_x"] = r.real_time_factor
            table.row(**row)
    rows = table.rows
    n = len(rows)
    for d, target in (("thesis", 5.0), ("tracking", 1.5)):
        done = [r for r in rows if r[f"{d}_done"] == "yes"]
        clean = [r for r in done if r[f"{d}_off_m"] == 0.0]
        close = [r for r in done if r[f"{d}_gap_%"] <= target]
        gaps = [r[f"{d}_gap_%"] for r in done]
        span = f"{min(gaps):+.1f} to {max(gaps):+.1f} %" if gaps else "-"
        vs = [r[f"{d}_vs_car_%"] for r in done]
        vspan = f"{min(vs):+.1f} to {max(vs):+.1f} %" if vs else "-"
        print(f"{d}: completed {len(done)} of {n}, on track throughout {len(clean)} of {n}, "
              f"within {target} % of the prediction {len(close)} of {n} (gaps {span}; "
              f"against the car's own limit {vspan})", file=out)
    refs = [100.0 * (r["car_ref_s"] / r["predicted_s"] - 1.0) for r in rows]
    print(f"the car's own limit (car_ref_s) is {min(refs):+.1f} to {max(refs):+.1f} % from the "
          "prediction (the car model)", file=out)
    rt = [r["realtime_x"] for r in rows]
    print(f"real-time factor {min(rt):.0f}x to {max(rt):.0f}x (target >= 500x)", file=out)
    write_json(args.json, {"rows": rows})


if __name__ == "__main__":
    main()
