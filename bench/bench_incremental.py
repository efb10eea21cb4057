"""The linear algorithm's incremental lap-time evaluation against full re-evaluation.

Runs `optimize(method="linear", objective="time")` twice per case, with `incremental=True`
(the default: each trial move reruns the passes only where the profile changes) and with
`incremental=False` (both full passes for every trial), and prints both runtimes, their ratio
and whether the two lines are identical (they must be: the same decisions, bit for bit).

    python bench/bench_incremental.py [--tracks Budapest,Monza,Spa] [--cars gt]
                                      [--modes flying,standing]

Full re-evaluation is slow (about two minutes per run on Spa), so the defaults take about eight
minutes: the gt car on three tracks, flying and standing.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
from _common import CARS, Col, Table, car, header, names, require_shared, track, write_json

from racingline.circuits import builtin_track
from racingline.optimize import optimize


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tracks", help="comma-separated shared tracks (default Budapest,Monza,Spa)")
    ap.add_argument("--cars", help=f"comma-separated cars of {','.join(CARS)} (default gt)")
    ap.add_argument("--modes", help="comma-separated lap modes (default flying,standing)")
    ap.add_argument("--json", help="also write the results as JSON to this path ('-': stdout)")
    args = ap.parse_args()
    require_shared()
    out = sys.stderr if args.json == "-" else sys.stdout
    header(out)
    warm = builtin_track("oval")  # compile every kernel off the clock
    for mode in ("flying", "standing"):
        for inc in (True, False):
            optimize(warm, car("gt"), method="linear", mode=mode, incremental=inc,
                     min_step_m=0.1)
    table = Table([Col("track", width=11), Col("points", "d"), Col("car", width=7),
                   Col("mode", width=8),
                   Col("lap_time_s", ".3f", 10), Col("incremental_s", ".2f"),
                   Col("full_s", ".2f"), Col("speedup", ".1f"), Col("same_line")], out,
                  "linear algorithm, time objective, native spacing: incremental vs full "
                  "evaluation of each trial")
    for tname in names(args.tracks, ("Budapest", "Monza", "Spa")):
        tr = track(tname)
        for cname in names(args.cars, ("gt",)):
            vehicle = car(cname)
            for mode in names(args.modes, ("flying", "standing")):
                fast = optimize(tr, vehicle, method="linear", mode=mode, incremental=True)
                full = optimize(tr, vehicle, method="linear", mode=mode, incremental=False)
                table.row(track=tname, points=tr.n, car=cname, mode=mode,
                          lap_time_s=fast.time_s, incremental_s=fast.runtime_s,
                          full_s=full.runtime_s, speedup=full.runtime_s / fast.runtime_s,
                          same_line="yes" if np.array_equal(fast.offsets, full.offsets)
                          and fast.time_s == full.time_s else "NO")
    ratios = [r["speedup"] for r in table.rows]
    same = all(r["same_line"] == "yes" for r in table.rows)
    print(f"\n{'PASS' if same else 'FAIL'}: identical lines in {len(table.rows)} runs; "
          f"speed-up {min(ratios):.1f}x to {max(ratios):.1f}x (median "
          f"{float(np.median(ratios)):.1f}x)", file=out, flush=True)
    write_json(args.json, {"rows": table.rows})


if __name__ == "__main__":
    main()
