"""Track model (thesis 5.1-5.3): a closed centre polyline with a width on each side.

The line is one offset per vertex along the normal of the thesis's tangent t_i = (a + b) / 2
(5.1), normalised here so that an offset is a distance in metres; positive offsets are to the
left of the direction of travel (5.2). Bounds (5.3) keep the whole car on the track; left and
right widths may differ (the TUM racetrack database's form).

A track may be 3-D: a height `z_m` of the centre line and a banking `banking_rad` (the road's
roll about the direction of travel, positive with the left edge higher) at each vertex, read
from the TUM 3-D forms (`x_m,y_m,w_tr_right_m,w_tr_left_m,banking_rad`, or the boundary pairs
`right_bound_x,...,left_bound_z`). The centre line is its projection on the ground plane and
the widths are along the road surface, as those files give them (`bounds` projects them on
the ground plane); `racingline.road` gives the lap-time models the road's orientation. Without
heights and banking a track is flat, as before.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.spatial import cKDTree

from .csvfile import read_table, write_table
from .errors import InputError

#: a track is taken as a closed loop if its last point is at most this many median spacings
#: from its first
CLOSE_FACTOR = 2.5
#: the steepest banking a track may have (rad): beyond it a file is taken to be in error (the
#: steepest ovals are banked about 36 degrees)
MAX_BANKING_RAD = np.pi / 3.0


@dataclass(frozen=True, eq=False)
class Track:
    """A track: centre points R_i (n, 2) and the width to the right and left of each, in m."""

    name: str
    xy: np.ndarray
    width_right_m: np.ndarray
    width_left_m: np.ndarray
    mu_scale: np.ndarray | None = None  # grip multiplier at each vertex (None: 1 everywhere)
    closed: bool = True
    source: str | None = None  # the file it was read from, for error messages
    source_lines: np.ndarray | None = None  # that file's line number of each vertex
    z_m: np.ndarray | None = None  # the centre line's height at each vertex (None: flat)
    banking_rad: np.ndarray | None = None  # the road's roll, left edge up positive (None: 0)
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        xy = np.ascontiguousarray(self.xy, dtype=np.float64)
        n = len(xy)
        if xy.ndim != 2 or xy.shape[1] != 2 or n < 4:
            raise InputError(f"track '{self.name}': needs an (n >= 4, 2) array of centre points")
        for attr in ("width_right_m", "width_left_m", "mu_scale", "z_m", "banking_rad"):
            value = getattr(self, attr)
            if value is None:
                continue
            arr = np.ascontiguousarray(value, dtype=np.float64)
            if arr.shape != (n,):
                raise InputError(f"track '{self.name}': {attr} needs {n} values")
            object.__setattr__(self, attr, arr)
        object.__setattr__(self, "xy", xy)
        if not np.isfinite(xy).all():
            raise InputError(f"track '{self.name}': a centre point is not finite")
        if (self.width_right_m < 0).any() or (self.width_left_m < 0).any():
            i = int(np.flatnonzero((self.width_right_m < 0) | (self.width_left_m < 0))[0])
            raise InputError(f"track '{self.name}': negative width at point {i}")
        if self.mu_scale is not None and not (self.mu_scale > 0).all():
            i = int(np.flatnonzero(~(self.mu_scale > 0))[0])
            raise InputError(f"track '{self.name}': mu_scale must be > 0 (point {i})")
        for attr in ("z_m", "banking_rad"):
            value = getattr(self, attr)
            if value is not None and not np.isfinite(value).all():
                i = int(np.flatnonzero(~np.isfinite(value))[0])
                raise InputError(f"track '{self.name}': {attr} is not finite at point {i}")
        if self.banking_rad is not None and (np.abs(self.banking_rad) > MAX_BANKING_RAD).any():
            i = int(np.argmax(np.abs(self.banking_rad)))
            raise InputError(f"track '{self.name}': banking {np.degrees(self.banking_rad[i]):.1f}"
                             f" deg at point {i}, beyond +-{np.degrees(MAX_BANKING_RAD):.0f}")
        seg = np.diff(np.vstack([xy, xy[:1]]) if self.closed else xy, axis=0)
        dup = np.flatnonzero(np.hypot(seg[:, 0], seg[:, 1]) == 0.0)
        if len(dup):
            raise InputError(f"track '{self.name}': points {dup[0]} and {(dup[0] + 1) % n} "
                             "coincide")

    @property
    def n(self) -> int:
        return len(self.xy)

    @property
    def is_3d(self) -> bool:
        """Whether the track has heights or banking (else it is flat)."""
        return self.z_m is not None or self.banking_rad is not None

    @property
    def width_m(self) -> np.ndarray:
        return self.width_right_m + self.width_left_m

    @property
    def segment_lengths_m(self) -> np.ndarray:
        nxt = np.roll(self.xy, -1, axis=0)
        d = np.hypot(*(nxt - self.xy).T)
        return d if self.closed else d[:-1]

    @property
    def length_m(self) -> float:
        """Length of the centre line (the closing segment included on a loop)."""
        return float(self.segment_lengths_m.sum())

    @property
    def s_m(self) -> np.ndarray:
        """Distance along the centre line to each vertex."""
        return np.concatenate([[0.0], np.cumsum(self.segment_lengths_m)[: self.n - 1]])

    @property
    def tangents(self) -> np.ndarray:
        """Unit tangents from t_i = (a_i + b_i) / 2 (5.1), a, b the unit vectors in and out."""
        if "t" not in self._cache:
            xy = self.xy
            a = xy - np.roll(xy, 1, axis=0)
            b = np.roll(xy, -1, axis=0) - xy
            if not self.closed:  # the ends have one neighbour only
                a[0] = b[0]
                b[-1] = a[-1]
            a /= np.hypot(*a.T)[:, None]
            b /= np.hypot(*b.T)[:, None]
            t = (a + b) / 2.0
            norm = np.hypot(*t.T)
            if (norm < 1e-9).any():
                i = int(np.argmin(norm))
                raise InputError(f"track '{self.name}': the centre line turns back on itself "
                                 f"at point {i}")
            self._cache["t"] = t / norm[:, None]
        return self._cache["t"]

    @property
    def normals(self) -> np.ndarray:
        """Unit normals (-t_y, t_x), pointing left of the direction of travel (5.2)."""
        t = self.tangents
        return np.column_stack([-t[:, 1], t[:, 0]])

    def points(self, offsets: np.ndarray) -> np.ndarray:
        """The line's points P_i = R_i + o_i n_i (5.2)."""
        o = np.asarray(offsets, dtype=np.float64)
        return self.xy + o[:, None] * self.normals

    def bounds(self, car_width_m: float) -> tuple[np.ndarray, np.ndarray]:
        """Lowest and highest offset at each vertex that keep the car on the track (5.3); on
        a banked track the widths (and the car's) are along the surface and the offsets in the
        ground plane, cos(banking) of them."""
        lo = -(self.width_right_m - car_width_m / 2.0)
        hi = self.width_left_m - car_width_m / 2.0
        if self.banking_rad is not None:
            across = np.cos(self.banking_rad)
            lo, hi = lo * across, hi * across
        bad = np.flatnonzero(lo > hi)
        if len(bad):
            i = int(bad[0])
            where = (f"{self.source}:{self.source_lines[i]}" if self.source_lines is not None
                     else f"{self.source or 'track ' + repr(self.name)}: vertex {i}")
            raise InputError(f"{where}: the track is {self.width_m[i]:.2f} m wide there "
                             f"(s = {self.s_m[i]:.0f} m), narrower than the car "
                             f"({car_width_m:.2f} m)")
        return lo, hi

    def centerline_offsets(self, car_width_m: float) -> np.ndarray:
        """The centre line (offset 0), moved onto the track where the car would not fit there."""
        lo, hi = self.bounds(car_width_m)
        return np.clip(np.zeros(self.n), lo, hi)

    def flattened(self) -> Track:
        """The same track without its heights and banking (the flat assumption)."""
        return Track(self.name, self.xy, self.width_right_m, self.width_left_m, self.mu_scale,
                     self.closed, self.source, self.source_lines)

    def with_mu_scale(self, mu_scale: np.ndarray | None) -> Track:
        """The same track with another grip multiplier at each vertex (None: 1 everywhere)."""
        return Track(self.name, self.xy, self.width_right_m, self.width_left_m, mu_scale,
                     self.closed, self.source, self.source_lines, self.z_m, self.banking_rad)

    def with_widths(self, width_right_m: np.ndarray, width_left_m: np.ndarray) -> Track:
        """The same centre line with other widths to the right and left of each vertex."""
        return Track(self.name, self.xy, width_right_m, width_left_m, self.mu_scale,
                     self.closed, self.source, self.source_lines, self.z_m, self.banking_rad)

    def mu_scale_at(self, points: np.ndarray) -> np.ndarray | None:
        """The grip multiplier at each of a line's points: its nearest vertex's (None where the
        track has none)."""
        if self.mu_scale is None:
            return None
        return self.mu_scale[cKDTree(self.xy).query(np.asarray(points, dtype=np.float64))[1]]

    def take(self, index: np.ndarray) -> Track:
        """The track through a subset of its vertices (the resolution scheme's simplification)."""
        idx = np.asarray(index)

        def pick(values: np.ndarray | None) -> np.ndarray | None:
            return None if values is None else values[idx]

        return Track(self.name, self.xy[idx], self.width_right_m[idx], self.width_left_m[idx],
                     pick(self.mu_scale), self.closed, self.source, pick(self.source_lines),
                     pick(self.z_m), pick(self.banking_rad))

    def resample(self, spacing_m: float) -> Track:
        """Evenly spaced vertices about `spacing_m` apart, on a cubic spline through the centre
        points (periodic on a loop); widths, grip, heights and banking interpolated
        linearly."""
        if not spacing_m > 0:
            raise InputError(f"spacing_m must be positive, got {spacing_m}")
        xy = self.xy
        closed = self.closed
        pts = np.vstack([xy, xy[:1]]) if closed else xy
        s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
        total = s[-1]
        count = max(4, int(round(total / spacing_m)))
        spline = CubicSpline(s, pts, bc_type="periodic" if closed else "not-a-knot")
        # arc length along the spline itself, then even stations on it
        fine = np.linspace(0.0, total, 20 * count + 1)
        fxy = spline(fine)
        arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(fxy, axis=0).T))])
        if closed:
            stations = np.linspace(0.0, arc[-1], count, endpoint=False)
        else:
            stations = np.linspace(0.0, arc[-1], count)
        u = np.interp(stations, arc, fine)
        new_xy = spline(u)

        def lin(values: np.ndarray | None) -> np.ndarray | None:
            if values is None:
                return None
            vals = np.concatenate([values, values[:1]]) if closed else values
            return np.interp(u, s, vals)

        return Track(self.name, new_xy, lin(self.width_right_m), lin(self.width_left_m),
                     lin(self.mu_scale), closed, self.source, None, lin(self.z_m),
                     lin(self.banking_rad))


def place_stations(track: Track, stations_m: np.ndarray) -> tuple[Track, np.ndarray]:
    """The track with, for each station (distance along the centre line), its nearest vertex
    moved along the centre polyline to exactly that distance (position and widths
    interpolated), and the indices of those vertices. Used for pins: a pinned point is then a
    vertex of the line, so every method passes through it exactly."""
    s = track.s_m
    length = track.length_m
    xy = track.xy.copy()
    right, left = track.width_right_m.copy(), track.width_left_m.copy()
    extra = {k: None if getattr(track, k) is None else getattr(track, k).copy()
             for k in ("mu_scale", "z_m", "banking_rad")}
    loop = (lambda a: np.concatenate([a, a[:1]])) if track.closed else (lambda a: a)
    sx = np.concatenate([s, [length]]) if track.closed else s
    idx = []
    for st in np.asarray(stations_m, dtype=np.float64):
        top = length if track.closed else s[-1]
        if not (0.0 <= st < top or (not track.closed and st == top)):
            raise InputError(f"pin at s = {st:.1f} m: outside the track (0 .. {top:.1f} m)")
        i = int(np.argmin(np.abs(s - st)))
        if track.closed and length - st < abs(s[i] - st):
            i = 0
        if i in idx:
            raise InputError(f"pin at s = {st:.1f} m: two pins on one vertex (s = {s[i]:.1f} m); "
                             "pins must be a point spacing apart")
        nb = [j for j in (i - 1, i + 1) if track.closed or 0 <= j < track.n]
        if any((j % track.n) in idx for j in nb):
            raise InputError(f"pin at s = {st:.1f} m: too close to another pin")
        xy[i] = (np.interp(st, sx, loop(track.xy[:, 0])), np.interp(st, sx, loop(track.xy[:, 1])))
        right[i] = np.interp(st, sx, loop(track.width_right_m))
        left[i] = np.interp(st, sx, loop(track.width_left_m))
        for k, values in extra.items():
            if values is not None:
                values[i] = np.interp(st, sx, loop(getattr(track, k)))
        idx.append(i)
    moved = Track(track.name, xy, right, left, extra["mu_scale"], track.closed, track.source,
                  track.source_lines, extra["z_m"], extra["banking_rad"])
    return moved, np.asarray(idx, dtype=np.int64)


TRACK_COLUMNS = ("x_m", "y_m")
_OPTIONAL = ("w_tr_right_m", "w_tr_left_m", "width_m", "mu_scale", "z_m", "banking_rad")
BOUND_COLUMNS = ("right_bound_x", "right_bound_y", "right_bound_z", "left_bound_x",
                 "left_bound_y", "left_bound_z")


def _first_line(path: Path) -> str:
    """The first non-blank line of a text file ('' where it cannot be read: read_table then
    says why)."""
    try:
        with path.open(encoding="utf-8") as f:
            for line in f:
                if line.strip():
                    return line.strip()
    except (OSError, UnicodeDecodeError):
        pass
    return ""


def load_track(path: str | Path, *, closed: bool = True, name: str | None = None) -> Track:
    """Read a track CSV: the TUM form `x_m,y_m,w_tr_right_m,w_tr_left_m` ('#' header allowed)
    or the thesis's `x_m,y_m,width_m`; an optional `mu_scale` column scales the grip, and
    optional `z_m` (the centre's height) and `banking_rad` (the TUM 3-D form's roll, left edge
    up positive) make it 3-D. A file of boundary pairs `right_bound_x,...,left_bound_z` (the
    TUM 3-D form of Mount Panorama) is read by `load_bounds`."""
    path = Path(path)
    if "right_bound_x" in _first_line(path):
        return load_bounds(path, closed=closed, name=name)
    lines: list[int] = []
    cols = read_table(path, required=TRACK_COLUMNS, optional=_OPTIONAL, what="track file",
                      headerless={4: ("x_m", "y_m", "w_tr_right_m", "w_tr_left_m"),
                                  3: ("x_m", "y_m", "width_m")}, line_numbers=lines)
    rows = np.asarray(lines)
    if "width_m" in cols:
        if "w_tr_right_m" in cols or "w_tr_left_m" in cols:
            raise InputError(f"{path}: give either width_m or w_tr_right_m and w_tr_left_m")
        right = left = cols["width_m"] / 2.0
    elif "w_tr_right_m" in cols and "w_tr_left_m" in cols:
        right, left = cols["w_tr_right_m"], cols["w_tr_left_m"]
    else:
        raise InputError(f"{path}: missing width columns (width_m, or w_tr_right_m and "
                         "w_tr_left_m)")
    for label, w in (("width", right + left), ("w_tr_right_m", right), ("w_tr_left_m", left)):
        if (w < 0).any():
            raise InputError(f"{path}:{rows[int(np.argmax(w < 0))]}: negative {label}")
    xy = np.column_stack([cols["x_m"], cols["y_m"]])
    mu = cols.get("mu_scale")
    if mu is not None and not (mu > 0).all():
        raise InputError(f"{path}:{rows[int(np.argmax(mu <= 0))]}: mu_scale must be > 0")
    return _closed_track(path, name, closed, xy, right, left, rows,
                         {"mu_scale": mu, "z_m": cols.get("z_m"),
                          "banking_rad": cols.get("banking_rad")})


def load_bounds(path: str | Path, *, closed: bool = True, name: str | None = None) -> Track:
    """Read a track of boundary pairs `right_bound_x,right_bound_y,right_bound_z,left_bound_x,
    left_bound_y,left_bound_z` (m; TUM's 3-D form): the centre line midway between each pair,
    each width half the pair's distance on the road surface, the centre's height the pair's
    mean and the banking the roll between them, atan2(z_left - z_right, their distance in the
    ground plane). A pair whose left point is not to the left of the direction of travel is an
    error (the boundaries cross there)."""
    path = Path(path)
    lines: list[int] = []
    cols = read_table(path, required=BOUND_COLUMNS, what="track boundary file",
                      line_numbers=lines)
    rows = np.asarray(lines)
    right = np.column_stack([cols["right_bound_x"], cols["right_bound_y"]])
    left = np.column_stack([cols["left_bound_x"], cols["left_bound_y"]])
    dz = cols["left_bound_z"] - cols["right_bound_z"]
    across = left - right
    ground = np.hypot(*across.T)
    if len(ground) < 4:
        raise InputError(f"{path}: a track needs at least 4 points, got {len(ground)}")
    xy = 0.5 * (right + left)
    # the direction of travel at each row, from its neighbours (a loop wraps round)
    ahead = (np.roll(xy, -1, axis=0) - np.roll(xy, 1, axis=0)) if closed else np.gradient(
        xy, axis=0)
    side = ahead[:, 0] * across[:, 1] - ahead[:, 1] * across[:, 0]
    bad = np.flatnonzero(~(side > 0.0) | (ground == 0.0))
    if len(bad):
        raise InputError(f"{path}:{rows[bad[0]]}: the left and right boundaries cross (the "
                         "left point is not to the left of the direction of travel)")
    half = 0.5 * np.hypot(ground, dz)
    return _closed_track(path, name, closed, xy, half, half.copy(), rows,
                         {"mu_scale": None,
                          "z_m": 0.5 * (cols["right_bound_z"] + cols["left_bound_z"]),
                          "banking_rad": np.arctan2(dz, ground)})


def _closed_track(path: Path, name: str | None, closed: bool, xy: np.ndarray,
                  right: np.ndarray, left: np.ndarray, rows: np.ndarray,
                  extra: dict[str, np.ndarray | None]) -> Track:
    """The checks every track file gets (enough points, no repeated point, a closed loop
    where one is needed, heights that do not jump by more than a step, banking within
    +-MAX_BANKING_RAD: each a one-line error naming the line), then the Track."""
    if len(xy) < 4:
        raise InputError(f"{path}: a track needs at least 4 points, got {len(xy)}")
    step = np.hypot(*np.diff(xy, axis=0).T)
    zero = np.flatnonzero(step == 0.0)
    if len(zero):
        raise InputError(f"{path}:{rows[zero[0] + 1]}: the same point as the line before")
    bank = extra.get("banking_rad")
    if bank is not None and (np.abs(bank) > MAX_BANKING_RAD).any():
        i = int(np.argmax(np.abs(bank) > MAX_BANKING_RAD))
        raise InputError(f"{path}:{rows[i]}: banking_rad {bank[i]:.3f} "
                         f"({np.degrees(bank[i]):.0f} deg) is beyond "
                         f"+-{np.degrees(MAX_BANKING_RAD):.0f} deg")
    z = extra.get("z_m")
    if z is not None:
        jump = np.flatnonzero(np.abs(np.diff(z)) > step)
        if len(jump):
            i = int(jump[0])
            raise InputError(f"{path}:{rows[i + 1]}: the height jumps by "
                             f"{abs(z[i + 1] - z[i]):.2f} m from the line before, more than "
                             f"the {step[i]:.2f} m between them")
    if closed:
        gap = float(np.hypot(*(xy[-1] - xy[0])))
        if gap == 0.0:  # the loop was closed by repeating the first point: drop the copy
            xy, right, left, rows = xy[:-1], right[:-1], left[:-1], rows[:-1]
            extra = {k: None if v is None else v[:-1] for k, v in extra.items()}
        elif gap > CLOSE_FACTOR * float(np.median(step)):
            raise InputError(f"{path}: not a closed loop: the last point is {gap:.1f} m from "
                             f"the first (points are ~{np.median(step):.1f} m apart; --open for "
                             "a point-to-point stage)")
    return Track(name or path.stem, xy, right, left, extra.get("mu_scale"), closed, str(path),
                 rows, extra.get("z_m"), extra.get("banking_rad"))


def loop_curvature(points: np.ndarray) -> np.ndarray:
    """The signed curvature (1/m, left positive) at each vertex of a closed polyline: of the
    circle through it and its two neighbours (Menger curvature)."""
    pts = np.asarray(points, dtype=np.float64)
    prv, nxt = np.roll(pts, 1, axis=0), np.roll(pts, -1, axis=0)
    e1, e2 = pts - prv, nxt - pts
    cross = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    return 2.0 * cross / (np.hypot(*e1.T) * np.hypot(*e2.T) * np.hypot(*(nxt - prv).T))


def write_track(path: str | Path, track: Track) -> None:
    """Write a track CSV in the TUM form `x_m,y_m,w_tr_right_m,w_tr_left_m` (+ `mu_scale`),
    which load_track reads back to the same vertices."""
    cols = {"x_m": track.xy[:, 0], "y_m": track.xy[:, 1], "w_tr_right_m": track.width_right_m,
            "w_tr_left_m": track.width_left_m}
    if track.mu_scale is not None:
        cols["mu_scale"] = track.mu_scale
    if track.z_m is not None:
        cols["z_m"] = track.z_m
    if track.banking_rad is not None:
        cols["banking_rad"] = track.banking_rad
    write_table(path, cols, fmt="%.17g")


def offsets_from_line(track: Track, points: np.ndarray, what: str = "line") -> np.ndarray:
    """The offset at each vertex where the given line (a closed polyline, m points) crosses the
    vertex's normal, the crossing nearest the centre line; not clipped to the bounds."""
    q = np.asarray(points, dtype=np.float64)
    if q.ndim != 2 or q.shape[1] != 2 or len(q) < 3:
        raise InputError(f"{what}: needs an (m >= 3, 2) array of points")
    q1 = np.roll(q, -1, axis=0) if track.closed else q[1:]
    q0 = q if track.closed else q[:-1]
    e = q1 - q0
    nrm = track.normals
    out = np.empty(track.n)
    for a in range(0, track.n, 256):  # chunks keep the (vertices x segments) arrays small
        r = track.xy[a:a + 256, None, :]
        nv = nrm[a:a + 256, None, :]
        w = q0[None, :, :] - r
        det = -nv[..., 0] * e[None, :, 1] + nv[..., 1] * e[None, :, 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            o = (-w[..., 0] * e[None, :, 1] + w[..., 1] * e[None, :, 0]) / det
            u = (nv[..., 0] * w[..., 1] - nv[..., 1] * w[..., 0]) / det
        ok = (np.abs(det) > 1e-12) & (u >= -1e-9) & (u <= 1 + 1e-9)
        o = np.where(ok, o, np.inf)
        best = np.take_along_axis(o, np.argmin(np.abs(o), axis=1)[:, None], axis=1)[:, 0]
        out[a:a + 256] = best
    bad = np.flatnonzero(~np.isfinite(out))
    if len(bad):
        raise InputError(f"{what}: does not cross the track's normal at vertex {bad[0]} "
                         f"(s = {track.s_m[bad[0]]:.0f} m); is it a line on this track?")
    return out
