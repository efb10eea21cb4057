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
from .csvfile import read_table, write_table
from .errors import InputError
from .laptime import lap_time
from .linefile import load_line, write_line, write_planned
from .objectives import OBJECTIVES
from .optimize import METHODS, optimize
from .optimize.curvature import QPSolveError
from .track import write_track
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
                    help="room left on each side of the line it optimizes (default 0.6 m for the "
                    "tracking driver, 2.5 m for the thesis's, which cuts corners)")
    dr.add_argument("--laps", type=int, default=3, help="laps to drive (default 3)")
    dr.add_argument("--driver", default="tracking", choices=("tracking", "thesis"),
                    help="tracking (default) or the thesis's driver")
    dr.add_argument("--no-aids", action="store_true", help="switch the car's ABS and traction "
                    "control off")
    dr.add_argument("--video", action="store_true", help="also write drive.gif, an animation")
    dr.add_argument("--out", default="out", help="output folder (default ./out)")
    dr.add_argument("--no-progress", action="store_true", help="no progress bar")

    rp = sub.add_parser("report", help="one self-contained HTML report of run folders (of "
                        "optimize, drive, compare): map, traces, lap and corner times, replay")
    rp.add_argument("runs", nargs="+", metavar="RUN_DIR", help="output folders of optimize, "
                    "drive or compare, all on the same track")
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
    cp.add_argument("--out", default="out-compare", help="output folder (default "
                    "./out-compare): report.html, compare.json and the runs")
    cp.add_argument("--no-progress", action="store_true", help="no progress bar")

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
    tr.add_argument("--json", action="store_true", help="print the table as JSON")
    return parser


def _wings(text: str) -> str | tuple[float, float] | None:
    """--wings-deg: 'car' (None), 'best', or FRONT/REAR degrees."""
    if text in ("car", "best"):
        return None if text == "car" else "best"
    parts = text.split("/")
    try:
        wings = tuple(float(p) for p in parts)
    except ValueError:
        wings = ()
    if len(wings) != 2 or not all(math.isfinite(w) and 0.0 <= w < 90.0 for w in wings):
        raise InputError(f"--wings-deg: expected car, best or FRONT/REAR in degrees "
                         f"(0 to 90), got '{text}'")
    return wings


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
        if track.closed:
            write_track(tmpdir / "track.csv", track)
        out.mkdir(exist_ok=True)
        for name in ("line.csv", "summary.json", "plot.png") + (("track.csv",)
                                                               if track.closed else ()):
            shutil.move(tmpdir / name, out / name)
    what = f"{args.method} ({args.objective})" if args.method in ("linear", "ga") else args.method
    print(f"{track.name} / {vehicle.name}: {what} lap "
          f"{result.time_s:.3f} s (centre line {centre.time_s:.3f} s), "
          f"{result.lap.length_m:.0f} m, in {result.runtime_s:.1f} s -> {out}/")


def _drive(args: argparse.Namespace) -> None:
    from tqdm import tqdm

    from .report.drive import plot_drive, write_laps, write_telemetry, write_video
    from .sim import drive, line_margin_m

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
        margin = line_margin_m(args.driver, vehicle.name) if args.margin_m is None \
            else args.margin_m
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
    names = ["telemetry.csv", "laps.json", "drive.png", "track.csv", "line.csv"] + (
        ["drive.gif"] if args.video else [])
    with tempfile.TemporaryDirectory(dir=out.parent, prefix=".racingline-") as tmp:
        tmpdir = Path(tmp)
        write_telemetry(tmpdir / "telemetry.csv", result)
        write_laps(tmpdir / "laps.json", result, {"track": track.name, "car": vehicle.name,
                                                  "line": source, "aids": not args.no_aids})
        title = f"{track.name} / {vehicle.name}"
        plot_drive(tmpdir / "drive.png", track, result, title)
        write_track(tmpdir / "track.csv", track)
        write_planned(tmpdir / "line.csv", result.line_xy, result.line_v_mps)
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


def _build_report(runs: list[str], output: Path, centre: bool, title: str) -> tuple:
    from .report.html import centre_lap, write_report
    from .report.runs import load_runs
    from .vehicle import Vehicle

    track, laps = load_runs(runs)
    if centre:
        props = next((lap.info.get("vehicle_properties") for lap in laps
                      if isinstance(lap.info.get("vehicle_properties"), dict)), None)
        if props is not None:
            laps.append(centre_lap(track, Vehicle.from_dict(props, "summary.json")))
    write_report(output, track, laps, title)
    return track, laps


def _report(args: argparse.Namespace) -> None:
    out = Path(args.output)
    if out.exists() and out.is_dir():
        raise InputError(f"{out}: is a folder; -o takes the HTML file to write")
    if not out.parent.exists():
        raise InputError(f"{out.parent}: no such folder")
    track, laps = _build_report(args.runs, out, not args.no_centre_line, args.title)
    best = min(laps, key=lambda lap: lap.lap_time_s)
    print(f"{track.name}: {len(laps)} laps (best {best.name} {best.lap_time_s:.3f} s) -> {out}")


def _view(args: argparse.Namespace) -> None:
    import functools
    import http.server
    import signal
    import threading
    import webbrowser

    tmp = Path(tempfile.mkdtemp(prefix="racingline-view-"))
    try:
        _build_report(args.runs, tmp / "index.html", not args.no_centre_line, args.title)
        handler = functools.partial(http.server.SimpleHTTPRequestHandler, directory=str(tmp))
        try:
            server = http.server.ThreadingHTTPServer(("127.0.0.1", args.port), handler)
        except OSError as err:
            raise InputError(f"--port {args.port}: cannot listen ({err.strerror})") from None
        url = f"http://127.0.0.1:{server.server_address[1]}/index.html"
        print(f"serving the report at {url} (Ctrl-C stops)", flush=True)
        if not args.no_browser:
            threading.Timer(0.3, webbrowser.open, args=(url,)).start()
        # Ctrl-C (SIGINT) stops the server even where it was started with SIGINT ignored
        # (a shell's background job inherits SIG_IGN, and Python then never raises
        # KeyboardInterrupt)
        signal.signal(signal.SIGINT, signal.default_int_handler)
        try:
            server.serve_forever()
        finally:
            server.server_close()
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _compare(args: argparse.Namespace) -> None:
    from .gps import read_geo, read_recording
    from .report.html import write_report
    from .report.runs import load_runs, path_lap
    from .report.timing import corners, sector_times
    from .sim import drive, line_margin_m, margin_line

    vehicle = resolve_vehicle(args.car)
    track = resolve_track(args.track, closed=True)
    origin = read_geo(track.source) if track.source else None
    rec, _ = read_recording(args.recorded, origin)
    if rec.latlon is not None and origin is None:
        raise InputError(f"{args.recorded}: latitude/longitude needs a track with a geo origin "
                         "(make it with `racingline track from-gps`, or record x_m,y_m,t_s)")
    if args.smooth < 1:
        raise InputError(f"--smooth must be at least 1, got {args.smooth}")
    recorded = path_lap(track, "recorded", "recorded", str(args.recorded), rec.xy, rec.t_s,
                        smooth=args.smooth)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise InputError(f"{out}: exists and is not a folder")
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=out.parent, prefix=".racingline-") as tmp:
        tmpdir = Path(tmp)
        opt_dir, rec_dir = tmpdir / "optimum", tmpdir / "recorded"
        opt_dir.mkdir()
        rec_dir.mkdir()
        write_track(opt_dir / "track.csv", track)
        write_track(rec_dir / "track.csv", track)
        if args.reference == "drive":
            from .report.drive import write_laps, write_telemetry

            line = margin_line(track, vehicle, line_margin_m("tracking", vehicle.name))
            result = drive(track, vehicle, line, laps=2)
            if not result.completed:
                raise InputError(f"the simulated drive of the optimal line did not complete "
                                 f"({result.status})")
            write_telemetry(opt_dir / "telemetry.csv", result)
            write_laps(opt_dir / "laps.json", result, {"driver": "tracking",
                                                        "track": track.name})
            write_planned(opt_dir / "line.csv", result.line_xy, result.line_v_mps)
        else:
            result = optimize(track, vehicle, progress=not args.no_progress)
            write_line(opt_dir / "line.csv", result.points, result.offsets, result.lap)
            (opt_dir / "summary.json").write_text(json.dumps(result.summary(), indent=2) + "\n")
        write_table(rec_dir / "recorded.csv", {"t_s": rec.t_s, "x_m": rec.xy[:, 0],
                                               "y_m": rec.xy[:, 1]}, fmt="%.6f")
        (rec_dir / "recorded.json").write_text(json.dumps(
            {"name": "recorded", "track": track.name, "source": str(args.recorded),
             "smooth_samples": args.smooth},
            indent=2) + "\n")
        # the optimum as its folder gives it back (its drive, or its line); the recorded lap
        # was timed above, before any optimizing
        reference = load_runs([opt_dir])[1][0]
        cs = corners(track, reference.st["v_mps"])
        ref_s = sector_times(reference.timing, track, cs)
        rec_s = sector_times(recorded.timing, track, cs)
        rows = [{"corner": c.name, "direction": c.direction,
                 "sector_start_m": round(c.sector_start_m, 1),
                 "sector_end_m": round(c.sector_end_m, 1), "optimum_s": round(float(a), 4),
                 "recorded_s": round(float(b), 4), "lost_s": round(float(b - a), 4)}
                for c, a, b in zip(cs, ref_s, rec_s, strict=True)]
        summary = {"track": track.name, "car": vehicle.name, "reference": args.reference,
                   "optimum_lap_s": reference.lap_time_s, "recorded_lap_s": recorded.lap_time_s,
                   "lost_s": recorded.lap_time_s - reference.lap_time_s,
                   "corners": rows,
                   "worst": [r["corner"] for r in sorted(rows, key=lambda r: -r["lost_s"])]}
        (tmpdir / "compare.json").write_text(json.dumps(summary, indent=2) + "\n")
        write_report(tmpdir / "report.html", track, [reference, recorded],
                     f"{track.name} / {vehicle.name}: recorded lap against the optimum",
                     pair=(0, 1))
        out.mkdir(exist_ok=True)
        for name in ("optimum", "recorded"):
            if (out / name).exists():
                shutil.rmtree(out / name)
        for name in ("optimum", "recorded", "compare.json", "report.html"):
            shutil.move(tmpdir / name, out / name)
    worst = sorted(rows, key=lambda r: -r["lost_s"])[:3]
    print(f"{track.name} / {vehicle.name}: recorded {recorded.lap_time_s:.3f} s, optimum "
          f"{reference.lap_time_s:.3f} s ({args.reference}), "
          f"{recorded.lap_time_s - reference.lap_time_s:+.3f} s; most lost in "
          + ", ".join(f"{r['corner']} {r['lost_s']:+.3f} s" for r in worst) + f" -> {out}/")


def _track(args: argparse.Namespace) -> None:
    from .gps import track_from_gps, write_geo

    track, origin = track_from_gps(args.file, args.width_m, spacing_m=args.spacing_m)
    out = Path(args.out) if args.out else Path(args.file).with_suffix(".csv")
    if out.resolve() == Path(args.file).resolve():
        raise InputError(f"{out}: would overwrite the input; give --out")
    if not out.parent.exists():
        raise InputError(f"{out.parent}: no such folder")
    write_track(out, track)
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
        from .torcs.tracks import export_track

        track = export_track(torcs, args.track)
        out = Path(args.out) if args.out else Path(f"{args.track}.csv")
        if not out.parent.exists():
            raise InputError(f"{out.parent}: no such folder")
        write_track(out, track)
        print(f"{args.track}: {track.length_m:.1f} m, {track.n} points, width "
              f"{track.width_m.min():.1f}-{track.width_m.max():.1f} m -> {out}")
        return
    from .torcs.car import torcs_car

    if cmd == "car":
        from .torcs.calibration import calibrate_car
        from .torcs.car import vehicle_file

        out = Path(args.out) if args.out else Path(f"{args.car}.toml")
        if not out.parent.exists():
            raise InputError(f"{out.parent}: no such folder")
        vehicle, notes = calibrate_car(torcs, args.car, args.calibrate or None)
        out.write_text(vehicle_file(args.car, vehicle, notes))
        print("\n".join(notes) + f"\n-> {out}")
        return
    from .torcs.race import race
    from .torcs.tracks import export_track, track_heights

    if args.laps < 1:
        raise InputError(f"--laps must be at least 1, got {args.laps}")
    robots = tuple(r for r in args.vs.split(",") if r)
    from .torcs.run import robot_index

    for r in robots:
        robot_index(torcs.datadir, r, args.car)  # unknown robot or car: an error now
    car = torcs_car(torcs.datadir, args.car).vehicle
    track = export_track(torcs, args.track)
    wings = _wings(args.wings_deg)
    from tqdm import tqdm

    bar = tqdm(desc="test laps", unit="race", leave=False, disable=args.json or None)

    def progress(test) -> None:
        best = "-" if test.result.best_lap_s is None else f"{test.result.best_lap_s:.3f} s"
        bar.set_postfix_str(f"grip x{test.grip:.3f}, springs x{test.springs:g}: {best}, "
                            f"{test.why.split(' (')[0]}")
        bar.update(1)

    try:
        table = race(torcs, args.track, track, car, laps=args.laps, vs=robots, grip=args.grip,
                     heights=track_heights(torcs, args.track), wings=wings,
                     power=args.power, callback=progress)
    finally:
        bar.close()
    if args.json:
        print(json.dumps(table.to_json(), indent=2))
        return
    print(f"{args.track} / {args.car}, {args.laps} laps from a standing start; racingline's "
          f"line at grip x{table.grip:.3f} (estimate {table.estimate_s:.3f} s), springs "
          f"x{table.springs:g}, wings "
          + ("the car's" if table.wings_deg is None else
             "{:g}/{:g} deg".format(*table.wings_deg))
          + f", speed profile {table.profile}"
          + ("" if table.identified is None else
             f", power {table.identified.power_kw:.0f} kW identified"))
    print(f"{'driver':12s} {'best_lap_s':>10s} {'gap_s':>8s} {'laps':>4s} {'damage':>6s}")
    for row in table.rows():
        best = "-" if row["best_lap_s"] is None else f"{row['best_lap_s']:.3f}"
        gap = "-" if row["gap_to_best_robot_s"] is None else f"{row['gap_to_best_robot_s']:+.3f}"
        print(f"{row['driver']:12s} {best:>10s} {gap:>8s} {row['laps']:4d} "
              f"{row['damage']:6.0f}")


def main(argv: list[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
        {"laptime": _laptime, "optimize": _optimize, "drive": _drive, "report": _report,
         "view": _view, "compare": _compare, "track": _track,
         "torcs": _torcs}[args.command](args)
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
