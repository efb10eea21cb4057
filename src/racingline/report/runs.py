"""The runs a report shows: the output folders of `racingline optimize`, `drive` and `compare`,
read back into laps on the track's stations (timing.py).

A folder holds `track.csv` (the track as it was used) and one or more of:

- `line.csv` + `summary.json`: an optimized line (`optimize`), timed by its own estimate;
- `telemetry.csv` + `laps.json`: a simulated drive (`drive`); its best completed lap is shown
  and replayed; the line it followed (`line.csv`) is shown too;
- `recorded.csv` + `recorded.json`: a recorded lap (`compare`).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.signal import savgol_filter

from ..csvfile import read_table
from ..errors import InputError
from ..track import Track, load_track
from .timing import LapTiming, lap_timing, project_path

G = 9.80665
#: telemetry channels a report shows when a drive has them
CHANNELS = ("gear", "throttle", "brake", "steer")


@dataclass(frozen=True, eq=False)
class Lap:
    """One lap to show: its path (x, y per point, with the track distance `s_m` and offset
    from the centre line), its timing at the track's stations and its channels there (`st`:
    v_mps, ax_g, ay_g, offset_m, and a drive's gear, throttle, brake, steer). A drive also
    carries its replay (`replay`: t_s, x_m, y_m, yaw_rad, v_mps of the lap, 20 per second)."""

    name: str
    kind: str  # "line", "drive" or "recorded"
    source: str
    timing: LapTiming
    st: dict[str, np.ndarray]
    replay: dict[str, np.ndarray] | None = None
    info: dict = field(default_factory=dict)

    @property
    def lap_time_s(self) -> float:
        return self.timing.lap_time_s


def _smooth(values: np.ndarray, window: int) -> np.ndarray:
    """A Savitzky-Golay smoothing (order 2) over `window` samples, for derivatives of noisy
    channels; short series are returned as they are."""
    w = min(window, len(values))
    w -= 1 - w % 2  # an odd window
    return values if w < 5 else savgol_filter(values, w, 2)


def path_lap(track: Track, name: str, kind: str, source: str, xy: np.ndarray, t: np.ndarray,
             v: np.ndarray | None = None, yaw: np.ndarray | None = None,
             channels: dict[str, np.ndarray] | None = None, closed: bool = False,
             smooth: int = 1, info: dict | None = None) -> Lap:
    """A Lap from a timed path (points xy, times t, speeds v if known: else from the
    positions). closed: the path is a loop whose last point joins its first (an optimized
    line). smooth: samples to smooth positions over before taking speed and accelerations
    (recorded GPS)."""
    xy = np.asarray(xy, dtype=np.float64)
    t = np.asarray(t, dtype=np.float64)
    if smooth > 1:
        xy = np.column_stack([_smooth(xy[:, 0], smooth), _smooth(xy[:, 1], smooth)])
    if closed:
        xy = np.vstack([xy, xy[:1]])
        if v is not None:
            v = np.append(v, v[0])
    s_m, off = project_path(track, xy)
    step = np.hypot(*np.diff(xy, axis=0).T)
    arc = np.concatenate([[0.0], np.cumsum(step)])
    if v is None:
        v = np.gradient(arc, t)
        if smooth > 1:  # a difference of noisy positions: smooth it once more
            v = _smooth(v, smooth)
    v = np.asarray(v, dtype=np.float64)
    # accelerations along and across the path, from its arc length and heading
    heading = np.unwrap(np.arctan2(np.gradient(xy[:, 1]), np.gradient(xy[:, 0]))) \
        if yaw is None else np.unwrap(yaw)
    ax = np.gradient(v, t) / G
    ay = v * np.gradient(heading, t) / G
    if smooth > 1:  # second derivatives of positions: over twice the window
        ax, ay = _smooth(ax, 2 * smooth + 1), _smooth(ay, 2 * smooth + 1)
    timing = lap_timing(track, s_m, t, v, what=f"{source}: {name}", periodic=closed)
    st = {"v_mps": timing.v_mps, "ax_g": timing.at_stations(s_m, ax),
          "ay_g": timing.at_stations(s_m, ay), "offset_m": timing.at_stations(s_m, off)}
    for key, values in (channels or {}).items():
        vals = np.asarray(values, dtype=np.float64)
        if closed:
            vals = np.append(vals, vals[0])
        st[key] = timing.at_stations(s_m, vals)
        if key == "gear":
            st[key] = np.round(st[key])
    return Lap(name, kind, source, timing, st, info=info or {})


def _read_json(path: Path) -> dict:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as err:
        raise InputError(f"{path}: cannot read ({err})") from None
    except json.JSONDecodeError as err:
        raise InputError(f"{path}:{err.lineno}: not valid JSON ({err.msg})") from None
    if not isinstance(data, dict):
        raise InputError(f"{path}: expected a JSON object")
    return data


def _line_lap(track: Track, folder: Path, name: str | None = None) -> Lap:
    cols = read_table(folder / "line.csv", required=("x_m", "y_m", "v_mps", "t_s"),
                      optional=("s_m", "offset_m", "curvature_1pm"), what="line file")
    summary = _read_json(folder / "summary.json") if (folder / "summary.json").exists() else {}
    xy = np.column_stack([cols["x_m"], cols["y_m"]])
    t = cols["t_s"]
    lap_s = summary.get("lap_time_s")
    if not isinstance(lap_s, int | float) or not lap_s > t[-1]:
        # the closing segment's time at its mean speed
        gap = float(np.hypot(*(xy[0] - xy[-1])))
        lap_s = t[-1] + 2.0 * gap / (cols["v_mps"][-1] + cols["v_mps"][0])
    label = name or str(summary.get("method", "line"))
    return path_lap(track, label, "line", str(folder), xy, np.append(t, lap_s),
                    v=cols["v_mps"], closed=True, info=summary)


def _drive_lap(track: Track, folder: Path) -> Lap:
    laps = _read_json(folder / "laps.json")
    cols = read_table(folder / "telemetry.csv",
                      required=("t_s", "lap", "x_m", "y_m", "yaw_rad", "v_mps"),
                      optional=("s_m", "throttle", "brake", "steer", "gear", "lateral_error_m",
                                "off_track_m", "rpm"), what="telemetry file")
    times = laps.get("lap_times_s") or []
    if not times:
        raise InputError(f"{folder / 'laps.json'}: the drive completed no lap to show")
    best = int(np.argmin(times))
    sel = np.flatnonzero(cols["lap"] == best)
    if len(sel) < 10:
        raise InputError(f"{folder / 'telemetry.csv'}: lap {best} has too few rows")
    # one row past the lap's end closes it
    sel = np.append(sel, min(sel[-1] + 1, len(cols["t_s"]) - 1))
    pick = {k: v[sel] for k, v in cols.items()}
    channels = {c: pick[c] for c in CHANNELS if c in pick}
    name = f"drive ({laps.get('driver', 'driver')})"
    lap = path_lap(track, name, "drive", str(folder), np.column_stack([pick["x_m"], pick["y_m"]]),
                   pick["t_s"], v=pick["v_mps"], yaw=pick["yaw_rad"], channels=channels,
                   info=laps)
    # the replay: the lap at 20 samples a second
    t0 = pick["t_s"][0]
    every = max(1, int(round(0.05 / max(float(np.median(np.diff(pick["t_s"]))), 1e-6))))
    idx = np.arange(0, len(sel), every)
    replay = {"t_s": pick["t_s"][idx] - t0, "x_m": pick["x_m"][idx], "y_m": pick["y_m"][idx],
              "yaw_rad": pick["yaw_rad"][idx], "v_mps": pick["v_mps"][idx]}
    s_m, _ = project_path(track, np.column_stack([replay["x_m"], replay["y_m"]]))
    replay["s_m"] = s_m % track.length_m
    return Lap(lap.name, lap.kind, lap.source, lap.timing, lap.st, replay, laps)


def _recorded_lap(track: Track, folder: Path) -> Lap:
    cols = read_table(folder / "recorded.csv", required=("t_s", "x_m", "y_m"),
                      optional=("v_mps",), what="recorded lap")
    info = _read_json(folder / "recorded.json") if (folder / "recorded.json").exists() else {}
    return path_lap(track, str(info.get("name", "recorded")), "recorded", str(folder),
                    np.column_stack([cols["x_m"], cols["y_m"]]), cols["t_s"],
                    v=cols.get("v_mps"), smooth=int(info.get("smooth_samples", 1)), info=info)


def _track_name(folder: Path) -> str | None:
    """The track's name as the run recorded it (summary.json, laps.json or recorded.json)."""
    for name in ("summary.json", "laps.json", "recorded.json"):
        if (folder / name).exists():
            value = _read_json(folder / name).get("track")
            if isinstance(value, str) and value:
                return value
    return None


def load_runs(folders: list[str | Path]) -> tuple[Track, list[Lap]]:
    """The track and every lap of the given run folders (all on the same track)."""
    if not folders:
        raise InputError("report: give at least one run folder")
    track: Track | None = None
    laps: list[Lap] = []
    for f in folders:
        folder = Path(f)
        if not folder.is_dir():
            raise InputError(f"{folder}: no such run folder")
        if not (folder / "track.csv").exists():
            raise InputError(f"{folder}: no track.csv (not the output of racingline optimize, "
                             "drive or compare, or written by an older version: run it again)")
        tr = load_track(folder / "track.csv", name=_track_name(folder))
        if track is None:
            track = tr
        elif tr.n != track.n or not np.allclose(tr.xy, track.xy, atol=1e-6):
            raise InputError(f"{folder}: a run on another track than {folders[0]}'s")
        found = False
        if (folder / "telemetry.csv").exists():
            laps.append(_drive_lap(track, folder))
            found = True
        if (folder / "line.csv").exists():
            name = "planned line" if found else None
            laps.append(_line_lap(track, folder, name))
            found = True
        if (folder / "recorded.csv").exists():
            laps.append(_recorded_lap(track, folder))
            found = True
        if not found:
            raise InputError(f"{folder}: holds no line.csv, telemetry.csv or recorded.csv")
    assert track is not None
    return track, laps
