"""Lines, drives and recorded laps on one footing: each is projected onto the track's centre
line and timed at the track's own stations, so that any two can be compared by distance, and the
lap is cut into corners (sectors) where time is won or lost.

A data logger aligns laps the same way: by distance along the track, from the start/finish line.
The projection walks along the path (each point searched near the last one's station), so a
track that passes near itself (Suzuka's crossover) does not make a lap jump between its parts.
Written with numpy and scipy's filters; no library projects a path onto a polyline this way.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import gaussian_filter1d
from scipy.spatial import cKDTree

from ..errors import InputError
from ..track import Track, loop_curvature


@dataclass(frozen=True, eq=False)
class LapTiming:
    """One lap on the track's stations: `t_s[i]`, the time at station i (track vertex i) from
    the start/finish line (t_s[0] = 0), and `lap_time_s`; `v_mps[i]` the speed there and
    `s_path_m[i]` the path's own unwrapped arc length (project_path's) at it, to read any
    other channel of the path at the stations (`at_stations`)."""

    t_s: np.ndarray
    v_mps: np.ndarray
    lap_time_s: float
    s_path_m: np.ndarray

    def at_stations(self, s_m: np.ndarray, values: np.ndarray) -> np.ndarray:
        """A channel of the path (`values` at its unwrapped arc lengths `s_m`) at the
        stations."""
        return np.interp(self.s_path_m, np.maximum.accumulate(s_m), values)


@dataclass(frozen=True)
class Corner:
    """A corner of the track: where its centre line turns (s_start_m..s_end_m, its tightest
    point at s_apex_m, turning `direction` 'left' or 'right'), and the sector that holds it,
    from the start of its braking zone to the next one's (sector_start_m..sector_end_m)."""

    name: str
    s_start_m: float
    s_apex_m: float
    s_end_m: float
    direction: str
    sector_start_m: float
    sector_end_m: float


def project_path(track: Track, xy: np.ndarray, window: int = 40
                 ) -> tuple[np.ndarray, np.ndarray]:
    """The unwrapped arc length along the track's centre line (m, the start/finish line at
    0 and a lap later at `track.length_m`) of each point of a path driven in the track's
    direction, and its offset from the centre line (m, left positive); each point is searched
    among the `window` segments around the last one's."""
    xy = np.asarray(xy, dtype=np.float64)
    pts = track.xy
    n = track.n
    nxt = np.roll(pts, -1, axis=0)
    seg = nxt - pts
    l2 = np.einsum("ij,ij->i", seg, seg)
    s0 = track.s_m
    length = track.length_m
    tree = cKDTree(pts)
    out = np.empty(len(xy))
    lat = np.empty(len(xy))
    idx = int(tree.query(xy[0])[1])
    cand_back = max(3, window // 4)
    laps = 0.0
    prev = None
    for k, q in enumerate(xy):
        cand = (idx + np.arange(-cand_back, window)) % n
        d = q - pts[cand]
        f = np.clip(np.einsum("ij,ij->i", d, seg[cand]) / l2[cand], 0.0, 1.0)
        e = d - f[:, None] * seg[cand]
        j = int(np.argmin(np.einsum("ij,ij->i", e, e)))
        idx = int(cand[j])
        s = s0[idx] + f[j] * np.sqrt(l2[idx])
        cr = seg[idx, 0] * d[j, 1] - seg[idx, 1] * d[j, 0]
        lat[k] = float(np.copysign(np.sqrt(e[j] @ e[j]), cr))
        if prev is not None:
            if s - prev < -0.5 * length:
                laps += length
            elif s - prev > 0.5 * length:
                laps -= length
        prev = s
        out[k] = s + laps
    return out, lat


def lap_timing(track: Track, s_m: np.ndarray, t_s: np.ndarray, v_mps: np.ndarray,
               what: str = "lap", periodic: bool = False) -> LapTiming:
    """Time one lap at the track's stations from a path's unwrapped arc length `s_m` (see
    project_path), its times and speeds: the first full lap of track distance it covers,
    rotated to start at the start/finish line. A path up to 3 stations short of a full lap is
    completed at its end speed (a lap recorded from line to line stops just short of it).
    periodic: the path is a closed loop whose last point is its first a lap later (an
    optimized line); it is repeated, so that where it starts does not matter."""
    s = np.maximum.accumulate(np.asarray(s_m, dtype=np.float64))
    t = np.asarray(t_s, dtype=np.float64)
    v = np.asarray(v_mps, dtype=np.float64)
    if periodic:
        s = np.concatenate([s, s[1:] + (s[-1] - s[0])])
        t = np.concatenate([t, t[1:] + (t[-1] - t[0])])
        v = np.concatenate([v, v[1:]])
    length = track.length_m
    st = track.s_m
    n = track.n
    spacing = length / n
    span = s[-1] - s[0]
    if not periodic and span < length - 3.0 * spacing:
        raise InputError(f"{what}: covers {span:.0f} m of the track, less than one lap "
                         f"({length:.0f} m)")
    # the track's stations (vertices) over the laps the path can reach, unwrapped like it
    s_lo, s_hi = s[0], s[-1]
    first = np.floor(s_lo / length)
    stations = np.concatenate([st + (first + m) * length for m in range(3)])
    start = int(np.searchsorted(stations, s_lo - 1e-9))
    begin = start + (-start) % n  # start at the start/finish line if a lap from it fits
    if stations[begin + n] > s_hi + 1e-9:
        begin = start
    # a path a little short of a lap is extended (a few metres at most) at the rate its
    # station grows over its last step (a recording's positions come smoothed): not at the
    # car's speed, which is faster or slower than the station's wherever the path runs off
    # the centre line (4 ms on a 5 m extension of club's line at an exit)
    pad = max(0.0, stations[begin + n] - s_hi) + spacing
    rate = (s_hi - s[-2]) / (t[-1] - t[-2]) if t[-1] > t[-2] else 0.0
    s = np.concatenate([s, [s_hi + pad]])
    t = np.concatenate([t, [t[-1] + pad / max(rate, 0.5)]])
    v = np.concatenate([v, [max(float(np.mean(v[-5:])), 0.5)]])
    sel = stations[begin:begin + n + 1]
    ts = np.interp(sel, s, t)
    vs = np.interp(sel[:-1], s, v)
    dt = np.diff(ts)
    if (dt <= 0).any():
        raise InputError(f"{what}: does not move forward along the track everywhere")
    # rotate so that station 0 (the start/finish line) comes first
    order = (np.arange(n) + begin) % n
    dts = np.empty(n)
    vv = np.empty(n)
    dts[order] = dt
    vv[order] = vs
    sp = np.empty(n)
    sp[order] = sel[:-1]
    tt = np.concatenate([[0.0], np.cumsum(dts)[:-1]])
    return LapTiming(tt, vv, float(dts.sum()), sp)


def corners(track: Track, v_mps: np.ndarray | None = None, min_turn_deg: float = 20.0,
            max_radius_m: float = 300.0, smooth_m: float = 15.0) -> list[Corner]:
    """The corners of a closed track: stretches of its centre line (smoothed over `smooth_m`)
    tighter than `max_radius_m` that turn it by at least `min_turn_deg`, in order from the
    start/finish line and named T1, T2, ...; each corner's sector runs from the top speed
    before it to the top speed after it on a reference lap (`v_mps` at the track's stations:
    the braking into the corner, the corner and the exit onto the next straight, as lap
    analysis counts a corner), or without one from the middle of the straight before it to
    the middle of the one after it."""
    n = track.n
    ds = track.length_m / n
    kap = loop_curvature(track.xy)
    kap = gaussian_filter1d(kap, smooth_m / ds, mode="wrap")
    hot = np.abs(kap) > 1.0 / max_radius_m
    if hot.all() or not hot.any():
        return []
    # runs of `hot` vertices on the loop, starting after a cold one
    shift = int(np.argmin(hot))
    runs, cur = [], None
    for k in range(n):
        i = (shift + k) % n
        if hot[i] and cur is None:
            cur = [k, k]
        elif hot[i]:
            cur[1] = k
        elif cur is not None:
            runs.append(cur)
            cur = None
    if cur is not None:
        runs.append(cur)
    found = []
    for a, b in runs:
        idx = (shift + np.arange(a, b + 1)) % n
        turn = float(np.sum(kap[idx]) * ds)
        if abs(np.degrees(turn)) < min_turn_deg:
            continue
        apex = int(idx[np.argmax(np.abs(kap[idx]))])
        found.append((int(idx[0]), apex, int(idx[-1]), "left" if turn > 0 else "right"))
    if not found:
        return []
    s = track.s_m
    length = track.length_m
    found.sort(key=lambda c: s[c[1]])

    def mid(end_i: int, start_j: int) -> float:
        if v_mps is not None:  # the top speed between the two corners
            gap = (end_i + np.arange((start_j - end_i) % n + 1)) % n
            return float(s[gap[int(np.argmax(np.asarray(v_mps)[gap]))]])
        a, b = s[end_i], s[start_j]
        if b < a:
            b += length
        return ((a + b) / 2.0) % length

    out = []
    m = len(found)
    for k, (i0, ia, i1, dirn) in enumerate(found):
        before = found[k - 1]
        after = found[(k + 1) % m]
        out.append(Corner(f"T{k + 1}", float(s[i0]), float(s[ia]), float(s[i1]), dirn,
                          mid(before[2], i0) if m > 1 else 0.0,
                          mid(i1, after[0]) if m > 1 else length))
    return out


def sector_times(timing: LapTiming, track: Track, sectors: list[Corner]) -> np.ndarray:
    """The time (s) a lap spends in each corner's sector."""
    length = track.length_m
    t_end = np.append(timing.t_s, timing.lap_time_s)
    s_end = np.append(track.s_m, length)

    def at(s: float) -> float:
        return float(np.interp(s % length, s_end, t_end))

    out = []
    for c in sectors:
        a, b = at(c.sector_start_m), at(c.sector_end_m)
        out.append(b - a if b >= a else b + timing.lap_time_s - a)
    return np.asarray(out)
