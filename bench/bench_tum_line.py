"""mintime against TUM's own global racing line for the AV21, both timed by racingline's model.

    python bench/bench_tum_line.py --line LVMS=PATH [--line MountPanorama=PATH]
                                   [--spacing-m 5] [--json PATH]

TUM's online_3D_racing_line_planning (Rowold et al. 2023) ships the tracks and the AV21's
parameters but no racing line, so its global line is made with its own pipeline (outside this
project: its code is not ours to copy), then read here as a CSV with `x_m,y_m` columns (its
points on the ground plane). What was run (2026-12-24, TUM's commit 4f60c23, CasADi 3.7,
numpy 2; two float() casts and np.vstack for np.row_stack to run on those):

1. `gg_diagram_generation/gen_gg_diagrams.py` on a coarser grid than its default (V 10-90
   m/s in 9 steps, g-tilde 0.5-3.5 g in 7, 41 polar angles: 20 x 20 x 250 NLPs would take
   hours on two cores), then `gen_diamond_representation.py`;
2. `track_processing/gen_3d_track_data.py` and `smooth_3d_track.py` for each track, the
   smoothing at 5 m (the spacing here);
3. `global_racing_line/gen_global_racing_line.py`, gg_mode "diamond" (its default), with
   `safety_distance` (m beyond the car's half width from each edge) 0 on LVMS; on Mount
   Panorama IPOPT diverged with 0 (objective 1.5e27 after 2100 iterations) and converged
   with its default 0.5 (955 iterations, 207 s), so that line keeps 0.5 m more from each
   edge: `--safety-m MountPanorama=0.5` times mintime's line with the same margin too;
4. its points: `Track3D(path=smoothed).sn2cartesian(s_opt, n_opt)`, columns 0 and 1 as
   `x_m,y_m` (an optional `laptime` column, TUM's own lap time, is printed as `tum_own_s`).

Each line is taken onto racingline's track at `--spacing-m` (the offset where it crosses each
vertex's normal, `track.offsets_from_line`), clipped to racingline's bounds for the AV21
(TUM's smoothed track is a little wider in places: `excess_m` is how far its line went past
them) and timed on the same 3-D road as mintime's line (`road.road_of`), under both models.
The issue-18 target: mintime faster than TUM's line under racingline's model.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import _common as bench
import numpy as np

from racingline import Vehicle
from racingline.csvfile import read_table
from racingline.errors import InputError
from racingline.laptime import lap_time
from racingline.optimize import optimize
from racingline.road import road_of
from racingline.track import load_bounds, load_track, offsets_from_line

TUM3D = bench.SHARED / "tracks" / "tum-3d"
TRACKS = {"LVMS": ("LVMS_2d_centerline_banking.csv", load_track),
          "MountPanorama": ("mount_panorama_bounds_3d.csv", load_bounds)}


def main() -> None:
    try:
        run()
    except InputError as err:
        sys.exit(f"error: {err}")


def run() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--line", action="append", default=[], metavar="TRACK=PATH",
                    help=f"TUM's line for a track ({', '.join(TRACKS)}): a CSV with x_m,y_m")
    ap.add_argument("--safety-m", action="append", default=[], metavar="TRACK=M",
                    help="the safety_distance TUM's line was made with (m each side beyond "
                    "the car's half width; default 0): mintime's line with the same margin is "
                    "timed too (`safe_s`)")
    ap.add_argument("--spacing-m", type=float, default=5.0,
                    help="resample each track to this spacing (default 5 m)")
    ap.add_argument("--json", help="also write the results as JSON to this path ('-': stdout)")
    args = ap.parse_args()
    lines = {}
    for item in args.line:
        name, _, path = item.partition("=")
        if name not in TRACKS or not path:
            ap.error(f"--line: expected TRACK=PATH with TRACK one of {', '.join(TRACKS)}, "
                     f"got '{item}'")
        lines[name] = Path(path)
    safety = {}
    for item in args.safety_m:
        name, _, value = item.partition("=")
        try:
            safety[name] = float(value)
        except ValueError:
            safety[name] = float("nan")
        if name not in TRACKS or not safety[name] >= 0.0:
            ap.error(f"--safety-m: expected TRACK=M with M >= 0, got '{item}'")
    if not lines:
        ap.error("--line: give at least one TUM line (see the docstring for how it is made)")
    out = sys.stderr if args.json == "-" else sys.stdout
    bench.header(out)
    car = Vehicle.preset("av21")
    cols = [bench.Col("track", width=13), bench.Col("model", width=10), bench.Col("n", "d", 5),
            bench.Col("safety_m", ".1f", 8), bench.Col("mintime_s", ".3f"),
            bench.Col("safe_s", ".3f"), bench.Col("tum_s", ".3f"),
            bench.Col("mintime/tum", "+.3%", 11), bench.Col("safe/tum", "+.3%", 9),
            bench.Col("excess_m", ".2f", 8),
            bench.Col("tum_own_s", ".3f")]
    table = bench.Table(cols, out, f"AV21 at {args.spacing_m:g} m, on the 3-D road: mintime's "
                        "line against TUM's global line (lap times s, racingline's model)")
    for name, path in lines.items():
        fname, loader = TRACKS[name]
        track = loader(TUM3D / fname).resample(args.spacing_m)
        cols_in = read_table(path, required=("x_m", "y_m"), optional=("laptime",),
                             what="TUM line")
        own = cols_in.get("laptime")
        offsets = offsets_from_line(track, np.column_stack([cols_in["x_m"], cols_in["y_m"]]),
                                    f"TUM line {path}")
        lo, hi = track.bounds(car.width_m)
        excess = float(max((lo - offsets).max(), (offsets - hi).max(), 0.0))
        points = track.points(np.clip(offsets, lo, hi))
        road = road_of(track)
        for model in ("point-mass", "car"):
            res = optimize(track, car, model=model)
            margin = safety.get(name, 0.0)
            safe = optimize(track, car.widened(margin), model=model) if margin > 0 else res
            safe_s = lap_time(safe.points, car, model=model, road=road).time_s
            tum = lap_time(points, car, model=model, road=road).time_s
            table.row(track=name, model=model, n=track.n, safety_m=margin,
                      mintime_s=res.time_s, safe_s=safe_s, tum_s=tum,
                      **{"mintime/tum": res.time_s / tum - 1.0, "safe/tum": safe_s / tum - 1.0},
                      excess_m=excess,
                      tum_own_s=None if own is None else float(own[0]))
    bench.write_json(args.json, {"rows": table.rows})


if __name__ == "__main__":
    main()
