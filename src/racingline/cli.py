"""The `racingline` command: a thin layer over the Python API (parse, call, print).

Every user mistake ends as one line on stderr and exit code 2, with nothing written; an
interrupt (Ctrl-C) at any moment, the first seconds of imports and numba's compilation
included, ends with exit code 130, also with nothing written. So this module imports only the
standard library at its top: each command imports the API it calls inside `main`, where the
interrupt is caught. A run's files are staged and moved into place together (runfolder).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from .errors import InputError


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, not usage + error
        raise InputError(f"{self.prog}: {message}")


def _track_and_car(p: argparse.ArgumentParser) -> None:
    from .circuits import DEFAULT_TRACK
    from .vehicle import PRESETS

    p.add_argument("track", nargs="?", default=DEFAULT_TRACK,
                   help="track CSV or built-in name, any case (club, oval, Spa, ...: "
                   f"`racingline tracks` lists them; default {DEFAULT_TRACK})")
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


def _model(p: argparse.ArgumentParser, default: str) -> None:
    from .laptime import MODELS

    p.add_argument("--model", default=default, choices=MODELS,
                   help=f"lap-time model: point-mass (the thesis's) or car (the car's own, from "
                   f"its [dynamics]; default {default})")


def _out(p: argparse.ArgumentParser, command: str) -> None:
    p.add_argument("--out", default=f"out/{command}", help=f"output folder (default "
                   f"./out/{command}); its earlier run is replaced, one of another command "
                   "only with --force")
    p.add_argument("--force", action="store_true", help="write into a folder that holds "
                   "another command's run (its files are removed)")


def build_parser() -> argparse.ArgumentParser:
    from .objectives import OBJECTIVES
    from .optimize import METHODS
    from .torcs.field import GRIDS
    from .vehicle import PRESETS

    parser = _Parser(prog="racingline", description="The fastest line around a track for a "
                     "given vehicle.")
    parser.add_argument("--version", action="version", version=f"racingline {_version()}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    lt = sub.add_parser("laptime", help="lap time of a line (default: the centre line)")
    _common(lt)
    _model(lt, "point-mass")
    lt.add_argument("--line", help="line CSV (x_m,y_m columns) of this track, evaluated on "
                    "exactly its points")
    lt.add_argument("--json", action="store_true", help="print a JSON object")
    op = sub.add_parser("optimize", help="optimize a line and write line.csv, summary.json, "
                        "plot.png")
    _common(op)
    _model(op, "point-mass")
    op.add_argument("--method", default=None, choices=METHODS,
                    help="default: mintime for --objective time, else linear")
    op.add_argument("--objective", default="time", choices=OBJECTIVES)
    op.add_argument("--init", default=None,
                    help="start line: 'centerline' or a line CSV (default: the method's own)")
    op.add_argument("--seed", type=int, default=0, help="random seed (ga)")
    op.add_argument("--generations", type=int, default=None, help="generations (ga, 100)")
    op.add_argument("--population", type=int, default=None, help="population size (ga, 50)")
    op.add_argument("--step-m", type=float, default=None, help="first step (linear, 1.0)")
    op.add_argument("--min-step-m", type=float, default=None, help="last step (linear, 0.001)")
    op.add_argument("--levels", type=int, default=None,
                    help="simplifications of the resolution scheme (linear, mintime; default "
                    "auto)")
    op.add_argument("--iterations", type=int, default=None,
                    help="QPs of mincurv/shortest (default 1) or steps of spring (500)")
    op.add_argument("--pin", action="append", default=[], metavar="S_M:OFFSET_M",
                    help="the line must pass at OFFSET_M (m, left positive) from the centre line "
                    "at distance S_M along it (repeatable)")
    op.add_argument("--pins", metavar="FILE.csv", help="pins from a CSV with columns s_m,offset_m")
    _out(op, "optimize")
    op.add_argument("--no-progress", action="store_true", help="no progress bar")
    dr = sub.add_parser("drive", help="drive a simulated car along a line and write "
                        "telemetry.csv, laps.json, drive.png (and drive.gif)")
    _track_and_car(dr)
    _model(dr, "car")
    dr.add_argument("--line", help="line CSV (x_m,y_m) of this track to follow (default: "
                    "optimize one with mintime first, with --margin-m to spare)")
    dr.add_argument("--margin-m", type=float, default=None,
                    help="room left on each side of the line it optimizes (default 0.6 m for the "
                    "tracking driver; for the thesis's, which cuts corners, 2.5 m, 1.5 m with "
                    "the formula preset)")
    dr.add_argument("--laps", type=int, default=3, help="laps to drive (default 3)")
    dr.add_argument("--driver", default="tracking", choices=("tracking", "thesis"),
                    help="tracking (default) or the thesis's driver")
    dr.add_argument("--no-aids", action="store_true", help="switch the car's ABS and traction "
                    "control off")
    dr.add_argument("--video", action="store_true", help="also write drive.gif, an animation")
    _out(dr, "drive")
    dr.add_argument("--no-progress", action="store_true", help="no progress bar")

    rp = sub.add_parser("report", help="one self-contained HTML report of run folders (of "
                        "optimize, drive, compare): map, traces, lap and corner times, replay")
    rp.add_argument("runs", nargs="+", metavar="RUN_DIR", help="output folders of optimize, "
                    "drive or compare, all on the same track (a folder of them, as ./out, "
                    "stands for those in it)")
    rp.add_argument("-o", "--output", default="report.html", help="the HTML file to write "
                    "(default ./report.html)")
    rp.add_argument("--no-centre-line", action="store_true", help="leave out the centre line "
                    "(shown by default, timed for the first optimized line's car)")
    rp.add_argument("--title", default="", help="the report's title")

    vw = sub.add_parser("view", help="serve the report of run folders on localhost and open it "
                        "in a browser (Ctrl-C stops)")
    vw.add_argument("runs", nargs="+", metavar="RUN_DIR")
    vw.add_argument("--port", type=int, default=0, help="port (default: any free one)")
    vw.add_argument("--no-browser", action="store_true", help="only print the address")
    vw.add_argument("--no-centre-line", action="store_true")
    vw.add_argument("--title", default="")

    cp = sub.add_parser("compare", help="a recorded lap (GPX or CSV) against the optimal line "
                        "for the car: delta time by distance and the corners that lose most")
    cp.add_argument("track", help="track CSV (one built from GPS keeps its geo origin beside "
                    "it) or built-in")
    cp.add_argument("recorded", help="the recorded lap: GPX, or CSV with lat,lon,t or "
                    "x_m,y_m,t_s")
    cp.add_argument("--car", default="gt",
                    help=f"vehicle TOML or preset ({', '.join(PRESETS)}; default gt)")
    cp.add_argument("--reference", default="estimate", choices=("estimate", "drive"),
                    help="the optimum as the lap-time estimate of the optimal line (default) "
                    "or as the simulator's drive of it (like for like with a simulated lap)")
    cp.add_argument("--smooth", type=int, default=9, metavar="SAMPLES",
                    help="samples to smooth the recorded positions over (default 9; 1: none)")
    _out(cp, "compare")
    cp.add_argument("--no-progress", action="store_true", help="no progress bar")

    se = sub.add_parser("sensitivity", help="what each vehicle figure is worth in lap time at "
                        "the optimal line (s per 10 kg, per 10 kW, ...), per lap and per corner")
    _common(se)
    _model(se, "point-mass")
    se.add_argument("--json", action="store_true", help="print a JSON object")

    ts = sub.add_parser("tracks", help="list the built-in tracks: name, length, mean width, "
                        "source")
    ts.add_argument("--json", action="store_true", help="print a JSON list")

    tk = sub.add_parser("track", help="make a track file")
    tsub = tk.add_subparsers(dest="track_command", required=True, parser_class=_Parser)
    fg = tsub.add_parser("from-gps", help="a track of constant width from a recorded centre "
                         "line (GPX, or CSV lat,lon or x_m,y_m)")
    fg.add_argument("file", help="the recorded centre line")
    fg.add_argument("--width-m", type=float, required=True, help="the track's width (m)")
    fg.add_argument("--spacing-m", type=float, default=5.0, help="point spacing (default 5)")
    fg.add_argument("--out", default=None, help="the track CSV to write (default: NAME.csv "
                    "beside the input); its geo origin goes to NAME.geo.json beside it")

    to = sub.add_parser("torcs", help="race in TORCS: setup, export a track, derive a car, race "
                        "racingline's robot against TORCS's robots")
    tsub2 = to.add_subparsers(dest="torcs_command", required=True, parser_class=_Parser)
    tsub2.add_parser("setup", help="check TORCS, fetch its robot headers, build racingline's "
                     "robot, lay out the private libdir (idempotent)")
    te = tsub2.add_parser("export", help="a TORCS track as a racingline track CSV")
    te.add_argument("track", help="TORCS track name, e.g. g-track-1")
    te.add_argument("--out", default=None, help="CSV to write (default ./TRACK.csv)")
    tc = tsub2.add_parser("car", help="a racingline vehicle TOML from a TORCS car, each figure "
                          "explained; --calibrate adds test laps in TORCS")
    tc.add_argument("car", help="TORCS car name, e.g. car1-trb1")
    tc.add_argument("--out", default=None, help="TOML to write (default ./CAR.toml)")
    tc.add_argument("--calibrate", metavar="TRACK", default=None,
                    help="calibrate the grip by test laps on this TORCS track")
    tr = tsub2.add_parser("race", help="racingline's robot on its calibrated line against "
                          "TORCS robots, each in its own headless race")
    tr.add_argument("track", help="TORCS track name, e.g. g-track-1")
    tr.add_argument("--car", default="car1-trb1", help="TORCS car (default car1-trb1)")
    tr.add_argument("--laps", type=int, default=3, help="laps per race (default 3)")
    tr.add_argument("--vs", default="inferno,berniw,olethros,bt",
                    help="comma-separated TORCS robots (default inferno,berniw,olethros,bt; "
                    "'' for none)")
    tr.add_argument("--grip", type=float, default=None,
                    help="the grip factor of the line (default: calibrated by test laps)")
    tr.add_argument("--wings-deg", default="best", metavar="car|best|FRONT/REAR",
                    help="the setup's wing angles: 'best' (default: the point mass's "
                    "fastest, the car's balance kept), the car's, or FRONT/REAR in degrees")
    tr.add_argument("--power", default="derived", choices=("derived", "identify"),
                    help="the plan's power and drag: derived from the car's XML (default) "
                    "or identified from a test race's full-throttle telemetry")
    tr.add_argument("--model", default="car",
                    help="the plan's lap-time model: car (default: the car's own, from the "
                    "TORCS car's [dynamics]) or point-mass (the thesis's)")
    tr.add_argument("--field", default=None, metavar="default|ROBOT[:N],...",
                    help="one race with a field instead of each robot alone: 'default' "
                    "(car1-trb1: inferno, berniw, olethros, bt, two of each; car1-ow1: "
                    "inferno, olethros, two of each) or robots and counts, e.g. "
                    "inferno:2,berniw:2 (--vs is then not used)")
    tr.add_argument("--grid", default="last", choices=GRIDS,
                    help="racingline's grid slot in a --field race (default last)")
    tr.add_argument("--seed", type=int, default=0,
                    help="the seed of --grid random (default 0)")
    tr.add_argument("--teammates", default=None, metavar="WINGS,...",
                    help="more racingline cars in a --field race, one per item, each the "
                    "car with its own wings (car|best|FRONT/REAR, as --wings-deg) on its own "
                    "line for them, e.g. 20/25")
    tr.add_argument("--json", action="store_true", help="print the table as JSON")
    sw = sub.add_parser("sweep", help="optimize every track x car x parameter grid point (on "
                        "Dask) and write sweep.parquet, sweep.csv, a plot per varied key and "
                        "each line")
    sw.add_argument("--tracks", required=True, metavar="A,B,...",
                    help="comma-separated tracks: CSV files or built-ins (club, oval, Spa, ...: "
                    "`racingline tracks`)")
    sw.add_argument("--cars", default="gt", metavar="C,D,...",
                    help=f"comma-separated vehicle TOMLs or presets ({', '.join(PRESETS)}; "
                    "default gt)")
    sw.add_argument("--vary", action="append", default=[], metavar="KEY=START:STOP:STEP",
                    help="a vehicle key's values, START to STOP (included where it falls on "
                    "the grid) in STEPs, e.g. mass_kg=600:800:20 (repeatable: the grid is "
                    "every combination)")
    sw.add_argument("--method", default="mintime", choices=METHODS)
    _model(sw, "point-mass")
    sw.add_argument("--out", default="out/sweep", help="output folder (default ./out/sweep); "
                    "a sweep run again into it computes only the cells it lacks")
    sw.add_argument("--scheduler", default=None, metavar="ADDRESS",
                    help="a running Dask scheduler (default: $DASK_SCHEDULER_ADDRESS, else a "
                    "local cluster); 'single': this process, without Dask")
    sw.add_argument("--workers", type=int, default=None,
                    help="the local cluster's worker processes (default: one per core; 1: "
                    "this process, without Dask)")
    sw.add_argument("--no-progress", action="store_true", help="no progress bar")
    return parser


def _version() -> str:
    """The installed distribution's version (the package's own where it is not installed)."""
    from importlib.metadata import PackageNotFoundError, version

    from . import __version__

    try:
        return version("racingline")
    except PackageNotFoundError:
        return __version__


def _pins(args: argparse.Namespace) -> list[tuple[float, float]]:
    from .pins import parse_pin, read_pins

    return [parse_pin(text) for text in args.pin] + (read_pins(args.pins) if args.pins else [])


def _positive(value: float | None, option: str) -> None:
    if value is not None and not (math.isfinite(value) and value > 0):
        raise InputError(f"{option} must be a positive number, got {value:g}")


def _resolve_track(args: argparse.Namespace, closed: bool = True):
    from .circuits import resolve_track

    _positive(args.spacing_m, "--spacing-m")
    track = resolve_track(args.track, spacing_m=args.spacing_m, closed=closed)
    return track


#: the command line's method options (each is one method's or a few methods')
METHOD_OPTIONS = ("iterations", "generations", "population", "step_m", "min_step_m", "levels")


def _method_options(args: argparse.Namespace) -> dict:
    """The method options given, checked against the method's own (the registry's)."""
    from .optimize import registry

    options = {k: getattr(args, k) for k in METHOD_OPTIONS if getattr(args, k) is not None}
    for key, value in options.items():
        flag = "--" + key.replace("_", "-")
        if key not in registry.get(args.method).options:
            raise InputError(f"{flag} is an option of --method "
                             f"{', '.join(registry.methods_with(key))}")
        if value <= 0 and not (key == "levels" and value == 0):
            raise InputError(f"{flag} must be positive, got {value}")
    if options.get("population", 2) < 2:
        raise InputError(f"--population must be at least 2, got {options['population']}")
    return options


def _mode(args: argparse.Namespace) -> str:
    if args.open and args.standing_start:
        raise InputError("--open already starts at rest: drop --standing-start")
    return "open" if args.open else "standing" if args.standing_start else "flying"


def _laptime(args: argparse.Namespace) -> None:
    from .laptime import lap_time
    from .linefile import load_line
    from .road import road_at
    from .vehicle import resolve_vehicle

    vehicle = resolve_vehicle(args.car)
    track = _resolve_track(args, closed=not args.open)
    mode = _mode(args)
    if args.line:
        points = load_line(args.line, closed=not args.open, track=track)
        mu_scale = track.mu_scale_at(points)
        what = Path(args.line).name
    else:
        track.bounds(vehicle.width_m)  # the car must fit on the track
        points = track.xy
        mu_scale = track.mu_scale
        what = "centre line"
    lap = lap_time(points, vehicle, mode=mode, mu_scale=mu_scale, model=args.model,
                   road=road_at(track, points))
    if args.json:
        print(json.dumps({"track": track.name, "vehicle": vehicle.name, "line": what,
                          "mode": lap.mode, "model": lap.model, "lap_time_s": lap.time_s,
                          "length_m": lap.length_m,
                          "v_max_mps": lap.v_max_mps, "v_min_mps": lap.v_min_mps,
                          "points": int(len(points))}, indent=2))
    else:
        kind = "open stage" if lap.mode == "open" else f"{lap.mode} lap"
        print(f"{track.name} / {vehicle.name} / {what}: {lap.time_s:.3f} s ({kind}, "
              f"{lap.model} model), "
              f"{lap.length_m:.0f} m, {lap.v_min_mps * 3.6:.0f}-{lap.v_max_mps * 3.6:.0f} km/h")


def _optimize(args: argparse.Namespace) -> None:
    from .console import optimize_progress
    from .laptime import lap_time
    from .linefile import load_line
    from .optimize import optimize
    from .report.plot import plot_line
    from .road import road_of
    from .runfolder import RunFolder, check_folder, write_line_run
    from .vehicle import resolve_vehicle

    vehicle = resolve_vehicle(args.car)
    track = _resolve_track(args, closed=not args.open)
    if args.method is None:
        args.method = "mintime" if args.objective == "time" else "linear"
    init = args.init
    if init is not None and init not in ("centerline", "centreline"):
        init = load_line(init, closed=not args.open, track=track)
    options = _method_options(args)
    pins = _pins(args)
    check_folder(args.out, "optimize", force=args.force)
    mode = _mode(args)
    result = optimize(track, vehicle, method=args.method, objective=args.objective, init=init,
                      mode=mode, seed=args.seed, callback=optimize_progress(not args.no_progress),
                      pins=pins, model=args.model, **options)
    lined = result.track  # with the pinned vertices in place; track.csv is the track as given
    centre = lap_time(lined.points(lined.centerline_offsets(vehicle.width_m)), vehicle,
                      mode=mode, mu_scale=lined.mu_scale, model=args.model,
                      road=road_of(lined))
    summary = {**result.summary(), "centerline_lap_time_s": centre.time_s,
               "init": args.init or "default", "seed": args.seed}
    with RunFolder(args.out, "optimize", force=args.force) as run:
        write_line_run(run, track, result.points, result.offsets, result.lap, summary)
        plot_line(run / "plot.png", lined, result.points, result.lap,
                  f"{track.name} / {vehicle.name}: {args.method}, {args.objective}")
    what = f"{args.method} ({args.objective})" if args.method in ("linear", "ga") else args.method
    print(f"{track.name} / {vehicle.name}: {what} lap "
          f"{result.time_s:.3f} s ({args.model} model; centre line {centre.time_s:.3f} s), "
          f"{result.lap.length_m:.0f} m, in {result.runtime_s:.1f} s -> {args.out}/")


def _drive(args: argparse.Namespace) -> None:
    from .console import DriveBar, FrameBar, optimize_progress
    from .linefile import load_line
    from .optimize import optimize
    from .report.drive import plot_drive, write_video
    from .runfolder import RunFolder, check_folder, write_drive_run
    from .sim import drive, line_margin_m
    from .vehicle import resolve_vehicle

    vehicle = resolve_vehicle(args.car)
    track = _resolve_track(args)
    if args.laps < 1:
        raise InputError(f"--laps must be at least 1, got {args.laps}")
    check_folder(args.out, "drive", force=args.force)
    if args.line is not None:
        if args.margin_m is not None:
            raise InputError("--margin-m applies to the line drive optimizes, not to --line")
        points = load_line(args.line, closed=True, track=track)
        source = args.line
    else:
        margin = line_margin_m(args.driver, vehicle.name) if args.margin_m is None \
            else args.margin_m
        if not (math.isfinite(margin) and margin >= 0.0):
            raise InputError(f"--margin-m must be a number >= 0, got {margin}")
        points = optimize(track, vehicle.widened(margin), model=args.model,
                          callback=optimize_progress(not args.no_progress)).points
        source = f"mintime ({args.model} model), {margin:g} m margin"
    with DriveBar(args.laps, disable=args.no_progress) as bar:
        result = drive(track, vehicle, points, laps=args.laps, driver=args.driver,
                       aids=not args.no_aids, callback=bar, model=args.model)
    with RunFolder(args.out, "drive", force=args.force) as run:
        write_drive_run(run, track, result.telemetry,
                        {**result.laps_json(), "track": track.name, "car": vehicle.name,
                         "line": source, "aids": not args.no_aids, "model": args.model},
                        result.line_xy, result.line_v_mps)
        plot_drive(run / "drive.png", track, result, f"{track.name} / {vehicle.name}")
        if args.video:
            with FrameBar(disable=args.no_progress) as bar:
                write_video(run / "drive.gif", track, result, progress=bar)
    laps = ", ".join(f"{t:.3f}" for t in result.lap_times_s) or "none"
    state = "completed" if result.completed else f"NOT completed ({result.status})"
    print(f"{track.name} / {vehicle.name}: {args.driver} driver, laps {laps} s (predicted "
          f"{result.predicted_lap_s:.3f} s, {args.model} model), {state}, max off track "
          f"{result.max_off_track_m:.2f} m, {result.real_time_factor:.0f}x real time "
          f"-> {args.out}/")


def _report(args: argparse.Namespace) -> None:
    out = Path(args.output)
    if out.exists() and out.is_dir():
        raise InputError(f"{out}: is a folder; -o takes the HTML file to write")
    if not out.parent.exists():
        raise InputError(f"{out.parent}: no such folder")
    from .report.html import write_run_report

    track, laps = write_run_report(args.runs, out, centre_line=not args.no_centre_line,
                                   title=args.title)
    best = min(laps, key=lambda lap: lap.lap_time_s)
    print(f"{track.name}: {len(laps)} laps (best {best.name} {best.lap_time_s:.3f} s) -> {out}")


def _view(args: argparse.Namespace) -> None:
    from .report.serve import serve_report

    serve_report(args.runs, port=args.port, open_browser=not args.no_browser,
                 centre_line=not args.no_centre_line, title=args.title,
                 ready=lambda url: print(f"serving the report at {url} (Ctrl-C stops)",
                                         flush=True))


def _compare(args: argparse.Namespace) -> None:
    from .console import optimize_progress
    from .report.compare import compare
    from .runfolder import check_folder

    if args.smooth < 1:
        raise InputError(f"--smooth must be at least 1, got {args.smooth}")
    check_folder(args.out, "compare", force=args.force)
    res = compare(args.track, args.recorded, args.car, reference=args.reference,
                  smooth=args.smooth, progress=optimize_progress(not args.no_progress))
    res.write(args.out, force=args.force)
    lost = {r["corner"]: r["lost_s"] for r in res.rows}
    print(f"{res.track.name} / {res.vehicle.name}: recorded {res.recorded.lap_time_s:.3f} s, "
          f"optimum {res.optimum.lap_time_s:.3f} s ({args.reference}), {res.lost_s:+.3f} s; "
          "most lost in " + ", ".join(f"{c} {lost[c]:+.3f} s" for c in res.worst[:3])
          + f" -> {args.out}/")


def _sensitivity(args: argparse.Namespace) -> None:
    from .console import optimize_progress
    from .sensitivity import KEYS, sensitivity, step_label
    from .vehicle import resolve_vehicle

    vehicle = resolve_vehicle(args.car)
    track = _resolve_track(args, closed=not args.open)
    res = sensitivity(track, vehicle, mode=_mode(args), model=args.model,
                      callback=optimize_progress(not args.json and sys.stderr.isatty()))
    if args.json:
        print(json.dumps(res.to_dict(), indent=2))
        return
    print(f"{track.name} / {vehicle.name}: optimal {res.mode} lap {res.time_s:.3f} s "
          f"({res.active_bounds} offsets at a bound; {res.message})")
    w = max(len(row["key"]) for row in res.rows())
    print(f"{'key':<{w}} {'dT/dkey (SI)':>14} {'step':>8} {'s per step':>11}")
    for row in res.rows():
        print(f"{row['key']:<{w}} {row['derivative']:>14.6g} {row['step_label']:>8} "
              f"{row['s_per_step']:>+11.4f}")
    if res.corners:
        short = {"width_m": "width", "mass_kg": "mass", "mu": "mu", "power_kw": "power",
                 "frontal_area_m2": "area", "drag_coefficient": "c_d",
                 "downforce_coefficient": "c_df"}
        print("per corner, s per step (" + ", ".join(f"{short[k]} {step_label(k)}"
                                                    for k in KEYS) + "):")
        print(f"{'corner':<7} {'sector_m':>11} " + " ".join(f"{short[k]:>7}" for k in KEYS))
        for i, c in enumerate(res.corners):
            print(f"{c.name:<7} {c.sector_start_m:>5.0f}-{c.sector_end_m:<5.0f} "
                  + " ".join(f"{res.per_corner_s[k][i]:>+7.3f}" for k in KEYS))


def _tracks(args: argparse.Namespace) -> None:
    from .circuits import builtin_tracks

    rows = builtin_tracks()
    if args.json:
        print(json.dumps([row.to_dict() for row in rows], indent=2))
        return
    w = max(len(row.name) for row in rows)
    print(f"{'name':<{w}} {'length_m':>8} {'mean_width_m':>12}  source")
    for row in rows:
        print(f"{row.name:<{w}} {row.length_m:>8.0f} {row.mean_width_m:>12.1f}  {row.source}")


def _track(args: argparse.Namespace) -> None:
    from .gps import track_from_gps, write_geo
    from .runfolder import write_track_file

    _positive(args.spacing_m, "--spacing-m")
    track, origin = track_from_gps(args.file, args.width_m, spacing_m=args.spacing_m)
    out = Path(args.out) if args.out else Path(args.file).with_suffix(".csv")
    if out.resolve() == Path(args.file).resolve():
        raise InputError(f"{out}: would overwrite the input; give --out")
    if not out.parent.exists():
        raise InputError(f"{out.parent}: no such folder")
    write_track_file(out, track)
    write_geo(out, origin)
    print(f"{track.name}: {track.length_m:.0f} m, {track.n} points, width {args.width_m:g} m "
          f"-> {out} (geo origin in {out.stem}.geo.json)")


def _torcs(args: argparse.Namespace) -> None:
    from .torcs.install import setup

    cmd = args.torcs_command
    torcs = setup(progress=cmd == "setup")
    if cmd == "setup":
        print(f"TORCS ready: robot {torcs.robot}, libdir {torcs.libdir}")
        return
    if cmd == "export":
        from .runfolder import write_track_file
        from .torcs.tracks import export_track

        track = export_track(torcs, args.track)
        out = Path(args.out) if args.out else Path(f"{args.track}.csv")
        if not out.parent.exists():
            raise InputError(f"{out.parent}: no such folder")
        write_track_file(out, track)
        print(f"{args.track}: {track.length_m:.1f} m, {track.n} points, width "
              f"{track.width_m.min():.1f}-{track.width_m.max():.1f} m -> {out}")
        return
    from .torcs.car import torcs_car

    if cmd == "car":
        from .runfolder import atomic_path
        from .torcs.calibration import calibrate_car
        from .torcs.car import vehicle_file

        out = Path(args.out) if args.out else Path(f"{args.car}.toml")
        if not out.parent.exists():
            raise InputError(f"{out.parent}: no such folder")
        vehicle, notes = calibrate_car(torcs, args.car, args.calibrate or None)
        said = torcs_car(torcs.datadir, args.car).dynamics_notes  # its [dynamics], explained
        text = vehicle_file(args.car, vehicle, notes, said)
        with atomic_path(out) as tmp:
            tmp.write_text(text)
        table = [line for line in text.split("[dynamics]\n", 1)[1].splitlines()
                 if not line.startswith("#")]
        print("\n".join(notes) + f"\n[dynamics] (each figure explained in {out}):\n"
              + "\n".join(table) + f"\n-> {out}")
        return
    from .console import TestRaceBar
    from .torcs.field import field_entries, parse_field
    from .torcs.plan import check_model
    from .torcs.race import field_race, parse_teammates, parse_wings, race
    from .torcs.tracks import export_track, track_heights

    if args.laps < 1:
        raise InputError(f"--laps must be at least 1, got {args.laps}")
    wings = parse_wings(args.wings_deg)
    check_model(args.model)
    field = None
    if args.field is not None:
        field = parse_field(args.field, args.car)
        field_entries(torcs.datadir, field, args.car)  # bad robots: before any race
    if args.teammates is not None and field is None:
        raise InputError("--teammates: only in a --field race")
    team = () if args.teammates is None else parse_teammates(args.teammates)
    car = torcs_car(torcs.datadir, args.car).vehicle
    track = export_track(torcs, args.track)
    common = {"grip": args.grip, "heights": track_heights(torcs, args.track), "wings": wings,
              "power": args.power, "model": args.model}
    with TestRaceBar(disable=args.json) as bar:
        if field is not None:
            table = field_race(torcs, args.track, track, car, field, laps=args.laps,
                               grid=args.grid, seed=args.seed, teammates=team, callback=bar,
                               **common)
        else:
            table = race(torcs, args.track, track, car, laps=args.laps,
                         vs=tuple(r for r in args.vs.split(",") if r), callback=bar,
                         **common)
    print(json.dumps(table.to_json(), indent=2) if args.json else table.text())


def _sweep(args: argparse.Namespace) -> None:
    from .sweep import VARY_KEYS, sweep

    table = sweep([s.strip() for s in args.tracks.split(",") if s.strip()],
                  [s.strip() for s in args.cars.split(",") if s.strip()], args.vary,
                  method=args.method, model=args.model, out=args.out, scheduler=args.scheduler,
                  workers=args.workers, progress=not args.no_progress)
    a = table.attrs
    keys = [k for k in table.columns if k in VARY_KEYS]
    where = "this process" if a["scheduler"] == "single" else \
        f"{a['workers']} local workers" if a["scheduler"] == "local" else a["scheduler"]
    kept = f", {a['kept']} kept from an earlier run" if a["kept"] else ""
    rate = f", {a['computed'] / a['wall_s']:.2f} cells/s" if a["computed"] else ""
    print(f"sweep: {a['cells']} cells ({a['computed']} computed{kept}), {a['failed']} failed, "
          f"{a['wall_s']:.1f} s wall{rate} on {where} -> {args.out}/ (sweep.parquet, sweep.csv, "
          + "".join(f"{k}.png, " for k in keys) + "lines/)")
    for _, row in table[table["status"] == "error"].head(3).iterrows():
        cell = " ".join([f"{row['track']} / {row['car']}", *(f"{k}={row[k]:g}" for k in keys)])
        print(f"  failed: {cell}: {row['message']}")


def main(argv: list[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
        {"laptime": _laptime, "optimize": _optimize, "drive": _drive, "report": _report,
         "view": _view, "compare": _compare, "track": _track, "tracks": _tracks,
         "sensitivity": _sensitivity, "torcs": _torcs, "sweep": _sweep}[args.command](args)
    except InputError as err:
        print(f"racingline: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as err:  # a sweep's says which cells it kept
        print(f"racingline: {str(err) or 'interrupted; nothing written'}", file=sys.stderr)
        return 130
    except Exception as err:  # a QP solver's failure (only where the solver was imported)
        qp = sys.modules.get("racingline.optimize.curvature")
        if qp is None or not isinstance(err, qp.QPSolveError):
            raise
        print(f"racingline: error: the QP solver failed: {err}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
