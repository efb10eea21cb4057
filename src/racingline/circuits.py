"""Built-in tracks, defined here by geometry (no copied data), so the main job needs no file.

- "oval": two 400 m straights joined by two 80 m-radius half circles, 14 m wide;
- "club": a 3 km road course, a periodic cubic spline through hand-placed control points with
  a long straight, a hairpin, fast sweepers and a chicane, 12 m wide (11 m in the chicane).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline

from .errors import InputError
from .track import Track, load_track

BUILTIN = ("club", "oval")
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


def builtin_track(name: str) -> Track:
    """A built-in track by name ('club', 'oval')."""
    if name not in _MAKERS:
        raise InputError(f"unknown built-in track '{name}' (built-ins: {', '.join(BUILTIN)})")
    return _MAKERS[name]()


def resolve_track(spec: str | Path | Track, *, spacing_m: float | None = None,
                  closed: bool = True) -> Track:
    """A Track from a built-in name, a CSV path or a Track; resampled if spacing_m is given."""
    if isinstance(spec, Track):
        track = spec
    elif isinstance(spec, str) and spec in _MAKERS:
        if not closed:
            raise InputError(f"built-in track '{spec}' is a closed loop; an open stage needs a "
                             "track CSV")
        track = builtin_track(spec)
    else:
        path = Path(spec)
        if not path.exists() and path.suffix.lower() != ".csv":
            raise InputError(f"unknown track '{spec}': not a built-in ({', '.join(BUILTIN)}) "
                             "nor a CSV file")
        track = load_track(path, closed=closed)
    return track.resample(spacing_m) if spacing_m is not None else track
