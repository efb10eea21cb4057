"""3-D tracks: the AV21's minimum lap time on the road as it is against the flat assumption.

    python bench/bench_3d.py [--spacing-m 5] [--models point-mass,car] [--repeats 3]
                             [--json PATH]

For Las Vegas Motor Speedway (a 2-D centre line with 6-20 degrees of banking) and Mount
Panorama (3-D boundaries, 175 m of height), both from TUM's online_3D_racing_line_planning
in `../shared/tracks/tum-3d`, resampled to `--spacing-m`, and the `av21` preset, under each
lap-time model:

- `3d_s`, `3d_rt`: mintime on the 3-D road (`road.road_of`: banking, slope, vertical
  curvature) and its best wall time of `--repeats`;
- `flat_s`: mintime on the same track with its heights and banking dropped (the flat
  assumption: what racingline gave before issue 18);
- `flat_on_3d_s`: that flat line driven on the 3-D road (what the flat plan is really worth);
- `bank_s`, `hills_s`: the 3-D line on the road with only its banking, or only its heights
  (slope and vertical curvature), to show which of them sets the lap;
- `3d/flat`: 3d_s / flat_s - 1;
- `3d/nlp`: mintime's lap against the IPOPT reference on the same 3-D model (`method="nlp"`
  from mintime's line, both timed by the passes; the issue-18 target: within 0.1 %), under
  both models (the car model's NLP takes about a minute on Mount Panorama);
- under the car model, `limit/3d`: the simulated car's own limit on mintime's 3-D line
  (`sim.limit.limit_lap_time_s`, its force laws with the road's terms, no driver) against the
  line's estimate (the issue-18 target: within 0.5 %);
- under the car model, the simulator (`sim.drive`, the tracking driver, 8 learned laps on
  the 3-D road, its default line: mintime's with a margin): `pred_s` its line's estimate,
  `drive_s` the best lap, `drive/pred` their ratio - 1 (the issue-18 target: within 1.5 %),
  `off_m` how far the car's footprint left the track (0: clean).

The issue-18 target for mintime: at most 1 s on each track. TUM's own global line for the
AV21 is re-timed by `bench/bench_tum_line.py`.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time

import _common as bench

from racingline import Vehicle
from racingline.laptime import lap_time
from racingline.optimize import optimize
from racingline.road import road_of
from racingline.sim import drive
from racingline.sim.limit import limit_lap_time_s
from racingline.track import Track, load_bounds, load_track

TARGET_S = 1.0
TUM3D = bench.SHARED / "tracks" / "tum-3d"
TRACKS = {"LVMS": ("LVMS_2d_centerline_banking.csv", load_track),
          "MountPanorama": ("mount_panorama_bounds_3d.csv", load_bounds)}


def best_run(track: Track, vehicle: Vehicle, model: str, repeats: int):
    """(mintime's result, its best wall time) over `repeats` runs (deterministic)."""
    best, wall = None, float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = optimize(track, vehicle, model=model)
        wall = min(wall, time.perf_counter() - t0)
        if best is not None and res.time_s != best.time_s:
            sys.exit(f"{track.name}: mintime is not deterministic")
        best = res
    return best, wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spacing-m", type=float, default=5.0,
                    help="resample each track to this spacing (default 5 m)")
    ap.add_argument("--models", help="comma-separated lap-time models (default both)")
    ap.add_argument("--repeats", type=int, default=3, help="runs per case (default 3)")
    ap.add_argument("--json", help="also write the results as JSON to this path ('-': stdout)")
    args = ap.parse_args()
    if not TUM3D.is_dir():
        sys.exit(f"3-D tracks not found at {TUM3D}")
    out = sys.stderr if args.json == "-" else sys.stdout
    bench.header(out)
    car = Vehicle.preset("av21")
    for model in ("point-mass", "car"):  # compile the kernels off the clock
        name, loader = TRACKS["LVMS"]
        optimize(loader(TUM3D / name).resample(20.0), car, model=model)
    cols = [bench.Col("track", width=13), bench.Col("model", width=10),
            bench.Col("n", "d", 5), bench.Col("3d_s", ".3f", 8), bench.Col("3d_rt", ".2f"),
            bench.Col("flat_s", ".3f", 8), bench.Col("flat_on_3d_s", ".3f", 8),
            bench.Col("bank_s", ".3f", 8), bench.Col("hills_s", ".3f", 8),
            bench.Col("3d/flat", "+.2%", 8), bench.Col("3d/nlp", "+.3%", 8),
            bench.Col("limit/3d", "+.2%", 8),
            bench.Col("pred_s", ".3f", 8),
            bench.Col("drive_s", ".3f", 8), bench.Col("drive/pred", "+.2%", 8),
            bench.Col("off_m", ".2f")]
    table = bench.Table(cols, out, f"AV21, mintime at {args.spacing_m:g} m: the 3-D road "
                        "against the flat assumption (lap times s, wall time rt s)")
    for tname, (fname, loader) in TRACKS.items():
        track = loader(TUM3D / fname).resample(args.spacing_m)
        flat = track.flattened()
        road = road_of(track)
        bank_only = road_of(dataclasses.replace(track, z_m=None))
        hills = road_of(dataclasses.replace(track, banking_rad=None)) if track.z_m is not None \
            else None
        for model in bench.names(args.models, ("point-mass", "car")):
            res, rt = best_run(track, car, model, args.repeats)
            fl, _ = best_run(flat, car, model, 1)

            def on(pts, rd, model=model):
                return lap_time(pts, car, model=model, road=rd).time_s

            ref = optimize(track, car, method="nlp", init=res.offsets, model=model)
            sim = {"3d/nlp": res.time_s / ref.time_s - 1.0}
            if model == "car":
                run = drive(track, car, laps=8)
                best = min(run.lap_times_s) if run.lap_times_s else float("nan")
                limit = limit_lap_time_s(res.points, car, road=road)
                sim |= {"limit/3d": limit / res.time_s - 1.0,
                       "pred_s": run.predicted_lap_s, "drive_s": best,
                       "drive/pred": best / run.predicted_lap_s - 1.0,
                       "off_m": run.max_off_track_m}
            table.row(track=tname, model=model, n=track.n, **sim, **{
                "3d_s": res.time_s, "3d_rt": rt, "flat_s": fl.time_s,
                "flat_on_3d_s": on(fl.points, road), "bank_s": on(res.points, bank_only),
                "hills_s": on(res.points, hills), "3d/flat": res.time_s / fl.time_s - 1.0})
    rows = table.rows
    worst = max(rows, key=lambda r: r["3d_rt"])
    print(f"\nmintime on the 3-D road: slowest run {worst['3d_rt']:.2f} s ({worst['track']} / "
          f"{worst['model']}; target <= {TARGET_S:g} s)", file=out, flush=True)
    bench.write_json(args.json, {"target_s": TARGET_S, "spacing_m": args.spacing_m,
                                 "rows": rows})


if __name__ == "__main__":
    main()
