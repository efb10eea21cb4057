"""Write examples/hillclimb.csv: a made-up point-to-point hill-climb stage for `--open`.

A 1.26 km road, 8 m wide, from a start line to a finish 330 m away: a run-up, two sweepers,
a chicane, three hairpins (a switchback) and a fast right before the run to the line; flat,
as the lap-time model is. The road is a sequence of pieces (length, curvature at the piece's
end; the curvature changes linearly along each, as on a road with transition curves),
integrated from heading to points every 5 m, and written in the track CSV format
`x_m,y_m,w_tr_right_m,w_tr_left_m`. Its last point is far from its first, so it is read as a
stage with `--open`:

    python examples/make_hillclimb.py
    racingline optimize examples/hillclimb.csv --open --car road
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np


def bend(angle_deg: float, radius_m: float, ramp_m: float) -> tuple[tuple[float, float], ...]:
    """The pieces of a bend turning `angle_deg` (left positive) on an arc of `radius_m`, with
    transition curves of `ramp_m` in and out."""
    k = np.sign(angle_deg) / radius_m
    arc = radius_m * np.radians(abs(angle_deg)) - ramp_m
    return (ramp_m, k), (arc, k), (ramp_m, 0.0)


#: (length m, curvature 1/m at the piece's end; left positive)
PIECES = (
    (150.0, 0.0),  # the run-up from the start line
    *bend(70, 60, 30), (100.0, 0.0),  # a left sweeper
    *bend(-40, 45, 20),  # a right sweeper
    *bend(25, 30, 10), *bend(-25, 30, 10), (60.0, 0.0),  # a chicane
    *bend(180, 15, 10), (80.0, 0.0),  # hairpin 1, left
    *bend(-180, 15, 10), (80.0, 0.0),  # hairpin 2, right
    *bend(180, 15, 10), (120.0, 0.0),  # hairpin 3, left
    *bend(-50, 80, 30), (200.0, 0.0),  # a fast right and the run to the finish
)
SPACING_M = 5.0
HALF_WIDTH_M = 4.0


def stage() -> np.ndarray:
    """The centre line's points (n, 2), SPACING_M apart along the road."""
    ds = 0.1
    kappa = [0.0]
    for length, end in PIECES:
        steps = int(round(length / ds))
        kappa.extend(np.linspace(kappa[-1], end, steps + 1)[1:])
    heading = np.concatenate([[0.0], np.cumsum(np.asarray(kappa[:-1]) * ds)])
    xy = np.concatenate([[[0.0, 0.0]],
                         np.cumsum(ds * np.column_stack([np.cos(heading[:-1]),
                                                         np.sin(heading[:-1])]), axis=0)])
    every = int(round(SPACING_M / ds))
    return xy[::every]


def main(out: str = str(Path(__file__).with_name("hillclimb.csv"))) -> None:
    xy = stage()
    width = np.full(len(xy), HALF_WIDTH_M)
    table = np.column_stack([xy, width, width])
    np.savetxt(out, table, fmt="%.3f", delimiter=",", header="x_m,y_m,w_tr_right_m,w_tr_left_m")
    print(f"wrote {out}: {len(xy)} points, {SPACING_M * (len(xy) - 1):.0f} m, the finish "
          f"{np.hypot(*(xy[-1] - xy[0])):.0f} m from the start")


if __name__ == "__main__":
    main(*sys.argv[1:])
