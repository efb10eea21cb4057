"""A sweep's throughput in one process and on a Dask LocalCluster of worker processes.

    python bench/bench_sweep.py [--tracks Spa,Monza] [--cars formula] [--masses 11]
                                [--workers 2] [--json PATH]

The sweep (racingline.sweep, mintime, point mass, flying lap): every shared track (default all
13, native spacing) x benchmark car (default the 3) x `--masses` masses (default 11: 700 kg
to 1700 kg in 100 kg steps, a range every car takes; 13 x 3 x 11 = 429 optimizations), run
twice on the same machine, one after the other: in this process without Dask (1 worker), then
on a LocalCluster of `--workers` process workers. For each: cells, failures, wall time (the
cluster's start and its workers' imports included: what a user waits for), cells per second
and the cells' own optimization time summed (busy_s). Then the throughput ratio of the
cluster to the single process and Dask's overhead, 1 - ratio / workers (0: a perfect
speed-up; what is left is the start, the scheduling, the transfers and the cores' contention),
and whether the two tables agree (every column but runtime_s: they must). The kernels are
compiled here before the clock starts; the workers load numba's cache. Timings need a quiet
machine: on a loaded one they are meaningless.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import _common as bench

from racingline.circuits import builtin_track
from racingline.optimize import optimize
from racingline.sweep import sweep


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    bench.add_case_options(ap)
    ap.add_argument("--masses", type=int, default=11,
                    help="masses per car: 700 kg up in 100 kg steps (default 11)")
    ap.add_argument("--workers", type=int, default=2,
                    help="the cluster's worker processes (default 2)")
    args = ap.parse_args()
    if args.masses < 1:
        sys.exit(f"--masses: needs at least 1, got {args.masses}")
    if args.workers < 2:
        sys.exit(f"--workers: needs at least 2 (1 is the single process), got {args.workers}")
    bench.require_shared()
    out = sys.stderr if args.json == "-" else sys.stdout
    bench.header(out)
    tracks = [bench.TRACK_DIR / f"{t}.csv" for t in bench.names(args.tracks, bench.all_tracks())]
    cars = [bench.CAR_DIR / f"{c}.toml" for c in bench.names(args.cars, bench.CARS)]
    for path in (*tracks, *cars):
        if not path.is_file():
            sys.exit(f"not found: {path}")
    vary = [f"mass_kg=700:{700 + 100 * (args.masses - 1)}:100"]
    optimize(builtin_track("oval"), bench.car("gt"))  # compile the kernels off the clock
    cells = len(tracks) * len(cars) * args.masses
    table = bench.Table([bench.Col("run", width=10), bench.Col("workers", "d"),
                         bench.Col("cells", "d"), bench.Col("failed", "d"),
                         bench.Col("wall_s", ".1f", 8), bench.Col("cells/s", ".2f", 8),
                         bench.Col("busy_s", ".1f", 8)], out,
                        f"sweep of {len(tracks)} tracks x {len(cars)} cars x {args.masses} "
                        f"masses ({cells} mintime optimizations), {vary[0]}")
    results = {}
    with tempfile.TemporaryDirectory(prefix="bench_sweep-") as tmp:
        for run, workers in (("single", 1), ("cluster", args.workers)):
            res = sweep(tracks, cars, vary, out=Path(tmp) / run, workers=workers,
                        progress=False)
            a = res.attrs
            results[run] = res
            table.row(run=run, workers=a["workers"], cells=a["cells"], failed=a["failed"],
                      wall_s=a["wall_s"], busy_s=float(res["runtime_s"].sum()),
                      **{"cells/s": a["computed"] / a["wall_s"]})
    single, cluster = table.rows
    ratio = cluster["cells/s"] / single["cells/s"]
    same = results["single"].drop(columns="runtime_s").equals(
        results["cluster"].drop(columns="runtime_s"))
    print(f"\n{cluster['workers']} workers / 1: throughput x{ratio:.2f}; Dask's overhead "
          f"1 - ratio / {cluster['workers']} = {1.0 - ratio / cluster['workers']:.1%}; "
          f"tables {'equal' if same else 'DIFFER'} (all columns but runtime_s)", file=out,
          flush=True)
    bench.write_json(args.json, {"vary": vary, "rows": table.rows, "ratio": ratio,
                                 "overhead": 1.0 - ratio / cluster["workers"],
                                 "tables_equal": same})
    if not same:
        sys.exit("the cluster's table differs from the single process's")


if __name__ == "__main__":
    main()
