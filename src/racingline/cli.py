"""The `racingline` command: a thin layer over the Python API.

Every user mistake ends as one line on stderr and exit code 2, with nothing written; an
interrupt (Ctrl-C) ends with exit code 130, also with nothing written.
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import sys
import tempfile
from pathlib import Path

from scipy.spatial import cKDTree

from .circuits import BUILTIN, DEFAULT_TRACK, resolve_track
from .csvfile import read_table
from .errors import InputError
from .laptime import lap_time
from .linefile import load_line, write_line
from .objectives import OBJECTIVES
from .optimize import METHODS, optimize
from .optimize.curvature import QPSolveError
from .vehicle import PRESETS, resolve_vehicle


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, not usage + error
        raise InputError(f"{self.prog}: {message}")


def _track_and_car(p: argparse.ArgumentParser) -> None:
    p.add_argument("track", nargs="?", default=DEFAULT_TRACK,
                   help=f"track CSV or built-in ({', '.join(BUILTIN)}; default {DEFAULT_TRACK})")
    p.add_argument("--car", default="gt",
                   help=f"vehicle TOML or preset ({', '.join(PRESETS)}; default gt)")
    p.add_argument("--spacing-m", type=float, default=None,
                   help="resample the track to this point spacing (default: keep its points)")


def _common(p: argparse.ArgumentParser) -> None:
    _track_and_car(p)
    p.add_argument("--standing-start", action="store_true",
                   help="start at rest at the first point (default: a flying lap)")
    p.add_argument("--open", action="store_true",
                   help="a point-to-point stage (hill climb, rally stage): the polyline is not "
                   "closed; start at rest at the first point, stop the clock at the last")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="racingline", description="The fastest line around a track for a "
                     "given vehicle.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    lt = sub.add_parser("laptime", help="lap time of a line (default: the centre line)")
    _common(lt)
    lt.add_argument("--line", help="line CSV (x_m,y_m columns), evaluated on exactly its points")
    lt.add_argument("--json", action="store_true", help="print a JSON object")
    op = sub.add_parser("optimize", help="optimize a line and write line.csv, summary.json, "
                        "plot.png")
    _common(op)
    op.add_argument("--method", default=None, choices=METHODS,
                    help="default: mintime for --objective time, else linear")
    op.add_argument("--objective", default="time", choices=OBJECTIVES)
    op.add_argument("--init", default=None,
                    help="start line: 'centerline' or a line CSV (default: the method's own)")
    op.add_argument("--seed", type=int, default=0, help="random seed (ga)")
    op.add_argument("--generations", type=int, default=None, help="generations (ga, 100)")
    op.add_argument("--population", type=int, default=None, help="population size (ga, 50)")
    op.add_argument("--step-m", type=float, default=None, help="first step (linear, 1.0)")
    op.add_argument("--min-step-m", type=float, default=None, help="last step (linear, 0.02)")
    op.add_argument("--levels", type=int, default=None,
                    help="simplifications of the resolution scheme (linear, mintime; default "
                    "auto)")
    op.add_argument("--iterations", type=int, default=None,
                    help="QPs of mincurv/shortest (default 1) or steps of spring (500)")
    op.add_argument("--pin", action="append", default=[], metavar="S_M:OFFSET_M",
                    help="the line must pass at OFFSET_M (m, left positive) from the centre line "
                    "at distance S_M along it (repeatable)")
    op.add_argument("--pins", metavar="FILE.csv", help="pins from a CSV with columns s_m,offset_m")
    op.add_argument("--out", default="out", help="output folder (default ./out)")
    op.add_argument("--no-progress", action="store_true", help="no progress bar")
    dr = sub.add_parser("drive", help="drive a simulated car along a line and write "
                        "telemetry.csv, laps.json, drive.png (and drive.gif)")
    _track_and_car(dr)
    dr.add_argument("--line", help="line CSV (x_m,y_m) to follow (default: optimize one with "
                    "mintime first, with --margin-m to spare)")
    dr.add_argument("--margin-m", type=float, default=None,
                    help="room left on each side of the line it optimizes (default 0.6)")
    dr.add_argument("--laps", type=int, default=3, help="laps to drive (default 3)")
    dr.add_argument("--driver", default="tracking", choices=("tracking", "thesis"),
                    help="tracking (default) or the thesis's driver")
    dr.add_argument("--no-aids", action="store_true", help="switch the car's ABS and traction "
                    "control off")
    dr.add_argument("--video", action="store_true", help="also write drive.gif, an animation")
    dr.add_argument("--out", default="out", help="output folder (default ./out)")
    dr.add_argument("--no-progress", action="store_true", help="no progress bar")
    return parser


def _pins(args: argparse.Namespace) -> list[tuple[float, float]]:
    pins = []
    for text in args.pin:
        parts = text.split(":")
        try:
            if len(parts) != 2:
                raise ValueError
            st, off = float(parts[0]), float(parts[1])
        except ValueError:
            raise InputError(f"--pin {text}: expected S_M:OFFSET_M, e.g. 350:-2.5") from None
        if not (math.isfinite(st) and math.isfinite(off)):
            raise InputError(f"--pin {text}: not finite")
        pins.append((st, off))
    if args.pins:
        cols = read_table(args.pins, required=("s_m", "offset_m"),
                          headerless={2: ("s_m", "offset_m")}, what="pins file")
        pins += list(zip(cols["s_m"].tolist(), cols["offset_m"].tolist(), strict=True))
    return pins


def _mode(args: argparse.Namespace) -> str:
    if args.open and args.standing_start:
        raise InputError("--open already starts at rest: drop --standing-start")
    return "open" if args.open else "standing" if args.standing_start else "flying"


def _laptime(args: argparse.Namespace) -> None:
    vehicle = resolve_vehicle(args.car)
    track = resolve_track(args.track, spacing_m=args.spacing_m, closed=not args.open)
    mode = _mode(args)
    if args.line:
        points = load_line(args.line, closed=not args.open)
        mu_scale = None
        if track.mu_scale is not None:  # each point takes the grip of its nearest vertex
            mu_scale = track.mu_scale[cKDTree(track.xy).query(points)[1]]
        what = Path(args.line).name
    else:
        track.bounds(vehicle.width_m)  # the car must fit on the track
        points = track.xy
        mu_scale = track.mu_scale
        what = "centre line"
    lap = lap_time(points, vehicle, mode=mode, mu_scale=mu_scale)
    if args.json:
        print(json.dumps({"track": track.name, "vehicle": vehicle.name, "line": what,
                          "mode": lap.mode, "lap_time_s": lap.time_s, "length_m": lap.length_m,
                          "v_max_mps": lap.v_max_mps, "v_min_mps": lap.v_min_mps,
                          "points": int(len(points))}, indent=2))
    else:
        kind = "open stage" if lap.mode == "open" else f"{lap.mode} lap"
        print(f"{track.name} / {vehicle.name} / {what}: {lap.time_s:.3f} s ({kind}), "
              f"{lap.length_m:.0f} m, {lap.v_min_mps * 3.6:.0f}-{lap.v_max_mps * 3.6:.0f} km/h")


def _optimize(args: argparse.Namespace) -> None:
    from .report.plot import plot_line

    vehicle = resolve_vehicle(args.car)
    track = resolve_track(args.track, spacing_m=args.spacing_m, closed=not args.open)
    if args.method is None:
        args.method = "mintime" if args.objective == "time" else "linear"
    init = args.init
    if init is not None and init not in ("centerline", "centreline"):
        init = load_line(init, closed=not args.open)
    options = {}
    if args.iterations is not None:
        if args.method not in ("mincurv", "shortest", "spring"):
            raise InputError("--iterations is an option of --method mincurv, shortest, spring")
        if args.iterations <= 0:
            raise InputError(f"--iterations must be positive, got {args.iterations}")
        options["iterations"] = args.iterations
    if args.method == "ga":
        for key in ("generations", "population"):
            if getattr(args, key) is not None:
                options[key] = getattr(args, key)
        if any(getattr(args, k) is not None for k in ("step_m", "min_step_m", "levels")):
            raise InputError("--step-m, --min-step-m and --levels are options of "
                             "--method linear")
    elif args.method == "linear":
        for key in ("step_m", "min_step_m", "levels"):
            if getattr(args, key) is not None:
                options[key] = getattr(args, key)
    elif args.method == "mintime" and args.levels is not None:
        options["levels"] = args.levels
    if args.method != "ga" and (args.generations is not None or args.population is not None):
        raise InputError("--generations and --population are options of --method ga")
    if args.method != "linear" and any(getattr(args, k) is not None
                                       for k in ("step_m", "min_step_m")):
        raise InputError("--step-m and --min-step-m are options of --method linear")
    if args.method not in ("linear", "mintime") and args.levels is not None:
        raise InputError("--levels is an option of --method linear and mintime")
    for key, value in options.items():
        if value <= 0 and not (key == "levels" and value == 0):
            raise InputError(f"--{key.replace('_', '-')} must be positive, got {value}")
    pins = _pins(args)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise InputError(f"{out}: exists and is not a folder")
    mode = _mode(args)
    result = optimize(track, vehicle, method=args.method, objective=args.objective, init=init,
                      mode=mode, seed=args.seed, progress=not args.no_progress, pins=pins,
                      **options)
    track = result.track  # with the pinned vertices in place
    # write everything into a temporary folder first: no half-written output
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=out.parent, prefix=".racingline-") as tmp:
        tmpdir = Path(tmp)
        write_line(tmpdir / "line.csv", result.points, result.offsets, result.lap)
        summary = result.summary()
        centre = lap_time(track.points(track.centerline_offsets(vehicle.width_m)), vehicle,
                          mode=mode, mu_scale=track.mu_scale)
        summary["centerline_lap_time_s"] = centre.time_s
        summary["init"] = args.init or "default"
        summary["seed"] = args.seed
        (tmpdir / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
        plot_line(tmpdir / "plot.png", track, result.points, result.lap,
                  f"{track.name} / {vehicle.name}: {args.method}, {args.objective}")
        out.mkdir(exist_ok=True)
        for name in ("line.csv", "summary.json", "plot.png"):
            shutil.move(tmpdir / name, out / name)
    what = f"{args.method} ({args.objective})" if args.method in ("linear", "ga") else args.method
    print(f"{track.name} / {vehicle.name}: {what} lap "
          f"{result.time_s:.3f} s (centre line {centre.time_s:.3f} s), "
          f"{result.lap.length_m:.0f} m, in {result.runtime_s:.1f} s -> {out}/")


def _drive(args: argparse.Namespace) -> None:
    from tqdm import tqdm

    from .report.drive import plot_drive, write_laps, write_telemetry, write_video
    from .sim import LINE_MARGIN_M, drive

    vehicle = resolve_vehicle(args.car)
    track = resolve_track(args.track, spacing_m=args.spacing_m, closed=True)
    if args.laps < 1:
        raise InputError(f"--laps must be at least 1, got {args.laps}")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise InputError(f"{out}: exists and is not a folder")
    if args.line is not None:
        if args.margin_m is not None:
            raise InputError("--margin-m applies to the line drive optimizes, not to --line")
        points = load_line(args.line, closed=True)
        source = args.line
    else:
        margin = LINE_MARGIN_M if args.margin_m is None else args.margin_m
        if not (math.isfinite(margin) and margin >= 0.0):
            raise InputError(f"--margin-m must be a number >= 0, got {margin}")
        points = optimize(track, vehicle.replace(width_m=vehicle.width_m + 2.0 * margin),
                          progress=not args.no_progress).points
        source = f"mintime, {margin:g} m margin"
    bar = None if args.no_progress else tqdm(total=args.laps, unit="lap", leave=False,
                                             desc="drive")

    def progress(info: dict) -> None:
        if bar is not None:
            bar.n = min(info["lap"], args.laps)
            bar.set_postfix_str(f"t {info['t_s']:.0f} s")
            bar.refresh()

    try:
        result = drive(track, vehicle, points, laps=args.laps, driver=args.driver,
                       aids=not args.no_aids, callback=progress)
    finally:
        if bar is not None:
            bar.close()
    out.parent.mkdir(parents=True, exist_ok=True)
    names = ["telemetry.csv", "laps.json", "drive.png"] + (["drive.gif"] if args.video else [])
    with tempfile.TemporaryDirectory(dir=out.parent, prefix=".racingline-") as tmp:
        tmpdir = Path(tmp)
        write_telemetry(tmpdir / "telemetry.csv", result)
        write_laps(tmpdir / "laps.json", result, {"track": track.name, "car": vehicle.name,
                                                  "line": source, "aids": not args.no_aids})
        title = f"{track.name} / {vehicle.name}"
        plot_drive(tmpdir / "drive.png", track, result, title)
        if args.video:
            write_video(tmpdir / "drive.gif", track, result)
        out.mkdir(exist_ok=True)
        for name in names:
            shutil.move(tmpdir / name, out / name)
    laps = ", ".join(f"{t:.3f}" for t in result.lap_times_s) or "none"
    state = "completed" if result.completed else f"NOT completed ({result.status})"
    print(f"{track.name} / {vehicle.name}: {args.driver} driver, laps {laps} s (predicted "
          f"{result.predicted_lap_s:.3f} s), {state}, max off track "
          f"{result.max_off_track_m:.2f} m, {result.real_time_factor:.0f}x real time -> {out}/")


def main(argv: list[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
        {"laptime": _laptime, "optimize": _optimize, "drive": _drive}[args.command](args)
    except InputError as err:
        print(f"racingline: error: {err}", file=sys.stderr)
        return 2
    except QPSolveError as err:
        print(f"racingline: error: the QP solver failed: {err}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("racingline: interrupted; nothing written", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
