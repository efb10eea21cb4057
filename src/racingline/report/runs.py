"""The runs a report shows: the output folders of `racingline optimize`, `drive` and `compare`
(read by racingline.runfolder) as laps on the first run's track's stations (timing.py).

A folder holds `track.csv` and one or more of:

- `line.csv` + `summary.json`: an optimized line (`optimize`), timed by its own estimate;
- `telemetry.csv` + `laps.json`: a simulated drive (`drive`); its best completed lap is shown
  and replayed; the line it followed (`line.csv`) is shown too;
- `recorded.csv` + `recorded.json`: a recorded lap (`compare`).

Runs of one track with other vertices (a pinned line's, a resampled track's) are projected
onto the first run's centre line, so that they compare.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.signal import savgol_filter

from ..errors import InputError
from ..linefile import check_on_track
from ..runfolder import Run, is_run, read_run
from ..track import Track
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


def _line_lap(track: Track, run: Run, name: str | None = None) -> Lap:
    cols, summary = run.line, run.summary
    assert cols is not None
    xy = np.column_stack([cols["x_m"], cols["y_m"]])
    t = cols["t_s"]
    lap_s = summary.get("lap_time_s")
    if not isinstance(lap_s, int | float) or not lap_s > t[-1]:
        # the closing segment's time at its mean speed
        gap = float(np.hypot(*(xy[0] - xy[-1])))
        lap_s = t[-1] + 2.0 * gap / (cols["v_mps"][-1] + cols["v_mps"][0])
    label = name or str(summary.get("method", "line"))
    return path_lap(track, label, "line", str(run.folder), xy, np.append(t, lap_s),
                    v=cols["v_mps"], closed=True, info=summary)


def _drive_lap(track: Track, run: Run) -> Lap:
    cols, laps, folder = run.telemetry, run.laps, run.folder
    assert cols is not None
    times = laps.get("lap_times_s") or []
    if not times:
        raise InputError(f"{folder / 'laps.json'}: the drive completed no lap to show")
    best = int(np.argmin(times))
    sel = np.flatnonzero(cols["lap"] == best)
    if len(sel) < 10:
        raise InputError(f"{folder / 'telemetry.csv'}: lap {best} has too few rows")
    # one row past the lap's end closes it, where the telemetry goes on (a last lap has none;
    # repeating its last row would give a zero time step)
    if sel[-1] + 1 < len(cols["t_s"]):
        sel = np.append(sel, sel[-1] + 1)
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


def _recorded_lap(track: Track, run: Run) -> Lap:
    cols, info = run.recorded, run.recorded_info
    assert cols is not None
    return path_lap(track, str(info.get("name", "recorded")), "recorded", str(run.folder),
                    np.column_stack([cols["x_m"], cols["y_m"]]), cols["t_s"],
                    v=cols.get("v_mps"), smooth=int(info.get("smooth_samples", 1)), info=info)


def laps_of(track: Track, run: Run) -> list[Lap]:
    """A run's laps on `track`'s stations: a drive's best lap (then the line it followed, as
    "planned line"), an optimized line, a recorded lap."""
    laps = []
    if run.telemetry is not None:
        laps.append(_drive_lap(track, run))
    if run.line is not None:
        laps.append(_line_lap(track, run, "planned line" if run.telemetry is not None
                              else None))
    if run.recorded is not None:
        laps.append(_recorded_lap(track, run))
    return laps


def run_folders(folders: list[str | Path]) -> list[Path]:
    """The run folders given, a folder that is no run but holds runs (./out of optimize and
    drive, a compare's folder) standing for those, in name order."""
    out = []
    for f in folders:
        folder = Path(f)
        subs = sorted(p for p in folder.iterdir() if p.is_dir() and is_run(p)) \
            if folder.is_dir() and not is_run(folder) else []
        out += subs or [folder]
    return out


def _same_track(base: Track, track: Track) -> bool:
    """Whether `track` is `base` up to its vertices: the same points, or a resampling of it or
    the track with pinned vertices moved along it (each one's centre line on the other)."""
    if track.n == base.n and np.allclose(track.xy, base.xy, atol=1e-6):
        return True
    try:
        check_on_track(base, track.xy, "track", closed=base.closed)
        check_on_track(track, base.xy, "track", closed=track.closed)
    except InputError:
        return False
    return True


def load_runs(folders: list[str | Path]) -> tuple[Track, list[Lap]]:
    """The track (the first run's) and every lap of the given run folders (see run_folders),
    all on that track: each lap is timed at its stations, so runs on the same track with other
    vertices (pins, --spacing-m) compare."""
    if not folders:
        raise InputError("report: give at least one run folder")
    paths = run_folders(folders)
    track: Track | None = None
    laps: list[Lap] = []
    for folder in paths:
        run = read_run(folder)
        if track is None:
            track = run.track
        elif not _same_track(track, run.track):
            raise InputError(f"{folder}: a run on another track than {paths[0]}'s")
        if run.line is not None:  # a line that is not the track's: an error, not a lap
            check_on_track(track, np.column_stack([run.line["x_m"], run.line["y_m"]]),
                           str(folder / "line.csv"))
        laps += laps_of(track, run)
    assert track is not None
    return track, laps
