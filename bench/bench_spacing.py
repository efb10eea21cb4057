"""mintime at each shared track's native spacing (~5 m) against the same track resampled finer.

    python bench/bench_spacing.py [--tracks Spa,Monza] [--cars formula] [--spacings 3,2]
                                  [--json PATH]

For every track (default: all 13 shared ones) and benchmark car, `optimize` (mintime, flying
lap) on the track as loaded and on `track.resample(spacing)` for each spacing (default 3 m and
2 m): lap time, its ratio to the native lap time, and wall time. A finer resampling describes
the same road, so its line may differ from the native one by the spacing effect only (about
0.1 %); a ratio well above 1.001 means the optimizer failed on the finer problem (issue 16:
Spa / formula at 2 m gave 103.895 s against 101.606 s, a zigzag at La Source).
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

#: a resampled lap time more than this above the native one counts as a failure
TOLERANCE = 1.001


def label(spacing: float) -> str:
    """Column prefix of a spacing: 'r2m', 'r2.5m'."""
    return f"r{spacing:g}m"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tracks", help="comma-separated shared tracks (default: all 13)")
    ap.add_argument("--cars", help=f"comma-separated cars (default {','.join(CARS)})")
    ap.add_argument("--spacings", default="3,2",
                    help="comma-separated resampling spacings in m (default 3,2)")
    ap.add_argument("--json", help="also write the results as JSON to this path ('-': stdout)")
    args = ap.parse_args()
    try:
        spacings = [float(s) for s in names(args.spacings, ())]
    except ValueError:
        sys.exit(f"--spacings: not a list of numbers: {args.spacings!r}")
    if not spacings or any(not s > 0 for s in spacings):
        sys.exit(f"--spacings: needs positive spacings in m, got {args.spacings!r}")
    require_shared()
    out = sys.stderr if args.json == "-" else sys.stdout
    header(out)
    optimize(builtin_track("oval"), car("gt"))  # compile the kernels off the clock
    cols = [Col("track", width=11), Col("car", width=7), Col("n", "d", 5),
            Col("native_s", ".3f", 9), Col("native_rt", ".2f")]
    for sp in spacings:
        tag = label(sp)
        cols += [Col(f"{tag}_n", "d", 5), Col(f"{tag}_s", ".3f", 9), Col(f"{tag}_ratio", ".5f"),
                 Col(f"{tag}_rt", ".2f")]
    table = Table(cols, out, "mintime lap time (s), wall time (rt, s) and vertices (n) at the "
                  "native spacing and resampled; ratio = resampled / native lap time")
    tnames = names(args.tracks, all_tracks())
    for tname in tnames:
        native = track(tname)
        resampled = [native.resample(sp) for sp in spacings]
        for cname in names(args.cars, CARS):
            vehicle = car(cname)
            base = optimize(native, vehicle)
            row = {"track": tname, "car": cname, "n": native.n, "native_s": base.time_s,
                   "native_rt": base.runtime_s}
            for sp, tr in zip(spacings, resampled, strict=True):
                res = optimize(tr, vehicle)
                tag = label(sp)
                row.update({f"{tag}_n": tr.n, f"{tag}_s": res.time_s,
                            f"{tag}_ratio": res.time_s / base.time_s,
                            f"{tag}_rt": res.runtime_s})
            table.row(**row)
    rows = table.rows
    print(f"\nslowest native run {max(r['native_rt'] for r in rows):.2f} s", file=out)
    for sp in spacings:
        tag = label(sp)
        worst = max(rows, key=lambda r: r[f"{tag}_ratio"])
        bad = sum(r[f"{tag}_ratio"] > TOLERANCE for r in rows)
        print(f"{sp:g} m: worst ratio {worst[f'{tag}_ratio']:.5f} ({worst['track']} / "
              f"{worst['car']}), {bad} of {len(rows)} above {TOLERANCE}, slowest run "
              f"{max(r[f'{tag}_rt'] for r in rows):.2f} s", file=out, flush=True)
    write_json(args.json, {"spacings_m": spacings, "tolerance": TOLERANCE, "rows": rows})


if __name__ == "__main__":
    main()
