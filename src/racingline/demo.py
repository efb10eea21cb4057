"""A recorded lap to try `racingline compare` with, made by the simulator: the drive of a line
that leaves the optimum in chosen corners (there it follows the centre line), written as GPX with
GPS noise, with the track's centre line as GPX for `racingline track from-gps`.

    python -m racingline.demo OUT_DIR [--track club] [--car gt] [--corners T2,T5]

The tests use the same recording: `compare` must name exactly the changed corners as the ones
where the lap loses most.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from .circuits import resolve_track
from .errors import InputError
from .gps import GeoOrigin, write_gpx
from .laptime import lap_time
from .report.timing import corners
from .sim import drive, margin_line
from .track import offsets_from_line
from .vehicle import resolve_vehicle

#: where the demo's GPS coordinates are (Ljubljana, where the thesis was written)
ORIGIN = GeoOrigin(46.05, 14.47)


def write_demo_recording(folder: str | Path, track: str = "club", car: str = "gt",
                         corner_names: tuple[str, ...] = ("T2", "T5"), noise_m: float = 0.7,
                         rate_hz: float = 10.0, seed: int = 7) -> list[float]:
    """Write `folder/recorded.gpx` (the drive's second lap at `rate_hz` with `noise_m` of
    Gaussian noise) and `folder/centre.gpx` (the centre line, 0.3 m of noise). Returns the
    middle of each changed corner's sector (m from the start/finish line)."""
    tr = resolve_track(track)
    vehicle = resolve_vehicle(car)
    opt = margin_line(tr, vehicle)
    cs = {c.name: c for c in corners(tr, lap_time(opt, vehicle).v_mps[:tr.n])}
    off = offsets_from_line(tr, opt)
    s = tr.s_m
    w = np.zeros(tr.n)
    middles = []
    for name in corner_names:
        if name not in cs:
            raise InputError(f"--corners: no corner {name} on {tr.name} (it has "
                             f"{', '.join(cs)})")
        c = cs[name]
        start, end = c.sector_start_m, c.sector_end_m
        if end < start:
            raise InputError(f"--corners: {name} spans the start/finish line; choose another")
        x = np.clip(np.minimum(s - start, end - s) / 60.0, 0.0, 1.0)
        w = np.maximum(w, 0.5 - 0.5 * np.cos(np.pi * x))
        middles.append((start + end) / 2.0)
    result = drive(tr, vehicle, tr.points(off * (1.0 - w)), laps=2)
    if not result.completed:
        raise InputError(f"the demo drive did not complete ({result.status})")
    tele = result.telemetry
    rows = np.flatnonzero(tele["lap"] == 1)
    rows = rows[::max(1, int(round(1.0 / (rate_hz * 0.01))))]
    rng = np.random.default_rng(seed)
    xy = np.column_stack([tele["x_m"][rows], tele["y_m"][rows]])
    xy = xy + rng.normal(0.0, noise_m, xy.shape)
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    write_gpx(folder / "recorded.gpx", xy, tele["t_s"][rows] - tele["t_s"][rows[0]], ORIGIN,
              name="demo lap")
    write_gpx(folder / "centre.gpx", tr.xy + rng.normal(0.0, 0.3, tr.xy.shape), None, ORIGIN,
              name=f"{tr.name} centre line")
    return middles


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m racingline.demo", description=__doc__
                                 .splitlines()[0])
    ap.add_argument("out", help="folder for recorded.gpx and centre.gpx")
    ap.add_argument("--track", default="club")
    ap.add_argument("--car", default="gt")
    ap.add_argument("--corners", default="T2,T5", help="corners where the lap leaves the line")
    args = ap.parse_args(argv)
    try:
        write_demo_recording(args.out, args.track, args.car, tuple(args.corners.split(",")))
    except InputError as err:
        print(f"racingline.demo: error: {err}", file=sys.stderr)
        return 2
    out = Path(args.out)
    print(f"wrote {out / 'recorded.gpx'} and {out / 'centre.gpx'}; then:\n"
          f"  racingline track from-gps {out / 'centre.gpx'} --width-m 12 --out "
          f"{out / 'track.csv'}\n"
          f"  racingline compare {out / 'track.csv'} {out / 'recorded.gpx'} --car {args.car} "
          f"--reference drive --out {out / 'compare'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
