"""A recorded lap against the optimal line for the car: delta time by distance and the corners
that lose most (`racingline compare`).

    from racingline.report.compare import compare
    result = compare("club_gps.csv", "recorded.gpx", car="gt")
    print(result.lost_s, result.worst[:3]); result.write("out/compare")

The recorded lap is timed at the track's stations first; the optimum is the lap-time estimate of
the optimal line (reference "estimate") or the simulator's drive of it ("drive", like for like
with a simulated lap), timed exactly as its run folder gives it back; both are cut into the
track's corners (timing.corners, on the optimum's speeds) and compared sector by sector.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..circuits import resolve_track
from ..errors import InputError
from ..gps import Recording, read_geo, read_recording
from ..runfolder import (
    Run,
    RunFolder,
    telemetry_as_read,
    write_csv,
    write_drive_run,
    write_json,
    write_line_run,
    write_track_file,
)
from ..track import Track
from ..vehicle import Vehicle, resolve_vehicle
from .html import write_report
from .runs import Lap, laps_of, path_lap
from .timing import corners, sector_times

if TYPE_CHECKING:
    from ..optimize import ProgressCallback

REFERENCES = ("estimate", "drive")


@dataclass(frozen=True, eq=False)
class Comparison:
    """A recorded lap against the optimum: both laps on the track's stations, one row per
    corner (`rows`: corner, direction, sector_start_m, sector_end_m, optimum_s, recorded_s,
    lost_s), and what made the optimum (`optimized`, an OptimizeResult, or `driven`, a
    DriveResult) to write its run folder."""

    track: Track
    vehicle: Vehicle
    reference: str
    optimum: Lap
    recorded: Lap
    rows: list[dict]
    recording: Recording
    smooth: int
    optimized: Any = None
    driven: Any = None

    @property
    def lost_s(self) -> float:
        """The recorded lap's time minus the optimum's (s)."""
        return self.recorded.lap_time_s - self.optimum.lap_time_s

    @property
    def worst(self) -> list[str]:
        """The corners, the one that loses most first."""
        return [r["corner"] for r in sorted(self.rows, key=lambda r: -r["lost_s"])]

    def summary(self) -> dict:
        """compare.json's object."""
        return {"track": self.track.name, "car": self.vehicle.name, "reference": self.reference,
                "optimum_lap_s": self.optimum.lap_time_s,
                "recorded_lap_s": self.recorded.lap_time_s, "lost_s": self.lost_s,
                "corners": self.rows, "worst": self.worst}

    def write(self, folder: str | Path, *, force: bool = False) -> Path:
        """Write the folder: report.html, compare.json and the runs optimum/ and recorded/
        (all at once; a folder holding another command's run only with `force`)."""
        folder = Path(folder)
        track = self.track
        with RunFolder(folder, "compare", force=force) as run:
            if self.driven is not None:
                r = self.driven
                opt = run.sub("optimum", "drive")
                write_drive_run(opt, track, r.telemetry, _drive_info(r, track), r.line_xy,
                                r.line_v_mps)
            else:
                r = self.optimized
                opt = run.sub("optimum", "optimize")
                write_line_run(opt, track, r.points, r.offsets, r.lap, r.summary())
            rec = run.sub("recorded", "recorded")
            write_track_file(rec / "track.csv", track)
            write_csv(rec / "recorded.csv", {"t_s": self.recording.t_s,
                                             "x_m": self.recording.xy[:, 0],
                                             "y_m": self.recording.xy[:, 1]}, fmt="%.6f")
            write_json(rec / "recorded.json", {"name": "recorded", "track": track.name,
                                               "source": self.recorded.source,
                                               "smooth_samples": self.smooth})
            write_json(run / "compare.json", self.summary())
            optimum = dataclasses.replace(self.optimum, source=str(folder / "optimum"))
            write_report(run / "report.html", track, [optimum, self.recorded],
                         f"{track.name} / {self.vehicle.name}: recorded lap against the "
                         "optimum", pair=(0, 1))
        return folder


def _drive_info(result: Any, track: Track) -> dict:
    return {**result.laps_json(), "driver": "tracking", "track": track.name}


def compare(track: str | Path | Track, recorded: str | Path, car: str | Path | Vehicle = "gt",
            *, reference: str = "estimate", smooth: int = 9,
            progress: ProgressCallback | None = None) -> Comparison:
    """Compare a recorded lap (GPX, or CSV with lat,lon,t or x_m,y_m,t_s; latitude/longitude
    needs a track with a geo origin beside it, as `racingline track from-gps` writes) with the
    optimum for `car` on the closed `track`. smooth: samples to smooth the recorded positions
    over (1: none). progress: a callback for the optimizer's Progress events (the CLI's is
    racingline.console.optimize_progress)."""
    if reference not in REFERENCES:
        raise InputError(f"unknown reference '{reference}' (references: "
                         f"{', '.join(REFERENCES)})")
    if not (isinstance(smooth, int | np.integer) and smooth >= 1):
        raise InputError(f"smooth must be a whole number of samples >= 1, got {smooth}")
    vehicle = car if isinstance(car, Vehicle) else resolve_vehicle(car)
    track = resolve_track(track, closed=True)
    origin = read_geo(track.source) if track.source else None
    rec, _ = read_recording(recorded, origin)
    if rec.latlon is not None and origin is None:
        raise InputError(f"{recorded}: latitude/longitude needs a track with a geo origin "
                         "(make it with `racingline track from-gps`, or record x_m,y_m,t_s)")
    rec_lap = path_lap(track, "recorded", "recorded", str(recorded), rec.xy, rec.t_s,
                       smooth=smooth)
    optimized = driven = None
    if reference == "drive":
        from ..sim import drive, line_margin_m, margin_line

        line = margin_line(track, vehicle, line_margin_m("tracking", vehicle.name))
        driven = drive(track, vehicle, line, laps=2)
        if not driven.completed:
            raise InputError(f"the simulated drive of the optimal line did not complete "
                             f"({driven.status})")
        run = Run(Path("optimum"), track, telemetry=telemetry_as_read(driven.telemetry),
                  laps=_drive_info(driven, track))
    else:
        from ..optimize import optimize

        optimized = optimize(track, vehicle, callback=progress)
        lap = optimized.lap
        run = Run(Path("optimum"), track, summary=optimized.summary(),
                  line={"x_m": optimized.points[:, 0], "y_m": optimized.points[:, 1],
                        "v_mps": lap.v_mps, "t_s": lap.t_s})
    optimum = laps_of(track, run)[0]
    cs = corners(track, optimum.st["v_mps"])
    ref_s = sector_times(optimum.timing, track, cs)
    rec_s = sector_times(rec_lap.timing, track, cs)
    rows = [{"corner": c.name, "direction": c.direction,
             "sector_start_m": round(c.sector_start_m, 1),
             "sector_end_m": round(c.sector_end_m, 1), "optimum_s": round(float(a), 4),
             "recorded_s": round(float(b), 4), "lost_s": round(float(b - a), 4)}
            for c, a, b in zip(cs, ref_s, rec_s, strict=True)]
    return Comparison(track, vehicle, reference, optimum, rec_lap, rows, rec, smooth,
                      optimized, driven)
