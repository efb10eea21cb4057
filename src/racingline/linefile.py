"""Line files: reading a line's points (ours, or the TUM database's `x_m,y_m` racelines) and
writing an optimized line with its speed profile."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .csvfile import read_table, write_table
from .errors import InputError
from .laptime import LapResult, as_points

LINE_COLUMNS = ("s_m", "x_m", "y_m", "offset_m", "curvature_1pm", "v_mps", "t_s")


def load_line(path: str | Path, closed: bool = True) -> np.ndarray:
    """The (m, 2) points of a line CSV with columns x_m, y_m (others of line.csv ignored)."""
    cols = read_table(path, required=("x_m", "y_m"),
                      ignored=tuple(c for c in LINE_COLUMNS if c not in ("x_m", "y_m")),
                      headerless={2: ("x_m", "y_m")}, what="line file")
    xy = np.column_stack([cols["x_m"], cols["y_m"]])
    if closed and len(xy) > 3 and np.array_equal(xy[0], xy[-1]):
        xy = xy[:-1]  # a loop closed by repeating its first point
    try:
        return as_points(xy, closed=closed, what=str(path))
    except InputError as err:
        raise InputError(str(err).replace("point", "data row")) from None


def write_line(path: str | Path, points: np.ndarray, offsets: np.ndarray,
               lap: LapResult) -> None:
    """Write line.csv: s_m,x_m,y_m,offset_m,curvature_1pm,v_mps,t_s, one row per vertex."""
    write_table(path, {
        "s_m": lap.s_m, "x_m": points[:, 0], "y_m": points[:, 1], "offset_m": offsets,
        "curvature_1pm": lap.curvature_1pm, "v_mps": lap.v_mps, "t_s": lap.t_s,
    }, fmt="%.17g")  # exact round trip: the file is the line that was timed


def write_planned(path: str | Path, points: np.ndarray, v_mps: np.ndarray) -> None:
    """Write the line a drive followed, with its estimate's speed and time at each vertex:
    s_m,x_m,y_m,v_mps,t_s (a closed line; the last vertex joins the first)."""
    pts = np.asarray(points, dtype=np.float64)
    v = np.asarray(v_mps, dtype=np.float64)[:len(pts)]
    d = np.hypot(*np.diff(pts, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(d)])
    t = np.concatenate([[0.0], np.cumsum(2.0 * d / (v[1:] + v[:-1]))])
    write_table(path, {"s_m": s, "x_m": pts[:, 0], "y_m": pts[:, 1], "v_mps": v, "t_s": t},
                fmt="%.17g")
