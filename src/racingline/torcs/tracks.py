"""TORCS tracks as racingline tracks: TORCS builds its track from segments; racingline's robot,
started with RACINGLINE_EXPORT, walks them in rbNewTrack (RtTrackLocal2Global at every metre of
the centre line, the main surface's width, friction and height) and writes them out. The
result is a track CSV with `mu_scale` = the surface's friction coefficient (TORCS multiplies
each tyre's mu by it), so the vehicle's mu is the tyre's, the centre's height `z_m` and the
banking `banking_rad` (a 3-D track, `track.Track`), and beside it the road's heights at
its right and left edges (`track_heights`, for the crests' speed caps, `elevation`: TORCS's
road is flat across between them, so a line's heights follow from its offset).
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from ..csvfile import read_table, write_table
from ..errors import InputError
from ..track import Track, load_track, write_track
from .install import Torcs
from .run import run_race, track_category


def export_track(torcs: Torcs, name: str, refresh: bool = False) -> Track:
    """The TORCS track `name` (e.g. 'g-track-1'), exported once into the cache."""
    track_category(torcs.datadir, name)  # an unknown name is an error here
    out = torcs.cache / "tracks" / f"{name}.csv"
    heights = _heights_path(out)
    if out.exists() and heights.exists() and not refresh:
        cached = load_track(out, name=name)
        if cached.banking_rad is not None:  # else a cache from before the heights: again
            return cached
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="racingline-export-") as tmp:
        raw = Path(tmp) / "raw.csv"
        run_race(torcs, name, "racingline", "car1-trb1", laps=1,
                 env={"RACINGLINE_EXPORT": str(raw)})
        if not raw.exists():
            raise InputError(f"TORCS track '{name}': the robot wrote no export")
        cols = read_table(raw, required=("x_m", "y_m", "w_tr_right_m", "w_tr_left_m",
                                         "friction", "z_m", "z_right_m", "z_left_m"),
                          what="TORCS export")
    xy = np.column_stack([cols["x_m"], cols["y_m"]])
    width = cols["w_tr_right_m"] + cols["w_tr_left_m"]
    # TORCS's road rises linearly across (RtTrackHeightL: z_right + toRight tan(angle)), so its
    # banking is the rise over the width
    track = Track(name, xy, cols["w_tr_right_m"], cols["w_tr_left_m"], cols["friction"], True,
                  f"TORCS track {name}", None, cols["z_m"],
                  np.arctan2(cols["z_left_m"] - cols["z_right_m"], width))
    tmp_out = out.with_suffix(".part")
    write_track(tmp_out, track)
    tmp_z = heights.with_suffix(".part")
    write_table(tmp_z, {"z_right_m": cols["z_right_m"], "z_left_m": cols["z_left_m"]},
                fmt="%.4f")
    tmp_z.replace(heights)
    tmp_out.replace(out)
    return load_track(out, name=name)


def _heights_path(track_csv: Path) -> Path:
    return track_csv.with_name(track_csv.stem + ".z.csv")


def track_heights(torcs: Torcs, name: str) -> np.ndarray:
    """The heights (m) of the road's right and left edges at each centre point of
    `export_track(torcs, name)`, an (n, 2) array (`elevation.line_heights` takes a line's
    from them; a cache from before the edges were exported, `export_track` exports again)."""
    for refresh in (False, True):  # the cache's two files out of step: export again
        track = export_track(torcs, name, refresh=refresh)
        cols = read_table(_heights_path(torcs.cache / "tracks" / f"{name}.csv"),
                          required=("z_right_m", "z_left_m"), what="TORCS track heights")
        if len(cols["z_left_m"]) == track.n:
            return np.column_stack([cols["z_right_m"], cols["z_left_m"]])
    raise InputError(f"TORCS track '{name}': its heights do not match its {track.n} points")
