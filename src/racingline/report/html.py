"""The interactive report: one self-contained HTML file (plotly.js inlined, no network) with the
track map, each lap coloured by speed, its traces against distance, a g-g plot, the lap times,
the time won or lost per corner between any two laps, and a replay of each drive.

Plotly draws the charts (zoom, pan and hover come with it); the page's own script (report.js,
beside this module) builds them from the data this module computes and runs the replay.
"""

from __future__ import annotations

import json
import math
from importlib import resources
from pathlib import Path

import numpy as np

from ..laptime import lap_time
from ..road import road_of
from ..runfolder import atomic_path
from ..track import Track
from ..vehicle import Vehicle
from .runs import Lap, load_runs
from .timing import Corner, corners, sector_times


def _r(values: np.ndarray, digits: int = 3) -> list:
    return [None if not math.isfinite(x) else round(float(x), digits) for x in values]


def centre_lap(track: Track, vehicle: Vehicle) -> Lap:
    """The centre line as a lap, timed by the estimate for `vehicle` (a baseline to compare
    every line with)."""
    from .runs import path_lap

    pts = track.points(track.centerline_offsets(vehicle.width_m))
    est = lap_time(pts, vehicle, mu_scale=track.mu_scale, road=road_of(track))
    return path_lap(track, "centre line", "line", "estimate", pts,
                    np.append(est.t_s[:len(pts)], est.time_s), v=est.v_mps[:len(pts)],
                    closed=True)


def _unique_names(laps: list[Lap]) -> list[str]:
    names = [lap.name for lap in laps]
    out = []
    for i, name in enumerate(names):
        if names.count(name) > 1:
            name = f"{name} [{Path(laps[i].source).name or laps[i].source}]"
        out.append(name)
    return out


def report_data(track: Track, laps: list[Lap], title: str = "",
                pair: tuple[int, int] | None = None) -> dict:
    """The report's data: track, laps on the stations, corners with each lap's sector times;
    `pair` the two laps the corner table compares first (default: the fastest and another)."""
    nrm = track.normals
    left = track.xy + track.width_left_m[:, None] * nrm
    right = track.xy - track.width_right_m[:, None] * nrm
    fastest = min(laps, key=lambda lap: lap.lap_time_s) if laps else None
    cs: list[Corner] = corners(track, None if fastest is None else fastest.st["v_mps"])
    apex = {c.name: track.xy[int(np.argmin(np.abs(track.s_m - c.s_apex_m)))] for c in cs}
    names = _unique_names(laps)
    out_laps = []
    for lap, name in zip(laps, names, strict=True):
        t = lap.timing
        xy = _station_xy(track, lap)
        d = {"name": name, "kind": lap.kind, "source": lap.source,
             "lap_time_s": round(lap.lap_time_s, 4), "x": _r(xy[:, 0], 2), "y": _r(xy[:, 1], 2),
             "t": _r(t.t_s, 4), "sectors_s": _r(sector_times(t, track, cs), 4),
             "ch": {k: _r(v, 3) for k, v in lap.st.items()}}
        if lap.replay is not None:
            d["replay"] = {k: _r(v, 3) for k, v in lap.replay.items()}
        out_laps.append(d)
    return {
        "title": title or f"racingline report: {track.name}",
        "track": {"name": track.name, "length_m": round(track.length_m, 2),
                  "left": [_r(left[:, 0], 2), _r(left[:, 1], 2)],
                  "right": [_r(right[:, 0], 2), _r(right[:, 1], 2)],
                  "centre": [_r(track.xy[:, 0], 2), _r(track.xy[:, 1], 2)],
                  "s_m": _r(track.s_m, 2)},
        "corners": [{"name": c.name, "direction": c.direction, "s_apex_m": round(c.s_apex_m, 1),
                     "sector_start_m": round(c.sector_start_m, 1),
                     "sector_end_m": round(c.sector_end_m, 1),
                     "x": round(float(apex[c.name][0]), 2),
                     "y": round(float(apex[c.name][1]), 2)} for c in cs],
        "laps": out_laps,
        "pair": list(pair) if pair is not None else None,
        "road": _road_data(track),
    }


def _road_data(track: Track) -> dict | None:
    """A 3-D track's height and banking (deg, smoothed as the model reads it) at its
    stations, for the report's road chart; None on a flat track."""
    road = road_of(track)
    if road is None:
        return None
    z = np.zeros(track.n) if track.z_m is None else track.z_m - track.z_m.min()
    return {"z_m": _r(z, 2), "banking_deg": _r(np.degrees(road.banking_rad), 2),
            "slope_pct": _r(100.0 * np.tan(road.slope_rad), 2)}


def _station_xy(track: Track, lap: Lap) -> np.ndarray:
    """The lap's path at the track's stations: the centre point moved by its offset."""
    return track.xy + lap.st["offset_m"][:, None] * track.normals


def write_report(path: str | Path, track: Track, laps: list[Lap], title: str = "",
                 pair: tuple[int, int] | None = None) -> Path:
    """Write the self-contained report to `path` (written whole to a temporary file first)."""
    from plotly.offline import get_plotlyjs

    data = report_data(track, laps, title, pair)
    pkg = resources.files("racingline.report")
    template = pkg.joinpath("report.html").read_text(encoding="utf-8")
    script = pkg.joinpath("report.js").read_text(encoding="utf-8")
    blob = json.dumps(data, separators=(",", ":")).replace("</", "<\\/")
    html = (template.replace("{{TITLE}}", _escape(data["title"]))
            .replace("/*{{PLOTLY}}*/", get_plotlyjs())
            .replace("/*{{DATA}}*/", f"const REPORT = {blob};")
            .replace("/*{{SCRIPT}}*/", script))
    path = Path(path)
    with atomic_path(path) as tmp:
        tmp.write_text(html, encoding="utf-8")
    return path


def _escape(text: str) -> str:
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")



def write_run_report(folders: list[str | Path], path: str | Path, *, centre_line: bool = True,
                     title: str = "") -> tuple[Track, list[Lap]]:
    """The report of run folders (see runs.load_runs) written to `path`; with `centre_line`,
    the centre line timed for the first optimized line's car is added. Returns the track and
    the laps shown."""
    track, laps = load_runs(folders)
    if centre_line:
        props = next((lap.info.get("vehicle_properties") for lap in laps
                      if isinstance(lap.info.get("vehicle_properties"), dict)), None)
        if props is not None:
            laps.append(centre_lap(track, Vehicle.from_dict(props, "summary.json")))
    write_report(path, track, laps, title)
    return track, laps
