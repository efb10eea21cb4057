"""Benchmark: the optimizers on shared tracks at their native spacing, for the three cars.

For each track and car, side by side in one run (lap times are flying laps under the package's
estimate, runtimes wall-clock seconds of `racingline.optimize.optimize`):

- centre_s: the centre line's lap time;
- time_s, time_rt: the linear algorithm on lap time (`method="linear", objective="time"`, its
  default warm start from a curvature run included), its runtime, impr_% its gain over the
  centre line;
- curv_s, len_s (and runtimes): the lap time of the linear algorithm's minimum-curvature and
  shortest lines;
- ga_s, ga_rt: the genetic algorithm seeded with the linear time line (population 30,
  30 generations, seed 0); elitism means it is never slower than its seed (ga<=seed);
- ga_gain_ms: the seed's lap time minus the GA's;
- db_line_s: the lap time of the racetrack database's own racing line, as given (its own points,
  about 5 m apart; made for a narrower car, so up to about 0.9 m outside a 2 m car's bounds): a
  reference, not a line this car may drive;
- tum2m_s: where known, the lap time under this model of TUM's iterative minimum-curvature line
  for a 2 m wide car, computed on a 2 m spacing: a reference, not directly comparable with the
  native (~5 m) spacing here (spacing alone moves a lap time by ~0.1 %).

Then a GA from a random start (built-in 'club' track, gt, population 50, 100 generations) next
to the linear algorithm on the same case, and the check "a 5 km track at native spacing in at
most 60 s" for the linear time optimizer (its slowest run on tracks of at least 4.5 km).

    python bench/bench_optimizers.py [--quick] [--all] [--tracks Spa,Monza] [--cars gt]
"""

from __future__ import annotations

import argparse
import sys
import time

from _common import (
    CARS,
    Col,
    Table,
    all_tracks,
    car,
    database_raceline,
    header,
    machine,
    names,
    require_shared,
    track,
    write_json,
)

from racingline import lap_time
from racingline.circuits import builtin_track
from racingline.optimize import optimize
from racingline.track import Track
from racingline.vehicle import Vehicle

DEFAULT_TRACKS = ("Spa", "Monza", "Silverstone", "Budapest", "Hockenheim", "Zandvoort")
GA_SEEDED = {"population": 30, "generations": 30, "seed": 0}
GA_RANDOM = {"track": "club", "car": "gt", "population": 50, "generations": 100, "seed": 0}
LONG_TRACK_M = 4500.0
LIMIT_S = 60.0

#: TUM's iterative minimum-curvature lines' lap times under this model (2 m car, 2 m spacing)
TUM_2M = {
    "Spa": {"formula": 106.91, "gt": 142.08, "road": 185.06},
    "Monza": {"formula": 84.02, "gt": 107.42, "road": 142.32},
    "Silverstone": {"formula": 90.70, "gt": 123.19, "road": 159.36},
    "Budapest": {"formula": 81.85, "gt": 107.34, "road": 137.28},
}


def centre_time(t: Track, v: Vehicle) -> float:
    return lap_time(t.points(t.centerline_offsets(v.width_m)), v, mu_scale=t.mu_scale).time_s


def warm_up() -> float:
    """Load (or compile) every numba kernel the runs use on a small track, off the clock."""
    t0 = time.perf_counter()
    oval = builtin_track("oval")
    v = Vehicle.preset("gt")
    for obj in ("time", "curvature", "length"):
        optimize(oval, v, method="linear", objective=obj)
    optimize(oval, v, method="ga", population=4, generations=1)
    return time.perf_counter() - t0


def case(name: str, car_name: str) -> dict:
    t = track(name)
    v = car(car_name)
    centre = centre_time(t, v)
    lin = optimize(t, v, method="linear", objective="time")
    curv = optimize(t, v, method="linear", objective="curvature")
    length = optimize(t, v, method="linear", objective="length")
    ga = optimize(t, v, method="ga", init=lin.offsets, **GA_SEEDED)
    db = database_raceline(name)
    return {
        "track": name, "points": t.n, "length_km": t.length_m / 1000.0, "car": car_name,
        "centre_s": centre,
        "time_s": lin.time_s, "time_runtime_s": lin.runtime_s,
        "time_evaluations": lin.evaluations, "time_sweeps": lin.iterations,
        "improvement_pct": 100.0 * (centre - lin.time_s) / centre,
        "curvature_s": curv.time_s, "curvature_runtime_s": curv.runtime_s,
        "length_s": length.time_s, "length_runtime_s": length.runtime_s,
        "ga_s": ga.time_s, "ga_runtime_s": ga.runtime_s, "ga_evaluations": ga.evaluations,
        "ga_gain_s": lin.time_s - ga.time_s, "ga_not_worse": ga.time_s <= lin.time_s,
        "db_line_s": None if db is None else lap_time(db, v).time_s,
        "tum_mincurv_iter_2m_s": TUM_2M.get(name, {}).get(car_name),
    }


def ga_random_case() -> dict:
    t = builtin_track(GA_RANDOM["track"])
    v = car(GA_RANDOM["car"])
    centre = centre_time(t, v)
    ga = optimize(t, v, method="ga", population=GA_RANDOM["population"],
                  generations=GA_RANDOM["generations"], seed=GA_RANDOM["seed"])
    lin = optimize(t, v, method="linear", objective="time")
    return {**GA_RANDOM, "points": t.n, "length_km": t.length_m / 1000.0, "centre_s": centre,
            "ga_s": ga.time_s, "ga_runtime_s": ga.runtime_s, "ga_evaluations": ga.evaluations,
            "linear_s": lin.time_s, "linear_runtime_s": lin.runtime_s,
            "ga_over_linear_pct": 100.0 * (ga.time_s - lin.time_s) / lin.time_s}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tracks", help=f"comma-separated shared tracks "
                                     f"(default: {','.join(DEFAULT_TRACKS)})")
    ap.add_argument("--all", action="store_true", help="all 13 shared tracks")
    ap.add_argument("--cars", help=f"comma-separated cars (default: {','.join(CARS)})")
    ap.add_argument("--quick", action="store_true", help="Monza and gt only (a smoke run)")
    ap.add_argument("--json", metavar="PATH",
                    help="also write the results as JSON to PATH ('-': stdout, tables to stderr)")
    args = ap.parse_args(argv)
    require_shared()
    if args.quick:
        track_names, car_names = ["Monza"], ["gt"]
    else:
        track_names = all_tracks() if args.all else names(args.tracks, DEFAULT_TRACKS)
        car_names = names(args.cars, CARS)
    for name in track_names:  # fail early on a bad name, not after minutes of runs
        track(name)
    for car_name in car_names:
        car(car_name)
    out = sys.stderr if args.json == "-" else sys.stdout
    header(out)

    print(f"warm-up (numba kernels loaded off the clock): {warm_up():.1f} s", file=out)
    print("lap times in s (flying lap), runtimes (rt) in s; linear: method='linear'\n"
          "ga: seeded with the linear time line, population 30, 30 generations, seed 0; "
          "ga_gain_ms: seed minus GA\n"
          "db_line_s: the racetrack database's own racing line as given (made for a narrower "
          "car, may leave this car's bounds)\n"
          "tum2m_s: TUM iterative min-curvature line at 2 m spacing\n"
          "(db_line_s and tum2m_s are references only, not directly comparable)", file=out)
    tw = max(5, *map(len, track_names))
    table = Table([Col("track", width=tw), Col("points", "d"), Col("km", ".2f"),
                   Col("car", width=7), Col("centre_s", ".2f"), Col("time_s", ".2f"),
                   Col("time_rt", ".2f"), Col("impr_%", ".2f"), Col("curv_s", ".2f"),
                   Col("curv_rt", ".2f"), Col("len_s", ".2f"), Col("len_rt", ".2f"),
                   Col("ga_s", ".2f"), Col("ga_rt", ".2f"), Col("ga_gain_ms", ".1f"),
                   Col("ga<=seed", width=8), Col("db_line_s", ".2f"), Col("tum2m_s", ".2f")],
                  out)
    rows = []
    for name in track_names:
        for car_name in car_names:
            r = case(name, car_name)
            rows.append(r)
            table.row(track=name, points=r["points"], km=r["length_km"], car=car_name,
                      centre_s=r["centre_s"], time_s=r["time_s"], time_rt=r["time_runtime_s"],
                      **{"impr_%": r["improvement_pct"], "ga<=seed":
                         "yes" if r["ga_not_worse"] else "NO"},
                      curv_s=r["curvature_s"], curv_rt=r["curvature_runtime_s"],
                      len_s=r["length_s"], len_rt=r["length_runtime_s"], ga_s=r["ga_s"],
                      ga_rt=r["ga_runtime_s"], ga_gain_ms=1000.0 * r["ga_gain_s"],
                      db_line_s=r["db_line_s"], tum2m_s=r["tum_mincurv_iter_2m_s"])

    g = ga_random_case()
    rt = Table([Col("track"), Col("points", "d"), Col("car"), Col("pop", "d"), Col("gens", "d"),
                Col("centre_s", ".2f"), Col("ga_s", ".2f"), Col("ga_rt", ".2f"),
                Col("linear_s", ".2f"), Col("linear_rt", ".2f"), Col("ga_vs_lin_%", "+.2f")],
               out, title="GA from a random start (no seed line) vs the linear algorithm")
    rt.row(track=g["track"], points=g["points"], car=g["car"], pop=g["population"],
           gens=g["generations"], centre_s=g["centre_s"], ga_s=g["ga_s"],
           ga_rt=g["ga_runtime_s"], linear_s=g["linear_s"], linear_rt=g["linear_runtime_s"],
           **{"ga_vs_lin_%": g["ga_over_linear_pct"]})

    print(file=out)
    bad = [r for r in rows if not r["ga_not_worse"]]
    if bad:
        for r in bad:
            print(f"FAIL: seeded GA slower than its seed on {r['track']} / {r['car']}: "
                  f"{r['ga_s']!r} > {r['time_s']!r}", file=out)
    else:
        print(f"PASS: seeded GA never slower than its linear seed "
              f"({len(rows)} run{'s' if len(rows) != 1 else ''})", file=out)
    long_runs = [r for r in rows if r["length_km"] * 1000.0 >= LONG_TRACK_M]
    check = None
    if long_runs:
        worst = max(long_runs, key=lambda r: r["time_runtime_s"])
        ok = worst["time_runtime_s"] <= LIMIT_S
        check = {"min_length_m": LONG_TRACK_M, "limit_s": LIMIT_S, "worst_track": worst["track"],
                 "worst_car": worst["car"], "worst_runtime_s": worst["time_runtime_s"],
                 "pass": ok}
        print(f"{'PASS' if ok else 'FAIL'}: linear time optimizer at native spacing on tracks "
              f">= {LONG_TRACK_M / 1000:g} km: slowest {worst['time_runtime_s']:.1f} s "
              f"({worst['track']}, {worst['length_km']:.2f} km, {worst['points']} points, "
              f"{worst['car']}), target <= {LIMIT_S:g} s for 5 km", file=out, flush=True)
    else:
        print(f"(no track >= {LONG_TRACK_M / 1000:g} km in this run: 60 s check skipped)",
              file=out)
    write_json(args.json, {"benchmark": "optimizers", "machine": machine(),
                           "results": rows, "ga_random": g, "runtime_check": check})
    return 0


if __name__ == "__main__":
    sys.exit(main())
