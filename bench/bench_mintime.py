"""mintime under each lap-time model, side by side: lap time and wall time per track and car.

    python bench/bench_mintime.py [--tracks Spa,Monza] [--cars formula] [--repeats 3]
                                  [--json PATH]

For every track (default: all 13 shared ones, native spacing) and benchmark car, `optimize`
(mintime, flying lap) under the thesis's point mass and under the car's own model
(`model="car"`), one after the other on the same machine: each lap time, its best wall time of
`--repeats` runs, the car model's best process CPU time (`car_cpu`: what a machine loaded by
other work leaves of it) and its value-and-gradient evaluations (`car_evals`, over all the
levels: with car_rt what the line search costs), and the ratio of the car's wall time to the
point mass's (the car's envelope is built once per car, before the clock starts, as a session
does). The issue-17 target: at most 1 s per circuit under the car model. A run is
deterministic, so repeats give the same line; only the wall time varies with the machine's
load.
"""

from __future__ import annotations

import argparse
import sys
import time

import _common as bench

from racingline.circuits import builtin_track
from racingline.envelope import car_envelope
from racingline.optimize import optimize

TARGET_S = 1.0


def best_run(tr, vehicle, model: str, repeats: int):
    """(result, best wall time, best process CPU time in s) of `repeats` mintime runs."""
    best = None
    wall = cpu = float("inf")
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        res = optimize(tr, vehicle, model=model)
        wall = min(wall, time.perf_counter() - t0)
        cpu = min(cpu, time.process_time() - c0)
        if best is not None and res.time_s != best.time_s:
            sys.exit(f"{tr.name}: mintime is not deterministic ({best.time_s} s, then "
                     f"{res.time_s} s)")
        best = res
    return best, wall, cpu


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    bench.add_case_options(ap)
    ap.add_argument("--repeats", type=int, default=3,
                    help="runs per case; the best wall time counts (default 3)")
    args = ap.parse_args()
    if args.repeats < 1:
        sys.exit(f"--repeats: needs at least 1, got {args.repeats}")
    bench.require_shared()
    out = sys.stderr if args.json == "-" else sys.stdout
    bench.header(out)
    for model in ("point-mass", "car"):  # compile the kernels off the clock
        optimize(builtin_track("oval"), bench.car("gt"), model=model)
    cols = [bench.Col("track", width=11), bench.Col("car", width=7), bench.Col("n", "d", 5),
            bench.Col("pm_s", ".3f", 8), bench.Col("pm_rt", ".2f"), bench.Col("car_s", ".3f", 8),
            bench.Col("car_rt", ".2f"), bench.Col("car_cpu", ".2f"), bench.Col("car_evals", "d"),
            bench.Col("car/pm_rt", ".2f")]
    table = bench.Table(cols, out, "mintime under the point mass and the car model: lap time "
                        f"(s) and best wall time (rt, s) of {args.repeats}")
    for tname in bench.names(args.tracks, bench.all_tracks()):
        tr = bench.track(tname)
        for cname in bench.names(args.cars, bench.CARS):
            vehicle = bench.car(cname)
            car_envelope(vehicle)  # built once per car, as in a session
            pm, pm_rt, _ = best_run(tr, vehicle, "point-mass", args.repeats)
            cm, car_rt, car_cpu = best_run(tr, vehicle, "car", args.repeats)
            table.row(track=tname, car=cname, n=tr.n, pm_s=pm.time_s, pm_rt=pm_rt,
                      car_s=cm.time_s, car_rt=car_rt, car_cpu=car_cpu, car_evals=cm.evaluations,
                      **{"car/pm_rt": car_rt / pm_rt})
    rows = table.rows
    worst = max(rows, key=lambda r: r["car_rt"])
    ratios = sorted(r["car/pm_rt"] for r in rows)
    print(f"\ncar model: slowest run {worst['car_rt']:.2f} s ({worst['track']} / {worst['car']}; "
          f"target <= {TARGET_S:g} s), {sum(r['car_rt'] <= TARGET_S for r in rows)} of "
          f"{len(rows)} within it; its CPU time at most {max(r['car_cpu'] for r in rows):.2f} s "
          "(what a loaded machine's wall time hides)", file=out)
    print(f"point mass: slowest run {max(r['pm_rt'] for r in rows):.2f} s; car / point mass "
          f"wall time {ratios[0]:.2f} to {ratios[-1]:.2f} (median {ratios[len(ratios) // 2]:.2f})",
          file=out, flush=True)
    bench.write_json(args.json, {"target_s": TARGET_S, "repeats": args.repeats, "rows": rows})


if __name__ == "__main__":
    main()
