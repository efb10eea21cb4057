"""Recorded laps and tracks from GPS: GPX (read and written with gpxpy) or CSV (`lat,lon,t` or
`x_m,y_m,t_s`), projected to metres with pyproj.

The projection is a transverse Mercator centred on the track (`GeoOrigin`): over a circuit's few
kilometres its scale error is below 1e-6, so distances and speeds in metres are true. A track
built from GPS (`track_from_gps`) keeps its origin in a sidecar `NAME.geo.json` beside its CSV, so
that a lap recorded later in latitude and longitude lands on the same metres.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from pathlib import Path

import numpy as np
from scipy.ndimage import gaussian_filter1d

from .csvfile import read_table
from .errors import InputError
from .track import Track


@dataclass(frozen=True)
class GeoOrigin:
    """The centre of a local transverse Mercator projection (WGS 84), degrees."""

    lat_deg: float
    lon_deg: float

    def __post_init__(self) -> None:
        if not (-90.0 < self.lat_deg < 90.0 and -180.0 <= self.lon_deg <= 180.0):
            raise InputError(f"geo origin ({self.lat_deg}, {self.lon_deg}) is not a latitude "
                             "and longitude")

    @property
    def proj(self) -> str:
        return (f"+proj=tmerc +lat_0={self.lat_deg!r} +lon_0={self.lon_deg!r} +k=1 +x_0=0 "
                "+y_0=0 +ellps=WGS84 +units=m +no_defs")

    def _transformer(self, inverse: bool = False):
        from pyproj import Transformer

        a, b = "EPSG:4326", self.proj
        return Transformer.from_crs(b, a, always_xy=True) if inverse else \
            Transformer.from_crs(a, b, always_xy=True)

    def to_xy(self, lat: np.ndarray, lon: np.ndarray) -> np.ndarray:
        x, y = self._transformer().transform(np.asarray(lon), np.asarray(lat))
        return np.column_stack([x, y])

    def to_latlon(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        lon, lat = self._transformer(inverse=True).transform(xy[:, 0], xy[:, 1])
        return np.asarray(lat), np.asarray(lon)


@dataclass(frozen=True, eq=False)
class Recording:
    """A recorded path: points in metres, times from its first point (s; None if the file had
    none), and its latitude/longitude if it had them."""

    xy: np.ndarray
    t_s: np.ndarray | None
    latlon: np.ndarray | None
    source: str


def _read_gpx(path: Path) -> tuple[np.ndarray, np.ndarray | None]:
    import gpxpy
    import gpxpy.gpx

    try:
        with path.open(encoding="utf-8") as f:
            gpx = gpxpy.parse(f)
    except (OSError, UnicodeDecodeError) as err:
        raise InputError(f"{path}: cannot read ({err})") from None
    except gpxpy.gpx.GPXException as err:
        raise InputError(f"{path}: not a valid GPX file ({err})") from None
    pts = [p for trk in gpx.tracks for seg in trk.segments for p in seg.points]
    if not pts:
        pts = [p for route in gpx.routes for p in route.points]
    if len(pts) < 4:
        raise InputError(f"{path}: needs at least 4 track points, got {len(pts)}")
    ll = np.array([[p.latitude, p.longitude] for p in pts], dtype=np.float64)
    times = [p.time for p in pts]
    if all(t is not None for t in times):
        t0 = times[0]
        t = np.array([(t - t0).total_seconds() for t in times])
    elif any(t is not None for t in times):
        i = next(i for i, t in enumerate(times) if t is None)
        raise InputError(f"{path}: track point {i + 1} has no time while others do")
    else:
        t = None
    return ll, t


def read_recording(path: str | Path, origin: GeoOrigin | None = None,
                   need_time: bool = True) -> tuple[Recording, GeoOrigin | None]:
    """Read a GPX file or a CSV (`lat,lon,t` in degrees and seconds, or `x_m,y_m,t_s` in the
    track's metres). Latitude/longitude is projected about `origin` (default: the recording's
    own centre, returned with it)."""
    path = Path(path)
    if not path.exists():
        raise InputError(f"{path}: no such recorded lap")
    ll = t = xy = None
    if path.suffix.lower() == ".gpx":
        ll, t = _read_gpx(path)
    else:
        names = ("lat", "lon", "t", "x_m", "y_m", "t_s")
        cols = read_table(path, required=(), optional=names, what="recorded lap")
        if "lat" in cols or "lon" in cols:
            if not ("lat" in cols and "lon" in cols):
                raise InputError(f"{path}: needs both lat and lon columns")
            ll = np.column_stack([cols["lat"], cols["lon"]])
            t = cols.get("t", cols.get("t_s"))
        elif "x_m" in cols and "y_m" in cols:
            xy = np.column_stack([cols["x_m"], cols["y_m"]])
            t = cols.get("t_s", cols.get("t"))
        else:
            raise InputError(f"{path}: needs columns lat,lon,t or x_m,y_m,t_s")
    if ll is not None:
        bad = ~((np.abs(ll[:, 0]) < 90.0) & (np.abs(ll[:, 1]) <= 180.0))
        if bad.any():
            raise InputError(f"{path}: point {int(np.argmax(bad)) + 1} is not a latitude and "
                             "longitude")
        if origin is None:
            origin = GeoOrigin(float(np.mean(ll[:, 0])), float(np.mean(ll[:, 1])))
        xy = origin.to_xy(ll[:, 0], ll[:, 1])
    assert xy is not None
    if len(xy) < 4:
        raise InputError(f"{path}: needs at least 4 points, got {len(xy)}")
    if need_time:
        if t is None:
            raise InputError(f"{path}: the points have no times (a recorded lap needs them)")
        if not (np.diff(t) >= 0).all():
            i = int(np.argmax(np.diff(t) < 0)) + 1
            raise InputError(f"{path}: time goes backwards at point {i + 1}")
        t = np.asarray(t, dtype=np.float64) - float(t[0])
    return Recording(xy, t, ll, str(path)), origin


def track_from_gps(path: str | Path, width_m: float, name: str | None = None,
                   spacing_m: float = 5.0, smooth_m: float = 5.0) -> tuple[Track, GeoOrigin]:
    """A closed track of constant width from a recorded centre line (GPX or CSV): projected,
    smoothed over `smooth_m` (GPS noise), cut where it returns to its start and resampled to
    `spacing_m`. Returns the track and its projection's origin."""
    if not (math.isfinite(width_m) and width_m > 0):
        raise InputError(f"--width-m must be a positive number, got {width_m}")
    rec, origin = read_recording(path, need_time=False)
    xy = rec.xy
    step = np.hypot(*np.diff(xy, axis=0).T)
    keep = np.concatenate([[True], step > 0.05])  # drop repeated fixes
    xy = xy[keep]
    step = np.hypot(*np.diff(xy, axis=0).T)
    total = float(step.sum())
    if total < 100.0:
        raise InputError(f"{path}: the centre line is only {total:.0f} m long")
    # close the loop where the path comes back nearest its start, in its last fifth
    tail = np.arange(int(0.8 * len(xy)), len(xy))
    d0 = np.hypot(*(xy[tail] - xy[0]).T)
    k = int(tail[np.argmin(d0)])
    gap = float(d0.min())
    if gap > max(30.0, 5.0 * float(np.median(step))):
        raise InputError(f"{path}: not a closed loop: it ends {gap:.0f} m from where it starts")
    xy = xy[:k + 1] if gap > 0.0 else xy[:k]
    if np.hypot(*(xy[-1] - xy[0])) == 0.0:
        xy = xy[:-1]
    # smooth on the loop by arc length
    step = np.hypot(*np.diff(np.vstack([xy, xy[:1]]), axis=0).T)
    sigma = smooth_m / max(float(np.median(step)), 1e-3)
    if sigma > 0.3:
        xy = np.column_stack([gaussian_filter1d(xy[:, i], sigma, mode="wrap") for i in (0, 1)])
    half = np.full(len(xy), width_m / 2.0)
    label = name or Path(path).stem
    track = Track(label, xy, half, half.copy(), None, True, str(path)).resample(spacing_m)
    return track, origin


def geo_path(track_csv: str | Path) -> Path:
    """The sidecar of a track CSV that holds its projection's origin."""
    p = Path(track_csv)
    return p.with_name(p.stem + ".geo.json")


def write_geo(track_csv: str | Path, origin: GeoOrigin) -> Path:
    path = geo_path(track_csv)
    path.write_text(json.dumps({"lat_deg": origin.lat_deg, "lon_deg": origin.lon_deg,
                                "proj": origin.proj}, indent=2) + "\n")
    return path


def read_geo(track_csv: str | Path) -> GeoOrigin | None:
    """The origin stored beside a track CSV, or None."""
    path = geo_path(track_csv)
    if not path.exists():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        return GeoOrigin(float(data["lat_deg"]), float(data["lon_deg"]))
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise InputError(f"{path}: not a geo origin file ({err})") from None


def write_gpx(path: str | Path, xy: np.ndarray, t_s: np.ndarray | None, origin: GeoOrigin,
              name: str = "racingline", start: datetime | None = None) -> None:
    """Write a path in metres as a GPX track (latitude/longitude about `origin`, times from
    `start`)."""
    import gpxpy.gpx

    lat, lon = origin.to_latlon(np.asarray(xy, dtype=np.float64))
    gpx = gpxpy.gpx.GPX()
    trk = gpxpy.gpx.GPXTrack(name=name)
    seg = gpxpy.gpx.GPXTrackSegment()
    t0 = start or datetime(2026, 1, 1, tzinfo=UTC)
    for k in range(len(lat)):
        when = None if t_s is None else t0 + timedelta(seconds=float(t_s[k]))
        seg.points.append(gpxpy.gpx.GPXTrackPoint(float(lat[k]), float(lon[k]), time=when))
    trk.segments.append(seg)
    gpx.tracks.append(trk)
    Path(path).write_text(gpx.to_xml(), encoding="utf-8")
