"""Every line optimizer side by side: lap time, wall time, gap to the best, per track and car.

    python bench/bench_methods.py [--tracks Spa,Monza] [--cars gt] [--all] [--nlp] [--json PATH]

Methods: mintime, linear, mincurv (1 and 3 iterations), spring, shortest, the GA seeded with the
linear line, and with --nlp the IPOPT reference (slow: minutes per run; it starts from the
linear line) with the speed-up of mintime over it. Every lap time is the estimate of the line
the method returned (flying lap, native spacing, the three benchmark cars).
"""

from __future__ import annotations

import argparse
import sys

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

RUNS = (("mintime", "mintime", {}), ("linear", "linear", {}), ("mincurv", "mincurv", {}),
        ("mincurv3", "mincurv", {"iterations": 3}), ("spring", "spring", {}),
        ("shortest", "shortest", {}))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tracks", help="comma-separated shared tracks (default Budapest,Monza,Spa)")
    ap.add_argument("--all", action="store_true", help="all 13 shared tracks")
    ap.add_argument("--cars", help=f"comma-separated cars (default {','.join(CARS)})")
    ap.add_argument("--nlp", action="store_true", help="also the IPOPT reference (slow)")
    ap.add_argument("--json", help="also write the results as JSON to this path ('-': stdout)")
    args = ap.parse_args()
    require_shared()
    out = sys.stderr if args.json == "-" else sys.stdout
    header(out)
    warm = builtin_track("oval")
    for _, method, opts in RUNS:  # compile every kernel off the clock
        optimize(warm, car("gt"), method=method, **opts)
    labels = [label for label, _, _ in RUNS] + ["ga_seeded"] + (["nlp"] if args.nlp else [])
    cols = [Col("track", width=11), Col("car", width=7)]
    for label in labels:
        cols += [Col(f"{label}_s", ".3f"), Col(f"{label}_rt", ".2f")]
    cols += [Col("best"), Col("mintime_gap_%", ".3f")]
    if args.nlp:
        cols += [Col("nlp/mintime_rt", ".1f")]
    table = Table(cols, out, "lap time (s) and wall time (rt, s) of each method; gap of mintime "
                  "to the best line")
    tnames = all_tracks() if args.all else names(args.tracks, ("Budapest", "Monza", "Spa"))
    for tname in tnames:
        tr = track(tname)
        for cname in names(args.cars, CARS):
            vehicle = car(cname)
            row: dict = {"track": tname, "car": cname}
            results = {}
            for label, method, opts in RUNS:
                results[label] = optimize(tr, vehicle, method=method, **opts)
            results["ga_seeded"] = optimize(tr, vehicle, method="ga",
                                            init=results["linear"].offsets, population=30,
                                            generations=30, seed=0)
            if args.nlp:
                results["nlp"] = optimize(tr, vehicle, method="nlp",
                                          init=results["linear"].offsets)
            for label, res in results.items():
                row[f"{label}_s"] = res.time_s
                row[f"{label}_rt"] = res.runtime_s
            best = min(results, key=lambda k: results[k].time_s)
            row["best"] = best
            row["mintime_gap_%"] = 100 * (results["mintime"].time_s / results[best].time_s - 1)
            if args.nlp:
                row["nlp/mintime_rt"] = results["nlp"].runtime_s / results["mintime"].runtime_s
            table.row(**row)
    wins = sum(r["best"] == "mintime" for r in table.rows)
    print(f"\nmintime gives the lowest lap time in {wins} of {len(table.rows)} cases; slowest "
          f"mintime run {max(r['mintime_rt'] for r in table.rows):.2f} s (target <= 1 s)",
          file=out, flush=True)
    write_json(args.json, {"rows": table.rows})


if __name__ == "__main__":
    main()
