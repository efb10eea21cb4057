"""Sweeps: every track x car x grid point of vehicle parameters optimized, on Dask distributed.

The question a race engineer asks ("what are 10 kg worth on each of these tracks?") is a
grid of independent optimizations: `sweep(tracks, cars, vary)` runs each cell (one track, one
car, one value of each varied key) through `racingline.optimize.optimize` and returns one
table row per cell, in the grid's order (tracks and cars as given, each key's values
ascending, the first key slowest), so the same inputs give the same table however they ran.

Where the cells run: by default on a `distributed.LocalCluster` of process workers on this
machine's cores (one thread each: the kernels are numba code that holds the GIL); with
`scheduler=ADDRESS` (or the environment's DASK_SCHEDULER_ADDRESS) on that running cluster;
with `scheduler="single"` or `workers=1` in this process, without Dask. Tracks and cars are
read here, before anything runs (a bad name or file is an InputError at once), and the cells'
lines come back to this process, which writes every file: a remote cluster needs none of
them on its disks.

The grid: `KEY=START:STOP:STEP` over a thesis vehicle key (`VARY_KEYS`: the numeric fields of
`racingline.vehicle.Vehicle`), START, START + STEP, ... up to STOP, STOP included when it
lies on the grid (to 1e-9 of a step): `mass_kg=600:800:20` is 11 values, `mass_kg=600:810:20`
the same 11. One cell's failure (a car wider than the track, a mass <= 0: an InputError of the
cell's vehicle or track) is that row's status "error" and its one-line message; the sweep goes
on.

The output folder `out` (optional):

- `sweep.parquet` and `sweep.csv`: the table (COLUMNS, with the varied keys after the car);
- `KEY.png` per varied key: lap time against the key, one curve per track (a panel per car);
- `lines/CELL.csv`: each cell's line (the project's line.csv columns, `runfolder.write_line`);
- `cells/CELL.json`: each finished cell's row, written the moment it finishes. A sweep run
  again with the same folder takes the cells whose record is there (and whose line file is,
  where it has one) and computes only the others, so a sweep stopped any way (Ctrl-C, a kill)
  resumes where it was. A record also holds a fingerprint of its inputs (the track's points,
  the car's figures with the cell's values, the method and its settings): one of other
  inputs under the same name is computed again.

Every file is written whole to a temporary name and renamed (runfolder.atomic_path).
"""

from __future__ import annotations

import dataclasses
import difflib
import hashlib
import itertools
import json
import math
import os
import re
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .circuits import BUILTIN, resolve_track
from .console import SweepBar
from .errors import InputError
from .laptime import MODELS, MODES, LapResult
from .optimize import FAILED, LIMIT, SUCCESS, optimize, registry
from .runfolder import atomic_path, check_folder, write_line
from .track import Track
from .vehicle import PRESETS, Vehicle, resolve_vehicle

#: the keys `vary` may vary: the thesis's numeric vehicle figures
VARY_KEYS = tuple(f.name for f in dataclasses.fields(Vehicle) if f.type in (float, "float"))
#: the table's columns; the varied keys' columns come after "car"
INPUT_COLUMNS = ("track", "car")
RESULT_COLUMNS = ("lap_time_s", "top_speed_mps", "runtime_s", "status", "message", "line_file")
#: a cell's status: the optimizer's (scipy's codes) or "error" (the cell raised)
STATUS = {SUCCESS: "ok", LIMIT: "limit", FAILED: "failed"}
#: the statuses that count as failures (a "limit" run has its line, not converged)
FAILURES = ("error", "failed")
#: the most values one key's range may give (a typo's guard: 600:800:0.0001)
MAX_VALUES = 10_000
TABLE_FILES = ("sweep.parquet", "sweep.csv")


@dataclass(frozen=True)
class Axis:
    """One varied key and its values (ascending)."""

    key: str
    values: tuple[float, ...]


def parse_vary(text: str) -> Axis:
    """`KEY=START:STOP:STEP` as an Axis; an InputError (one line) for bad syntax, an unknown
    key, a non-finite number, STEP <= 0, STOP < START or more than MAX_VALUES values."""
    what = f"vary '{text}'"
    key, eq, rng = text.partition("=")
    key = key.strip()
    parts = rng.split(":")
    if not eq or len(parts) != 3:
        raise InputError(f"{what}: expected KEY=START:STOP:STEP, e.g. mass_kg=600:800:20")
    _check_key(key, what)
    try:
        start, stop, step = (float(p) for p in parts)
    except ValueError:
        raise InputError(f"{what}: START, STOP and STEP must be numbers") from None
    if not all(math.isfinite(v) for v in (start, stop, step)):
        raise InputError(f"{what}: START, STOP and STEP must be finite")
    if step <= 0.0:
        raise InputError(f"{what}: STEP must be positive, got {step:g}")
    if stop < start:
        raise InputError(f"{what}: STOP ({stop:g}) is below START ({start:g})")
    count = math.floor((stop - start) / step + 1e-9) + 1
    if count > MAX_VALUES:
        raise InputError(f"{what}: {count} values, more than {MAX_VALUES}")
    return Axis(key, tuple(_tidy(start + i * step) for i in range(count)))


def grid_axes(vary: Sequence[str] | Mapping[str, Iterable[float]] | str = ()) -> list[Axis]:
    """The axes of `vary`: `KEY=START:STOP:STEP` texts (parse_vary), or a mapping of keys to
    their values (sorted, duplicates dropped); a key given twice is an InputError."""
    if isinstance(vary, str):
        vary = [vary]
    if isinstance(vary, Mapping):
        axes = []
        for key, values in vary.items():
            _check_key(key, f"vary '{key}'")
            vals = sorted({_tidy(float(v)) for v in values})
            if not vals or not all(math.isfinite(v) for v in vals):
                raise InputError(f"vary '{key}': needs finite values, got {list(values)}")
            axes.append(Axis(key, tuple(vals)))
    else:
        axes = [parse_vary(text) for text in vary]
    keys = [a.key for a in axes]
    twice = sorted({k for k in keys if keys.count(k) > 1})
    if twice:
        raise InputError(f"vary: key '{twice[0]}' given twice")
    return axes


def columns(keys: Sequence[str]) -> list[str]:
    """The table's columns for these varied keys."""
    return [*INPUT_COLUMNS, *keys, *RESULT_COLUMNS]


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C during a sweep: `table` holds the cells finished so far (kept in the output
    folder, where there is one); `str()` says so in one line."""

    def __init__(self, message: str, table: pd.DataFrame) -> None:
        super().__init__(message)
        self.table = table


def sweep(tracks: Sequence[str | Path | Track] | str | Path | Track,
          cars: Sequence[str | Path | Vehicle] | str | Path | Vehicle,
          vary: Sequence[str] | Mapping[str, Iterable[float]] | str = (), *,
          method: str = "mintime", out: str | Path | None = None,
          scheduler: str | None = None, workers: int | None = None, progress: bool = True,
          model: str = "point-mass", mode: str = "flying", spacing_m: float | None = None,
          options: Mapping[str, Any] | None = None) -> pd.DataFrame:
    """Optimize every track x car x grid point of `vary` and return the table (module doc).

    tracks: built-in names ('club', 'Spa', ...: circuits.BUILTIN), track CSV paths or Tracks
    (named by the name, the file's stem, the Track's name); cars: presets, vehicle TOML paths
    or Vehicles (named the same way). method, model, mode, options: `optimize`'s (options: the
    method's keywords); spacing_m: resample each track to it. scheduler: None (a LocalCluster
    of `workers` process workers, default one per core, unless DASK_SCHEDULER_ADDRESS names a
    cluster), a scheduler's address, or "single" (this process, as `workers=1`). out: the folder of
    the files and of the records a run again resumes from (None: nothing written).
    progress: a bar over the cells.

    The table's `attrs`: cells, computed (this run), kept (from an earlier run), failed
    (status "error" or "failed"), wall_s, workers, scheduler, out. Ctrl-C raises
    SweepInterrupted with the cells done."""
    t0 = time.perf_counter()
    axes = grid_axes(vary)
    keys = [a.key for a in axes]
    registry.get(method).check(dict(options or {}))
    if model not in MODELS:
        raise InputError(f"unknown model '{model}' (models: {', '.join(MODELS)})")
    if mode not in MODES:
        raise InputError(f"unknown lap mode '{mode}' (modes: {', '.join(MODES)})")
    if workers is not None and workers < 1:
        raise InputError(f"workers must be at least 1, got {workers}")
    if workers is not None and scheduler is not None:
        raise InputError("workers: the number of a local cluster's; give either it or a "
                         "scheduler")
    if spacing_m is not None and not (math.isfinite(spacing_m) and spacing_m > 0):
        raise InputError(f"spacing_m must be a positive number, got {spacing_m:g}")
    track_list = _named(tracks, "track", lambda s: resolve_track(
        s, spacing_m=spacing_m, closed=mode != "open"), BUILTIN)
    car_list = _named(cars, "car", resolve_vehicle, PRESETS)
    settings = {"method": method, "model": model, "mode": mode,
                "options": {k: options[k] for k in sorted(options or {})}}
    cells = [_Cell(tn, cn, dict(zip(keys, values, strict=True)), ti, ci)
             for (ti, (tn, _)), (ci, (cn, _)), values in itertools.product(
                 enumerate(track_list), enumerate(car_list),
                 itertools.product(*(a.values for a in axes)))]
    names = [c.name for c in cells]
    if len(set(names)) != len(names):
        raise InputError("two cells share a file name (tracks or cars whose names differ "
                         "only in characters other than letters, digits and ._-)")
    prints = [_fingerprint(track_list[c.track_index][1], car_list[c.car_index][1], c.values,
                           settings) for c in cells]
    folder = None if out is None else Path(out)
    rows: dict[str, dict] = {}
    if folder is not None:
        check_folder(folder, "sweep")
        rows = _finished(folder, cells, prints)
    todo = [i for i, c in enumerate(cells) if c.name not in rows]
    kept = len(cells) - len(todo)
    run = _Runner(track_list, car_list, settings, scheduler, workers, len(todo))

    def table() -> pd.DataFrame:
        return _table(cells, rows, keys)

    try:
        with run, SweepBar(len(cells), kept, disable=not progress) as bar:
            for i, outcome in run.results([(i, cells[i]) for i in todo]):
                rows[cells[i].name] = _keep(folder, cells[i], outcome, prints[i])
                bar(rows[cells[i].name])
    except KeyboardInterrupt:
        done = table()
        where = ""
        if folder is not None:
            _write_table(folder, done)
            where = f", kept in {folder} (run again to resume)"
        raise SweepInterrupted(f"interrupted; {len(done)} of {len(cells)} cells done{where}",
                               done) from None
    result = table()
    if folder is not None:
        _write_table(folder, result)
        for axis in axes:
            plot_sweep(result, axis.key, folder / f"{axis.key}.png")
    result.attrs.update(cells=len(cells), computed=len(todo), kept=kept,
                        failed=int(result["status"].isin(FAILURES).sum()),
                        wall_s=time.perf_counter() - t0, workers=run.workers,
                        scheduler=run.where, out=None if folder is None else str(folder))
    return result


def read_sweep(folder: str | Path) -> pd.DataFrame:
    """The table a sweep wrote to `folder` (its sweep.parquet)."""
    path = Path(folder) / "sweep.parquet"
    if not path.is_file():
        raise InputError(f"{path}: no such sweep table")
    return pd.read_parquet(path)


def plot_sweep(table: pd.DataFrame, key: str, path: str | Path) -> None:
    """`path` (PNG): lap time against `key`, one curve per track, a column of panels per car:
    above the lap time, below its change from the key's first value (the tracks' lap times
    differ by far more than a parameter moves them). The other varied keys are held at
    their first value (named in the title); failed cells leave gaps."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = [c for c in table.columns if c in VARY_KEYS]
    others = {k: table[k].min() for k in keys if k != key}
    sub = table
    for k, v in others.items():
        sub = sub[sub[k] == v]
    cars = list(dict.fromkeys(sub["car"]))
    fig, axs = plt.subplots(2, len(cars), figsize=(6.5 * len(cars), 8.0), squeeze=False,
                            sharex="col")
    for col, car in enumerate(cars):
        top, low = axs[0, col], axs[1, col]
        for track in dict.fromkeys(sub["track"]):
            rows = sub[(sub["car"] == car) & (sub["track"] == track)].sort_values(key)
            t = rows["lap_time_s"].to_numpy()
            top.plot(rows[key], t, marker="o", ms=3, label=track)
            low.plot(rows[key], t - t[0], marker="o", ms=3, label=track)
        top.set_title(car)
        top.set_ylabel("lap time (s)")
        low.set_ylabel(f"lap time - lap time at {key} = {sub[key].min():g} (s)")
        low.set_xlabel(key)
        for ax in (top, low):
            ax.grid(alpha=0.3)
        top.legend(fontsize=8)
    held = ", ".join(f"{k}={v:g}" for k, v in others.items())
    fig.suptitle(f"lap time against {key}" + (f" ({held})" if held else ""))
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)


# ---------------------------------------------------------------- cells


@dataclass(frozen=True)
class _Cell:
    track: str
    car: str
    values: dict[str, float]
    track_index: int
    car_index: int

    @property
    def name(self) -> str:
        """The cell's file name (without suffix): its inputs, e.g. club_gt_mass_kg=620."""
        text = "_".join([self.track, self.car, *(f"{k}={_num(v)}"
                                                 for k, v in self.values.items())])
        return re.sub(r"[^A-Za-z0-9._=+-]+", "-", text)


@dataclass(frozen=True)
class _Outcome:
    """What a cell's run sends back: its figures and its line (None where it failed)."""

    status: str
    message: str
    runtime_s: float
    lap_time_s: float = math.nan
    top_speed_mps: float = math.nan
    line: tuple[np.ndarray, np.ndarray, LapResult] | None = None
    #: False: a failure of the cluster, not of the cell (a lost worker): not recorded, so a
    #: run again computes the cell again
    recorded: bool = True


def _run_cell(track: Track, vehicle: Vehicle, values: dict[str, float],
              settings: dict) -> _Outcome:
    """One cell, where it runs (a worker or this process): the car with the cell's values,
    optimized; an exception of the cell (InputError: the car does not fit, a mass <= 0) is its
    outcome, with its first line."""
    t0 = time.perf_counter()
    try:
        car = vehicle.replace(**values) if values else vehicle
        res = optimize(track, car, method=settings["method"], model=settings["model"],
                       mode=settings["mode"], **settings["options"])
    except Exception as err:  # any failure of a cell is that cell's result
        lines = str(err).strip().splitlines()
        text = lines[0] if lines else ""
        if not isinstance(err, InputError):
            text = f"{type(err).__name__}: {text}" if text else type(err).__name__
        return _Outcome("error", text, time.perf_counter() - t0)
    return _Outcome(STATUS.get(res.status, "failed"), res.message.splitlines()[0]
                    if res.message else "", time.perf_counter() - t0, float(res.time_s),
                    float(res.lap.v_max_mps), (res.points, res.offsets, res.lap))


def _keep(folder: Path | None, cell: _Cell, outcome: _Outcome, print_: str) -> dict:
    """A finished cell's row; with a folder, its line file and then its record written."""
    line_file = ""
    if folder is not None and outcome.line is not None:
        line_file = f"lines/{cell.name}.csv"
        (folder / "lines").mkdir(parents=True, exist_ok=True)
        write_line(folder / line_file, *outcome.line)
    row = {"track": cell.track, "car": cell.car, **cell.values,
           "lap_time_s": outcome.lap_time_s, "top_speed_mps": outcome.top_speed_mps,
           "runtime_s": outcome.runtime_s, "status": outcome.status,
           "message": outcome.message, "line_file": line_file}
    if folder is not None and outcome.recorded:
        (folder / "cells").mkdir(parents=True, exist_ok=True)
        record = {k: (None if isinstance(v, float) and math.isnan(v) else v)
                  for k, v in row.items()}
        with atomic_path(folder / "cells" / f"{cell.name}.json") as tmp:
            tmp.write_text(json.dumps({"fingerprint": print_, "row": record}, indent=1) + "\n",
                           encoding="utf-8")
    return row


def _finished(folder: Path, cells: Sequence[_Cell], prints: Sequence[str]) -> dict[str, dict]:
    """The rows of the cells an earlier run finished: a readable record of the same
    fingerprint, and its line file where it has one."""
    rows = {}
    for cell, print_ in zip(cells, prints, strict=True):
        path = folder / "cells" / f"{cell.name}.json"
        try:
            record = json.loads(path.read_text(encoding="utf-8"))
            row = {k: (math.nan if v is None else v) for k, v in record["row"].items()}
            fits = record["fingerprint"] == print_
        except (OSError, ValueError, KeyError, TypeError, AttributeError):
            continue
        if fits and (not row.get("line_file") or (folder / row["line_file"]).is_file()):
            rows[cell.name] = row
    return rows


def _table(cells: Sequence[_Cell], rows: Mapping[str, dict], keys: Sequence[str]
           ) -> pd.DataFrame:
    """The finished cells' rows in the grid's order, with fixed column types."""
    cols = columns(keys)
    table = pd.DataFrame([rows[c.name] for c in cells if c.name in rows], columns=cols)
    floats = [*keys, "lap_time_s", "top_speed_mps", "runtime_s"]
    table = table.astype({**{c: "float64" for c in floats},
                          **{c: "str" for c in (*INPUT_COLUMNS, "status", "message",
                                                 "line_file")}})
    return table.reset_index(drop=True)


def _write_table(folder: Path, table: pd.DataFrame) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    with atomic_path(folder / "sweep.parquet") as tmp:
        table.to_parquet(tmp, engine="pyarrow", index=False)
    with atomic_path(folder / "sweep.csv") as tmp:
        table.to_csv(tmp, index=False)


# ---------------------------------------------------------------- where the cells run


class _Runner:
    """Runs cells in this process or on Dask (a LocalCluster it starts and stops, or the
    cluster at an address); `results` yields (index, outcome) as cells finish."""

    def __init__(self, tracks: list, cars: list, settings: dict, scheduler: str | None,
                 workers: int | None, cells: int) -> None:
        self.tracks = [t for _, t in tracks]
        self.cars = [c for _, c in cars]
        self.settings = settings
        address = scheduler if scheduler not in (None, "single") else None
        if scheduler is None and workers is None:
            address = os.environ.get("DASK_SCHEDULER_ADDRESS") or None
        self.address = address
        wanted = workers if workers is not None else (os.cpu_count() or 1)
        local = 1 if scheduler == "single" else max(1, min(wanted, cells))
        self.workers = local if address is None else 0
        self.where = address or ("single" if local == 1 else "local")
        self.client = None
        self.cluster = None

    def __enter__(self) -> _Runner:
        if self.where == "single":
            return self
        from distributed import Client, LocalCluster

        if self.address is None:
            self.cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1,
                                        processes=True, dashboard_address=None)
        try:
            self.client = Client(self.cluster if self.address is None else self.address)
        except OSError as err:
            self.__exit__()
            raise InputError(f"scheduler {self.address}: cannot connect ({err})") from None
        self.workers = len(self.client.scheduler_info(n_workers=-1)["workers"])
        return self

    def __exit__(self, *exc: object) -> None:
        for part in (self.client, self.cluster):
            if part is not None:
                part.close()

    def results(self, cells: list[tuple[int, _Cell]]) -> Iterable[tuple[int, _Outcome]]:
        if self.client is None:
            for i, c in cells:
                yield i, _run_cell(self.tracks[c.track_index], self.cars[c.car_index],
                                   c.values, self.settings)
            return
        from distributed import as_completed

        tracks = self.client.scatter(self.tracks, broadcast=True, hash=False)
        cars = self.client.scatter(self.cars, broadcast=True, hash=False)
        futures = {self.client.submit(_run_cell, tracks[c.track_index], cars[c.car_index],
                                      c.values, self.settings, pure=False): i
                   for i, c in cells}
        try:
            for future in as_completed(futures):
                try:
                    outcome = future.result()
                except Exception as err:  # the worker's, not the cell's
                    outcome = _Outcome("error", f"worker: {type(err).__name__}: {err}", 0.0,
                                       recorded=False)
                yield futures[future], outcome
        finally:
            self.client.cancel(list(futures))


# ---------------------------------------------------------------- helpers


def _check_key(key: str, what: str) -> None:
    if key not in VARY_KEYS:
        close = difflib.get_close_matches(key, VARY_KEYS, n=1)
        hint = f"did you mean '{close[0]}'?" if close else f"keys: {', '.join(VARY_KEYS)}"
        raise InputError(f"{what}: unknown key '{key}' ({hint})")


def _tidy(value: float) -> float:
    """A grid value without the float noise of START + i STEP (12 significant digits)."""
    return float(f"{value:.12g}") + 0.0


def _num(value: float) -> str:
    return f"{value:.12g}"


def _named(specs: Sequence | str, what: str, resolve, builtins: Sequence[str]) -> list:
    """[(name, object)] of tracks or cars: resolved here (an InputError at once), named by
    the built-in name, the file's stem or the object's name; names must differ."""
    if isinstance(specs, str | Path) or not isinstance(specs, Sequence):
        specs = [specs]  # one track or car
    if not specs:
        raise InputError(f"no {what}s to sweep")
    out = []
    for spec in specs:
        obj = resolve(spec)
        if isinstance(spec, str) and spec in builtins:
            name = spec
        elif isinstance(spec, str | Path):
            name = Path(spec).stem
        else:
            name = obj.name
        out.append((name, obj))
    names = [n for n, _ in out]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise InputError(f"two {what}s named '{twice[0]}'")
    return out


def _fingerprint(track: Track, vehicle: Vehicle, values: Mapping[str, float],
                 settings: Mapping) -> str:
    """A digest of everything a cell's result depends on."""
    h = hashlib.sha256()
    for arr in (track.xy, track.width_right_m, track.width_left_m, track.mu_scale, track.z_m,
                track.banking_rad):
        h.update(b"-" if arr is None else np.ascontiguousarray(arr, np.float64).tobytes())
    figures = {**vehicle.to_dict(), **values}
    h.update(json.dumps([track.closed, figures, dict(settings)], sort_keys=True,
                        default=str).encode())
    return h.hexdigest()[:16]
