"""Line files: reading a line's points (ours, or the TUM database's `x_m,y_m` racelines) and
checking that a line is one of the track it is used on.

A line of another track, or one far off this track, gives a lap time (or a drive) of nothing
the user meant; `check_on_track` turns it into a one-line error that names the file. The rule:
every point lies within the track's edge plus a tolerance (`EDGE_TOLERANCE_M` plus
`EDGE_TOLERANCE_WIDTHS` of the local width: kerbs, a car's centre a little past the edge, the
chords of a coarser or finer polyline), and the line runs the whole track: projected onto the
centre line, its segments leave no stretch longer than `GAP_M` uncovered.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from .csvfile import read_table
from .errors import InputError
from .laptime import as_points
from .track import Track

LINE_COLUMNS = ("s_m", "x_m", "y_m", "offset_m", "curvature_1pm", "v_mps", "t_s")
#: how far past the track's edge a point may lie: this many metres plus a fraction of the
#: track's width there
EDGE_TOLERANCE_M = 1.0
EDGE_TOLERANCE_WIDTHS = 0.25
#: the longest stretch of the track (m) the line may leave uncovered
GAP_M = 25.0


def load_line(path: str | Path, closed: bool = True, track: Track | None = None) -> np.ndarray:
    """The (m, 2) points of a line CSV with columns x_m, y_m (others of line.csv ignored);
    with `track`, an InputError naming the file (and its line) unless the line is one of that
    track (check_on_track)."""
    rows: list[int] = []
    cols = read_table(path, required=("x_m", "y_m"),
                      ignored=tuple(c for c in LINE_COLUMNS if c not in ("x_m", "y_m")),
                      headerless={2: ("x_m", "y_m")}, what="line file", line_numbers=rows)
    xy = np.column_stack([cols["x_m"], cols["y_m"]])
    if closed and len(xy) > 3 and np.array_equal(xy[0], xy[-1]):
        xy = xy[:-1]  # a loop closed by repeating its first point
    try:
        points = as_points(xy, closed=closed, what=str(path))
    except InputError as err:
        raise InputError(str(err).replace("point", "data row")) from None
    if track is not None:
        check_on_track(track, points, str(path), closed=closed, rows=rows)
    return points


def project_points(track: Track, points: np.ndarray, k: int = 8
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For each point, its nearest point on the track's centre polyline (among the segments
    next to its `k` nearest vertices): the station there (m along the centre line), the
    distance past the track's edge on the point's side (m, negative inside) and the track's
    width there (m)."""
    pts = np.asarray(points, dtype=np.float64)
    n = track.n
    xy = track.xy
    _, near = cKDTree(xy).query(pts, k=min(k, n))
    near = near.reshape(len(pts), -1)
    cand = np.concatenate([near, near - 1], axis=1)
    cand = cand % n if track.closed else np.clip(cand, 0, n - 2)
    a = xy[cand]
    d = xy[(cand + 1) % n] - a
    p = pts[:, None, :] - a
    l2 = np.einsum("ijk,ijk->ij", d, d)
    f = np.clip(np.einsum("ijk,ijk->ij", p, d) / l2, 0.0, 1.0)
    e = p - f[..., None] * d
    dist = np.hypot(e[..., 0], e[..., 1])
    j = np.argmin(dist, axis=1)
    r = np.arange(len(pts))
    seg, f, dist = cand[r, j], f[r, j], dist[r, j]
    left = d[r, j, 0] * p[r, j, 1] - d[r, j, 1] * p[r, j, 0] > 0.0
    nxt = (seg + 1) % n

    def at(w: np.ndarray) -> np.ndarray:
        return w[seg] * (1.0 - f) + w[nxt] * f

    wl, wr = at(track.width_left_m), at(track.width_right_m)
    station = track.s_m[seg] + f * np.sqrt(l2[r, j])
    return station, dist - np.where(left, wl, wr), wl + wr


def _uncovered(track: Track, station: np.ndarray, closed: bool) -> tuple[float, float, float]:
    """The longest stretch of the track (length, start, end in m) that no segment of the line
    (between consecutive points' stations, the shorter way round a loop) covers."""
    length = track.length_m if track.closed else float(track.s_m[-1])
    a = station
    b = np.roll(station, -1) if closed else station[1:]
    a = a if closed else a[:-1]
    ds = b - a
    if track.closed:
        ds = (ds + length / 2.0) % length - length / 2.0  # the shorter way round
    lo = np.minimum(a, a + ds)
    hi = np.maximum(a, a + ds)
    if track.closed:  # intervals on [0, 2 L): those past L also cover their part from 0
        shift = np.floor(lo / length) * length
        lo, hi = lo - shift, hi - shift
        over = hi > length
        lo = np.concatenate([lo, np.zeros(int(over.sum()))])
        hi = np.concatenate([hi, hi[over] - length])
    order = np.argsort(lo)
    lo, hi = lo[order], np.maximum.accumulate(hi[order])
    # the gaps between the covered intervals, and before the first and after the last
    starts = np.concatenate([[0.0], hi])
    ends = np.concatenate([lo, [length]])
    gap = ends - starts
    if track.closed:  # the stretch round the start/finish line is one gap
        gap[0] += gap[-1]
        gap[-1] = 0.0
    k = int(np.argmax(gap))
    start = starts[-1] if k == 0 and track.closed else starts[k]
    return float(gap[k]), float(start), float(ends[k])


def _densified(points: np.ndarray, closed: bool, step_m: float = 5.0
               ) -> tuple[np.ndarray, np.ndarray]:
    """The line with points added along its segments (at most `step_m` apart, or 20000 in
    all), and where each lies: its segment's first vertex plus the fraction along it (a whole
    number for the line's own points)."""
    pts = points
    nxt = np.roll(pts, -1, axis=0) if closed else pts[1:]
    seg = nxt - (pts if closed else pts[:-1])
    lengths = np.hypot(seg[:, 0], seg[:, 1])
    step = max(step_m, float(lengths.sum()) / 20000.0)
    pieces = np.maximum(1, np.ceil(lengths / step).astype(np.int64))
    owner = np.repeat(np.arange(len(seg)), pieces)
    first = np.concatenate([[0], np.cumsum(pieces)[:-1]])
    frac = (np.arange(int(pieces.sum())) - np.repeat(first, pieces)) / np.repeat(pieces, pieces)
    dense = pts[owner] + frac[:, None] * seg[owner]
    if not closed:  # the last point ends the last segment
        dense = np.vstack([dense, pts[-1:]])
        owner = np.append(owner, len(pts) - 1)
        frac = np.append(frac, 0.0)
    return dense, owner + frac


def check_on_track(track: Track, points: np.ndarray, what: str, *, closed: bool = True,
                   rows: list[int] | None = None) -> None:
    """An InputError naming `what` (and the file's line, from `rows`) unless the line is one of
    `track`: each point, and each point along its segments every 5 m, within the edge plus
    the tolerance, and the whole track covered (see the module's docstring)."""
    pts = np.asarray(points, dtype=np.float64)
    dense, where = _densified(pts, closed)
    station, past, width = project_points(track, dense)
    allowed = EDGE_TOLERANCE_M + EDGE_TOLERANCE_WIDTHS * width
    bad = np.flatnonzero(past > allowed)
    if len(bad):
        k = int(bad[np.argmax(past[bad])])
        i = int(where[k])
        j = (i + 1) % len(pts)
        if rows is not None and len(rows) >= len(pts):
            at = f"{what}:{rows[i]}" if where[k] == i else \
                f"{what}: between lines {rows[i]} and {rows[j]}"
        else:
            at = f"{what}: point {i + 1}" if where[k] == i else \
                f"{what}: between points {i + 1} and {j + 1}"
        raise InputError(f"{at}: {past[k]:.1f} m past the edge of track {track.name} (at "
                         f"s = {station[k]:.0f} m): not a line of this track")
    gap, a, b = _uncovered(track, station, closed)
    if gap > GAP_M:
        raise InputError(f"{what}: does not run the whole of track {track.name} (nothing "
                         f"from s = {a:.0f} to {b:.0f} m): not a line of this track")
