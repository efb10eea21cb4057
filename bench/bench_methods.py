"""Every line optimizer side by side: lap time, wall time, gap to the best, per track and car.

    python bench/bench_methods.py [--tracks Spa,Monza] [--cars gt] [--all] [--nlp]
                                  [--model point-mass|car] [--json PATH]

Methods: mintime, linear, mincurv (1 and 3 iterations), spring, shortest, the GA seeded with the
linear line, and with --nlp the IPOPT reference (slow: seconds to minutes per run) with its
status, mintime's gap to it and the speed-up of mintime over it. The NLP starts from mintime's
line (its best chance to converge: from the centre line IPOPT often stops at its iteration
limit); its wall time does not include mintime's. Every lap time is the estimate of the line
the method returned (flying lap, native spacing, the three benchmark cars); `tum2m_s` is TUM's
iterative minimum-curvature line under this model where known (2 m car, 2 m spacing: spacing
alone moves a lap time by about 0.1 %). `python bench/bench_methods.py --all --nlp` is the
issue's full table (about 12 minutes here; 6 as two halves side by side). `--model car` runs
every method, and the NLP's constraints, under the car's own model (its g-g-V envelope) and
times every line with it; `tum2m_s` is then left out (a point-mass figure).
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import NamedTuple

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
from bench_optimizers import TUM_2M

from racingline.circuits import builtin_track
from racingline.laptime import MODELS
from racingline.optimize import LineProblem, nlp, optimize

RUNS = (("mintime", "mintime", {}), ("linear", "linear", {}), ("mincurv", "mincurv", {}),
        ("mincurv3", "mincurv", {"iterations": 3}), ("spring", "spring", {}),
        ("shortest", "shortest", {}))


class NlpRun(NamedTuple):
    time_s: float  # the estimate of the NLP's line
    runtime_s: float


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tracks", help="comma-separated shared tracks (default Budapest,Monza,Spa)")
    ap.add_argument("--all", action="store_true", help="all 13 shared tracks")
    ap.add_argument("--cars", help=f"comma-separated cars (default {','.join(CARS)})")
    ap.add_argument("--nlp", action="store_true", help="also the IPOPT reference (slow)")
    ap.add_argument("--model", choices=MODELS, default="point-mass",
                    help="the lap-time model every method optimises and is timed with "
                    "(default point-mass)")
    ap.add_argument("--json", help="also write the results as JSON to this path ('-': stdout)")
    args = ap.parse_args()
    model = args.model
    require_shared()
    out = sys.stderr if args.json == "-" else sys.stdout
    header(out)
    warm = builtin_track("oval")
    for _, method, opts in RUNS:  # compile every kernel off the clock
        optimize(warm, car("gt"), method=method, model=model, **opts)
    labels = [label for label, _, _ in RUNS] + ["ga_seeded"] + (["nlp"] if args.nlp else [])
    cols = [Col("track", width=11), Col("car", width=7)]
    for label in labels:
        cols += [Col(f"{label}_s", ".3f"), Col(f"{label}_rt", ".2f")]
    cols += [Col("best", width=9), Col("mintime_gap_%", ".3f")]
    if args.nlp:
        cols += [Col("nlp_status", width=15), Col("gap_to_nlp_%", ".3f"),
                 Col("nlp/mintime_rt", ".1f")]
    cols += [Col("tum2m_s", ".2f")]
    table = Table(cols, out, f"lap time (s, model {model}) and wall time (rt, s) of each method; "
                  "gap of mintime to the best line")
    tnames = all_tracks() if args.all else names(args.tracks, ("Budapest", "Monza", "Spa"))
    for tname in tnames:
        tr = track(tname)
        for cname in names(args.cars, CARS):
            vehicle = car(cname)
            row: dict = {"track": tname, "car": cname}
            results = {}
            for label, method, opts in RUNS:
                results[label] = optimize(tr, vehicle, method=method, model=model, **opts)
            results["ga_seeded"] = optimize(tr, vehicle, method="ga",
                                            init=results["linear"].offsets, population=30,
                                            generations=30, seed=0, model=model)
            status = None
            if args.nlp:
                t0 = time.perf_counter()
                ref = nlp.run_isolated(LineProblem(tr, vehicle, model=model),
                                       results["mintime"].offsets)
                status = ref.message  # IPOPT's return status
                # value: the estimate (the passes) of the NLP's line, not IPOPT's objective
                results["nlp"] = NlpRun(ref.value, time.perf_counter() - t0)
            for label, res in results.items():
                row[f"{label}_s"] = res.time_s
                row[f"{label}_rt"] = res.runtime_s
            best = min(results, key=lambda k: results[k].time_s)
            row["best"] = best
            row["mintime_gap_%"] = 100 * (results["mintime"].time_s / results[best].time_s - 1)
            if args.nlp:
                row["nlp_status"] = status
                row["gap_to_nlp_%"] = 100 * (results["mintime"].time_s / results["nlp"].time_s
                                             - 1)
                row["nlp/mintime_rt"] = results["nlp"].runtime_s / results["mintime"].runtime_s
            row["tum2m_s"] = TUM_2M.get(tname, {}).get(cname) if model == "point-mass" else None
            table.row(**row)
    rows = table.rows
    wins = sum(r["best"] == "mintime" for r in rows)
    print(f"\nmintime gives the lowest lap time in {wins} of {len(rows)} cases (the others: "
          f"worst gap {max(r['mintime_gap_%'] for r in rows):.3f} %); slowest mintime run "
          f"{max(r['mintime_rt'] for r in rows):.2f} s (target <= 1 s)", file=out, flush=True)
    tum = [r for r in rows if r["tum2m_s"] is not None]
    if tum:
        faster = sum(r["mintime_s"] < r["tum2m_s"] for r in tum)
        print(f"mintime faster than TUM's iterative minimum-curvature line in {faster} of "
              f"{len(tum)} cases", file=out, flush=True)
    if args.nlp:
        ok = sum(r["nlp_status"] == "Solve_Succeeded" for r in rows)
        close = sum(r["gap_to_nlp_%"] <= 0.1 for r in rows)
        ratios = sorted(r["nlp/mintime_rt"] for r in rows)
        worst = max(r["gap_to_nlp_%"] for r in rows)
        print(f"nlp: Solve_Succeeded in {ok} of {len(rows)}; mintime within 0.1 % of it (or "
              f"better) in {close} of {len(rows)} (worst {worst:+.3f} %); "
              f"speed-up of mintime over nlp {ratios[0]:.0f}x to {ratios[-1]:.0f}x "
              f"(median {ratios[len(ratios) // 2]:.0f}x)", file=out, flush=True)
    write_json(args.json, {"model": model, "rows": table.rows})


if __name__ == "__main__":
    main()
