"""Built-in tracks by name, so that a user needs no file to start: two made here by geometry and
the real circuits of the data sets bundled in `racingline/data/` (their licences and sources in
`racingline/data/NOTICE`).

- "oval": two 400 m straights joined by two 80 m-radius half circles, 14 m wide;
- "club": a 3 km road course, a periodic cubic spline through hand-placed control points with
  a long straight, a hairpin, fast sweepers and a chicane, 12 m wide (11 m in the chicane);
- the 13 circuits of the TUM racetrack database (Austin ... Zandvoort), as the database has
  them (LGPL-3.0);
- "LVMS" (Las Vegas Motor Speedway, banked) and "MountPanorama" (Bathurst, 3-D boundaries) of
  TUM's online_3D_racing_line_planning (LGPL-3.0).

Names are case-insensitive; a file that exists wins over a name.
"""

from __future__ import annotations

import difflib
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline

from .errors import InputError
from .track import Track, load_track

#: the bundled data sets (their LICENSE files beside them, NOTICE names them)
DATA = Path(__file__).resolve().parent / "data"
TUM_DATABASE = DATA / "tum-racetrack-database"
TUM_3D = DATA / "tum-3d"
#: where each built-in comes from, as `builtin_tracks` lists it
SOURCES = {"geometry": "racingline (made by geometry)",
           "tum-racetrack-database": "TUM racetrack-database (LGPL-3.0)",
           "tum-3d": "TUM online_3D_racing_line_planning (LGPL-3.0)"}
#: each bundled built-in's file, relative to DATA
_FILES = {
    **{name: f"tum-racetrack-database/tracks/{name}.csv" for name in (
        "Austin", "BrandsHatch", "Budapest", "Catalunya", "Hockenheim", "IMS", "Melbourne",
        "Monza", "Norisring", "Silverstone", "Spa", "Suzuka", "Zandvoort")},
    "LVMS": "tum-3d/LVMS_2d_centerline_banking.csv",
    "MountPanorama": "tum-3d/mount_panorama_bounds_3d.csv",
}
GEOMETRIC = ("club", "oval")
BUILTIN = (*GEOMETRIC, *_FILES)
DEFAULT_TRACK = "club"

# control points of "club" (m), in driving order (counter-clockwise overall)
_CLUB = np.array([
    [0, 0], [250, 0], [500, 0], [640, 30], [700, 140], [640, 250], [520, 280],
    [430, 350], [440, 470], [360, 560], [230, 540], [180, 440], [90, 400],
    [20, 470], [-90, 500], [-170, 420], [-160, 300], [-230, 230], [-240, 110],
    [-160, 20],
], dtype=float)


def _oval(spacing_m: float = 5.0) -> Track:
    straight, radius, width = 400.0, 80.0, 14.0
    n_s = int(round(straight / spacing_m))
    n_c = int(round(np.pi * radius / spacing_m))
    pts = []
    for k in range(n_s):  # bottom straight, left to right
        pts.append((-straight / 2 + k * straight / n_s, -radius))
    for k in range(n_c):  # right half circle
        a = -np.pi / 2 + k * np.pi / n_c
        pts.append((straight / 2 + radius * np.cos(a), radius * np.sin(a)))
    for k in range(n_s):  # top straight, right to left
        pts.append((straight / 2 - k * straight / n_s, radius))
    for k in range(n_c):  # left half circle
        a = np.pi / 2 + k * np.pi / n_c
        pts.append((-straight / 2 + radius * np.cos(a), radius * np.sin(a)))
    xy = np.array(pts)
    half = np.full(len(xy), width / 2)
    return Track("oval", xy, half, half.copy())


def _club(spacing_m: float = 5.0) -> Track:
    ctrl = np.vstack([_CLUB, _CLUB[:1]])
    chord = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(ctrl, axis=0).T))])
    spline = CubicSpline(chord, ctrl, bc_type="periodic")
    fine = np.linspace(0.0, chord[-1], 20001)
    fxy = spline(fine)
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(fxy, axis=0).T))])
    count = int(round(arc[-1] / spacing_m))
    u = np.interp(np.linspace(0.0, arc[-1], count, endpoint=False), arc, fine)
    xy = spline(u)
    # 12 m wide, narrowing to 11 m through the chicane after the hairpin
    frac = u / chord[-1]
    width = 12.0 - 1.0 * np.exp(-(((frac - 0.62) / 0.04) ** 2))
    half = width / 2
    return Track("club", xy, half, half.copy())


_MAKERS = {"club": _club, "oval": _oval}
_BY_LOWER = {name.lower(): name for name in BUILTIN}


@dataclass(frozen=True)
class BuiltinTrack:
    """One built-in track as `racingline tracks` lists it."""

    name: str
    length_m: float  # of the centre line, the closing segment included
    mean_width_m: float  # the mean of the widths at its points
    source: str  # where it comes from (SOURCES)
    is_3d: bool  # heights or banking

    def to_dict(self) -> dict:
        return asdict(self)


def builtin_name(name: str) -> str | None:
    """The built-in's own spelling of `name` (any case: 'spa' -> 'Spa'), or None."""
    return _BY_LOWER.get(name.lower())


def builtin_file(name: str) -> Path | None:
    """The bundled file a built-in is read from (None for one made by geometry)."""
    found = _known(name)
    return DATA / _FILES[found] if found in _FILES else None


def builtin_track(name: str) -> Track:
    """A built-in track by name, in any case ('club', 'oval', 'Spa', 'LVMS', ...: BUILTIN)."""
    found = _known(name)
    return _MAKERS[found]() if found in _MAKERS else load_track(DATA / _FILES[found], name=found)


def builtin_tracks() -> list[BuiltinTrack]:
    """Every built-in track (BUILTIN's order) with its length, mean width and source."""
    out = []
    for name in BUILTIN:
        track = builtin_track(name)
        where = "geometry" if name in _MAKERS else _FILES[name].split("/")[0]
        out.append(BuiltinTrack(name, track.length_m, float(track.width_m.mean()),
                                SOURCES[where], track.is_3d))
    return out


def _known(name: str) -> str:
    """The built-in's own spelling of `name`, or the InputError of an unknown one."""
    found = builtin_name(name)
    if found is None:
        raise InputError(f"unknown built-in track '{name}'{_nearest(name)}")
    return found


def _nearest(spec: str) -> str:
    """The end of an unknown name's one-line error: the nearest built-in where one is close,
    else all of them."""
    near = difflib.get_close_matches(spec.lower(), list(_BY_LOWER), n=1)
    if near:
        return f"; did you mean '{_BY_LOWER[near[0]]}'? (`racingline tracks` lists the built-ins)"
    return f" (built-ins: {', '.join(BUILTIN)})"


def resolve_track(spec: str | Path | Track, *, spacing_m: float | None = None,
                  closed: bool = True) -> Track:
    """A Track from a built-in name, a CSV path or a Track; resampled if spacing_m is given."""
    name = builtin_name(spec) if isinstance(spec, str) else None
    if isinstance(spec, Track):
        track = spec
    elif name is not None and not Path(spec).is_file():  # a file of that name wins
        if not closed:
            raise InputError(f"built-in track '{name}' is a closed loop; an open stage needs a "
                             "track CSV")
        track = builtin_track(name)
    else:
        path = Path(spec)
        if not path.exists() and path.suffix.lower() != ".csv":
            raise InputError(f"unknown track '{spec}': not a built-in nor a CSV file"
                             f"{_nearest(spec)}")
        track = load_track(path, closed=closed)
    return track.resample(spacing_m) if spacing_m is not None else track
