"""Run folders: what `racingline optimize`, `drive` and `compare` write, and what the report
reads back.

Every file goes through one helper, `atomic_path`: it is written whole to a temporary file
beside its place and moved there (os.replace), so a reader never sees half a file. A command
stages all its files in a `RunFolder` and moves them in only once every one is written, so an
interrupted command (Ctrl-C, an error) leaves the folder as it was: nothing half-written and
no folder that mixes two runs. A folder that holds another command's run is refused unless the
caller forces it (the CLI's `--force`); then the other run's files go.

The files (see the README): `track.csv` (the track as given, its own stations) and

- optimize: `line.csv`, `summary.json`, `plot.png`;
- drive: `telemetry.csv`, `laps.json`, `drive.png`, `line.csv` (the line followed),
  `drive.gif` (with --video);
- compare: `compare.json`, `report.html`, and the runs `optimum/` (an optimize or a drive
  folder) and `recorded/` (`recorded.csv`, `recorded.json`).
"""

from __future__ import annotations

import json
import os
import secrets
import shutil
from collections.abc import Iterator, Mapping
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType

import numpy as np

from .csvfile import read_table, write_table
from .errors import InputError
from .laptime import LapResult
from .track import Track, load_track, write_track

#: each command's files (and compare's sub-folders), the names a run folder may hold
RUN_FILES = {
    "optimize": ("track.csv", "line.csv", "summary.json", "plot.png"),
    "drive": ("track.csv", "telemetry.csv", "laps.json", "drive.png", "line.csv", "drive.gif"),
    "recorded": ("track.csv", "recorded.csv", "recorded.json"),
    "compare": ("compare.json", "report.html", "optimum", "recorded"),
}
#: the file that tells which command wrote a folder
_MARKERS = (("summary.json", "optimize"), ("laps.json", "drive"), ("telemetry.csv", "drive"),
            ("recorded.csv", "recorded"), ("compare.json", "compare"))
TELEMETRY_FORMATS = {"lap": "%d", "gear": "%d"}


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary path beside `path` (same folder and suffix, a hidden `.racingline-` name) to
    write the file to; when the block ends without an exception it is moved onto `path`
    (os.replace, atomic), otherwise it is removed."""
    path = Path(path)
    tmp = path.with_name(f".racingline-{path.stem}-{secrets.token_hex(4)}{path.suffix}")
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        if tmp.is_dir():
            shutil.rmtree(tmp, ignore_errors=True)
        else:
            tmp.unlink(missing_ok=True)
        raise


def run_kinds(folder: str | Path) -> set[str]:
    """The commands whose runs `folder` holds ('optimize', 'drive', 'recorded', 'compare';
    empty for a missing folder or one with no run)."""
    folder = Path(folder)
    return {kind for name, kind in _MARKERS if (folder / name).exists()}


def check_folder(path: str | Path, command: str, *, force: bool = False,
                 option: str = "--out") -> set[str]:
    """An InputError unless `command` may write its run to `path`: a folder (or nothing yet)
    that holds no other command's run, unless `force`. Returns the runs found there (for a
    check before a long computation; RunFolder checks again)."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise InputError(f"{path}: exists and is not a folder")
    found = run_kinds(path)
    others = sorted(found - {command})
    if others and not force:
        what = "a recorded lap of `racingline compare`" if others[0] == "recorded" else \
            f"a run of `racingline {others[0]}`"
        raise InputError(f"{path}: holds {what}; give another {option}, or --force to "
                         "replace it")
    return found


class RunFolder:
    """The output folder of one command, written all at once: `run / "line.csv"` gives the
    staged (temporary) path to write that file to; leaving the `with` block without an
    exception moves every staged file into place and removes the files of any earlier run there
    that this one did not write; with an exception, nothing is changed (a folder it had to
    create is removed again).

    `command` names the run; a folder holding another command's run is an InputError unless
    `force`. `sub(name, command)` is a run inside this one (compare's optimum/ and
    recorded/), committed with it."""

    def __init__(self, path: str | Path, command: str, *, force: bool = False,
                 option: str = "--out") -> None:
        self.path = Path(path)
        self.command = command
        self._found = check_folder(self.path, command, force=force, option=option)
        self._stack = ExitStack()
        self._staged: set[str] = set()
        self._subs: list[RunFolder] = []
        self._created: list[Path] = []

    def _make(self) -> None:
        missing = []
        p = self.path
        while not p.exists():
            missing.append(p)
            p = p.parent
        for p in reversed(missing):
            p.mkdir()
            self._created.append(p)

    def __truediv__(self, name: str) -> Path:
        if name in self._staged:
            raise ValueError(f"{name} is staged twice")
        self._make()
        self._staged.add(name)
        return self._stack.enter_context(atomic_path(self.path / name))

    def sub(self, name: str, command: str) -> RunFolder:
        """A run folder inside this one, replaced whole with it."""
        self._make()
        child = RunFolder(self.path / name, command, force=True)
        self._subs.append(child)
        self._staged.add(name)
        return child

    def __enter__(self) -> RunFolder:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if exc_type is None:
            self.commit()
        else:
            self.discard(exc_type, exc, tb)

    def commit(self) -> None:
        """Move the staged files into place; then remove the files an earlier run (of this
        command or of the one forced out) left that this one did not write."""
        for child in self._subs:
            child.commit()
        self._stack.close()
        stale = {n for kind in self._found | {self.command} for n in RUN_FILES.get(kind, ())}
        stale -= self._staged
        for name in sorted(stale):
            p = self.path / name
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p)
            elif p.exists():
                p.unlink()

    def discard(self, exc_type: type[BaseException] | None = None,
                exc: BaseException | None = None, tb: TracebackType | None = None) -> None:
        """Remove the staged files (and the folders made for them)."""
        for child in self._subs:
            child.discard(exc_type, exc, tb)
        self._stack.__exit__(exc_type or RuntimeError, exc or RuntimeError("discarded"), tb)
        for p in reversed(self._created):
            try:
                p.rmdir()
            except OSError:
                pass


# ---------------------------------------------------------------- writers


def write_json(path: str | Path, data: Mapping) -> None:
    """A JSON object, indented, with a final newline."""
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")


def write_csv(path: str | Path, columns: Mapping[str, np.ndarray], fmt: str = "%.17g") -> None:
    """{column: array} as a CSV with a plain header line (exact round trip by default)."""
    with atomic_path(path) as tmp:
        write_table(tmp, columns, fmt=fmt)


def write_track_file(path: str | Path, track: Track) -> None:
    """The track CSV (the TUM form, as load_track reads it back)."""
    with atomic_path(path) as tmp:
        write_track(tmp, track)


def write_line(path: str | Path, points: np.ndarray, offsets: np.ndarray,
               lap: LapResult) -> None:
    """line.csv: s_m,x_m,y_m,offset_m,curvature_1pm,v_mps,t_s, one row per vertex; exact
    numbers, so the file is the line that was timed."""
    write_csv(path, {
        "s_m": lap.s_m, "x_m": points[:, 0], "y_m": points[:, 1], "offset_m": offsets,
        "curvature_1pm": lap.curvature_1pm, "v_mps": lap.v_mps, "t_s": lap.t_s,
    })


def write_planned(path: str | Path, points: np.ndarray, v_mps: np.ndarray) -> None:
    """The line a drive followed, with its estimate's speed and time at each vertex:
    s_m,x_m,y_m,v_mps,t_s (a closed line; the last vertex joins the first)."""
    pts = np.asarray(points, dtype=np.float64)
    v = np.asarray(v_mps, dtype=np.float64)[:len(pts)]
    d = np.hypot(*np.diff(pts, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(d)])
    t = np.concatenate([[0.0], np.cumsum(2.0 * d / (v[1:] + v[:-1]))])
    write_csv(path, {"s_m": s, "x_m": pts[:, 0], "y_m": pts[:, 1], "v_mps": v, "t_s": t})


def write_telemetry(path: str | Path, telemetry: Mapping[str, np.ndarray]) -> None:
    """telemetry.csv: one row per logged step, the columns in the mapping's order (a drive's
    `DriveResult.telemetry`); lap and gear as integers."""
    names = list(telemetry)
    data = np.column_stack([telemetry[c] for c in names])
    fmt = [TELEMETRY_FORMATS.get(c, "%.6g") for c in names]
    with atomic_path(path) as tmp:
        np.savetxt(tmp, data, delimiter=",", header=",".join(names), comments="", fmt=fmt)


def write_line_run(run: RunFolder, track: Track, points: np.ndarray, offsets: np.ndarray,
                   lap: LapResult, summary: Mapping) -> None:
    """An optimized line's files into `run`: line.csv, summary.json and, for a closed track,
    track.csv (the track as given: a pinned run's line on the track's own stations)."""
    write_line(run / "line.csv", points, offsets, lap)
    write_json(run / "summary.json", summary)
    if track.closed:
        write_track_file(run / "track.csv", track)


def write_drive_run(run: RunFolder, track: Track, telemetry: Mapping[str, np.ndarray],
                    laps: Mapping, line_xy: np.ndarray, line_v_mps: np.ndarray) -> None:
    """A drive's files into `run`: telemetry.csv, laps.json, track.csv and line.csv (the line
    it followed, with the estimate's speeds)."""
    write_telemetry(run / "telemetry.csv", telemetry)
    write_json(run / "laps.json", laps)
    write_track_file(run / "track.csv", track)
    write_planned(run / "line.csv", line_xy, line_v_mps)


def telemetry_as_read(telemetry: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The telemetry as telemetry.csv gives it back (its numbers at the file's precision), to
    time a drive in memory exactly as from its folder."""
    return {c: np.char.mod(TELEMETRY_FORMATS.get(c, "%.6g"), np.asarray(v)).astype(np.float64)
            for c, v in telemetry.items()}


# ---------------------------------------------------------------- the reader


@dataclass(frozen=True, eq=False)
class Run:
    """A run folder read back: its track and whichever of the files it holds (the columns of
    line.csv, telemetry.csv and recorded.csv; the objects of summary.json, laps.json and
    recorded.json, empty where missing)."""

    folder: Path
    track: Track
    line: dict[str, np.ndarray] | None = None
    summary: dict = field(default_factory=dict)
    telemetry: dict[str, np.ndarray] | None = None
    laps: dict = field(default_factory=dict)
    recorded: dict[str, np.ndarray] | None = None
    recorded_info: dict = field(default_factory=dict)

    @property
    def vehicle_properties(self) -> dict | None:
        """The vehicle of an optimized line (summary.json's), if any."""
        props = self.summary.get("vehicle_properties")
        return props if isinstance(props, dict) else None


def read_json(path: str | Path) -> dict:
    """A JSON object from a file, with one-line errors naming it."""
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as err:
        raise InputError(f"{path}: cannot read ({err})") from None
    except json.JSONDecodeError as err:
        raise InputError(f"{path}:{err.lineno}: not valid JSON ({err.msg})") from None
    if not isinstance(data, dict):
        raise InputError(f"{path}: expected a JSON object")
    return data


def _optional_json(path: Path) -> dict:
    return read_json(path) if path.exists() else {}


def is_run(folder: str | Path) -> bool:
    """Whether `folder` is a run folder (it holds a track.csv)."""
    return (Path(folder) / "track.csv").is_file()


def read_run(folder: str | Path) -> Run:
    """Read a run folder (errors name the folder or the file)."""
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(f"{folder}: no such run folder")
    if not is_run(folder):
        raise InputError(f"{folder}: no track.csv (not the output of racingline optimize, "
                         "drive or compare, or written by an older version: run it again)")
    summary = _optional_json(folder / "summary.json")
    laps = _optional_json(folder / "laps.json")
    info = _optional_json(folder / "recorded.json")
    name = next((d["track"] for d in (summary, laps, info)
                 if isinstance(d.get("track"), str) and d["track"]), None)
    track = load_track(folder / "track.csv", name=name)
    line = telemetry = recorded = None
    if (folder / "line.csv").exists():
        line = read_table(folder / "line.csv", required=("x_m", "y_m", "v_mps", "t_s"),
                          optional=("s_m", "offset_m", "curvature_1pm"), what="line file")
    if (folder / "telemetry.csv").exists():
        telemetry = read_table(folder / "telemetry.csv",
                               required=("t_s", "lap", "x_m", "y_m", "yaw_rad", "v_mps"),
                               optional=("s_m", "throttle", "brake", "steer", "gear",
                                         "lateral_error_m", "off_track_m", "rpm"),
                               what="telemetry file")
    if (folder / "recorded.csv").exists():
        recorded = read_table(folder / "recorded.csv", required=("t_s", "x_m", "y_m"),
                              optional=("v_mps",), what="recorded lap")
    if line is None and telemetry is None and recorded is None:
        raise InputError(f"{folder}: holds no line.csv, telemetry.csv or recorded.csv")
    return Run(folder, track, line, summary, telemetry, laps, recorded, info)
