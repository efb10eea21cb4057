"""Lap-time sensitivities against re-optimized lines: the adjoint's dT*/d key beside finite
differences of mintime's optimal time, per track, car and vehicle figure.

    python bench/bench_sensitivity.py [--tracks Spa,Monza] [--cars formula] [--eps 0.01]
                                      [--scale 1] [--model car] [--cold] [--json PATH]

For every track (default: all 13 shared ones, native spacing), benchmark car and figure of
`racingline.sensitivity.KEYS`: `sensitivity`'s derivative of the optimal lap time (`adj`, SI
units per key), and the finite difference of mintime's optimal time re-optimized at five
values of the figure, p + k h for k = -2..2 (k = 0..4 where p - h would be below 0, the road
car's downforce), h its natural step (`STEPS`: 0.1 m, 10 kg, 0.01 of mu, 10 kW, 0.1 m^2, 0.1 of
c_d and c_df) times --scale, each re-optimized from the base optimum's line (`--cold`: from
the centre line, as before stop 37): the five-point difference gives the slope at p (`fd`),
and a least-squares quadratic through the five times mintime's own noise (`noise_ms`: the
rms scatter of its optimal time about a smooth curve, 2 degrees of freedom) and the slope's
standard error. A figure counts as above the noise where that error is below 0.5 % of the
slope; `rel` is (adj - fd) / fd, `ok` whether it is within 2 %. `cost_ms` is the
sensitivity's wall time after the optimization (best of 3, of 1 under the car model; the
optimization's own time is `opt_s`). `--model car`: the car model's own envelope, the figures
of `car_keys` (the thesis's and the `[dynamics]` keys its envelope reads) by central
differences at the line held fixed (some 50 envelope builds), against mintime's car-model
lines re-optimized the same way. The last lines count the figures above the noise that agree
within 2 % and give the worst error and the largest cost.
"""

from __future__ import annotations

import argparse
import sys
import time

import _common as bench
import numpy as np

from racingline.circuits import builtin_track
from racingline.errors import InputError
from racingline.laptime import MODELS
from racingline.optimize import optimize
from racingline.sensitivity import KEYS, SMOOTHING, STEPS, car_keys, figure, sensitivity, vary

AGREE = 0.02
#: the slope's standard error, relative, below which a figure is above mintime's noise
ABOVE_NOISE = 0.005


def valid(vehicle, key: str, x: float, h: float, ks: np.ndarray) -> bool:
    """Whether the figure at x + k h is a valid car for every k of ks."""
    try:
        for k in ks:
            vary(vehicle, key, x + k * h)
    except InputError:
        return False
    return True


def reoptimized_slope(tr, vehicle, key: str, h: float, t0: float, model: str = "point-mass",
                      init: np.ndarray | None = None) -> tuple[float, float, float]:
    """(slope, its standard error, the rms residual) of mintime's optimal time at the figure
    + k h, k = -2..2 (0..4 where it would go below 0 or -4..0 where it would not be a valid
    car: a fraction past 1, a shift above the rev limit; NaN where neither is),
    each re-optimized from `init` (the base optimum's line; None: from the centre line, k = 0
    then being t0). The slope is the five-point finite difference (exact for a quartic: a
    quadratic's least-squares slope over +-2 steps carries 3.4 h^2 of the cubic term, 2-4 %
    on c_d and power where a step moves the lap by a second); mintime's noise and the error
    are those of a least-squares quadratic through the five times (2 degrees of freedom)."""
    x = figure(vehicle, key)
    ks = next((ks for ks in (np.arange(-2, 3), np.arange(0, 5), np.arange(-4, 1))
               if (x + ks[0] * h >= 0.0 or key == "width_m") and valid(vehicle, key, x, h, ks)),
              None)
    if ks is None:
        return float("nan"), float("inf"), float("nan")
    times = np.array([t0 if k == 0 and init is None else
                      optimize(tr, vary(vehicle, key, x + k * h), model=model,
                               init=init).time_s for k in ks])
    a = np.column_stack([np.ones(len(ks)), ks, ks ** 2]).astype(float)
    coef, *_ = np.linalg.lstsq(a, times, rcond=None)
    resid = times - a @ coef
    dof = len(ks) - 3
    rms = float(np.sqrt(resid @ resid / dof))
    cov = np.linalg.inv(a.T @ a) * rms ** 2
    # the finite-difference weights w with sum w k^j = (j == 1), j = 0..4 (Fornberg's, by
    # the Vandermonde system)
    w = np.linalg.solve(np.vander(ks.astype(float), increasing=True).T, np.eye(len(ks))[1])
    return float(w @ times / h), float(np.sqrt(cov[1, 1]) / h), rms


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tracks", help="comma-separated shared tracks (default: all 13)")
    ap.add_argument("--cars", help=f"comma-separated cars (default {','.join(bench.CARS)})")
    ap.add_argument("--eps", type=float, default=SMOOTHING,
                    help=f"sensitivity's smoothing (default {SMOOTHING}; 0: the estimate's own "
                    "derivatives at mintime's line, the width by its bounds' multipliers)")
    ap.add_argument("--scale", type=float, default=1.0,
                    help="the finite differences' steps in natural steps (default 1)")
    ap.add_argument("--model", default="point-mass", choices=MODELS,
                    help="the lap-time model (car: the [dynamics] keys too, by differences at "
                    "the line held fixed)")
    ap.add_argument("--cold", action="store_true",
                    help="re-optimize each figure's values from the centre line, not from the "
                    "base optimum's line")
    ap.add_argument("--json", help="also write the results as JSON to this path ('-': stdout)")
    args = ap.parse_args()
    if not args.scale > 0:
        sys.exit(f"--scale: needs a positive number, got {args.scale}")
    bench.require_shared()
    out = sys.stderr if args.json == "-" else sys.stdout
    bench.header(out)
    warm = optimize(builtin_track("oval"), bench.car("gt"), model=args.model)  # compile
    sensitivity(warm.track, warm.vehicle, result=warm, eps=args.eps, model=args.model)
    cols = [bench.Col("track", width=11), bench.Col("car", width=7),
            bench.Col("key", width=21), bench.Col("adj", ".5g", 11), bench.Col("fd", ".5g", 11),
            bench.Col("rel", "+.2%", 8), bench.Col("noise_ms", ".3f", 8),
            bench.Col("above", width=5), bench.Col("ok", width=3),
            bench.Col("opt_s", ".2f"), bench.Col("cost_ms", ".1f", 7)]
    table = bench.Table(cols, out, f"sensitivity ({args.model} model, eps {args.eps:g}) "
                        "against mintime "
                        f"re-optimized at +-{args.scale:g} and +-{2 * args.scale:g} natural "
                        "steps")
    costs = []
    for tname in bench.names(args.tracks, bench.all_tracks()):
        tr = bench.track(tname)
        for cname in bench.names(args.cars, bench.CARS):
            vehicle = bench.car(cname)
            t0 = time.perf_counter()
            res = optimize(tr, vehicle, model=args.model)
            opt_s = time.perf_counter() - t0
            cost = float("inf")
            for _ in range(3 if args.model == "point-mass" else 1):
                t0 = time.perf_counter()
                se = sensitivity(tr, vehicle, result=res, eps=args.eps, model=args.model)
                cost = min(cost, time.perf_counter() - t0)
            costs.append((cost, tname, cname))
            keys = KEYS if args.model == "point-mass" else car_keys(vehicle)
            for i, key in enumerate(keys):
                fd, err, rms = reoptimized_slope(tr, vehicle, key, STEPS[key] * args.scale,
                                                 res.time_s, args.model,
                                                 None if args.cold else res.offsets)
                adj = se.derivative[key]
                above = fd != 0.0 and err < ABOVE_NOISE * abs(fd)
                rel = (adj - fd) / fd if fd != 0.0 else None
                table.row(track=tname, car=cname, key=key, adj=adj, fd=fd, rel=rel,
                          noise_ms=rms * 1e3, above="yes" if above else "no",
                          ok=("yes" if abs(rel) <= AGREE else "NO") if above else "-",
                          opt_s=opt_s if i == 0 else None,
                          cost_ms=cost * 1e3 if i == 0 else None)
    rows = table.rows
    above = [r for r in rows if r["above"] == "yes"]
    agree = [r for r in above if r["ok"] == "yes"]
    print(f"\n{len(agree)} of {len(above)} figures above mintime's noise agree within "
          f"{AGREE:.0%} ({len(rows) - len(above)} of {len(rows)} below it)", file=out)
    if above:
        worst = max(above, key=lambda r: abs(r["rel"]))
        print(f"worst: {worst['rel']:+.2%} ({worst['track']} / {worst['car']} / {worst['key']});"
              f" mintime's noise median {np.nanmedian([r['noise_ms'] for r in rows]):.3f} ms, "
              f"largest {np.nanmax([r['noise_ms'] for r in rows]):.3f} ms", file=out)
    big = max(costs)
    print(f"sensitivity's cost after the optimization: at most {big[0] * 1e3:.1f} ms "
          f"({big[1]} / {big[2]}), median {np.median([c[0] for c in costs]) * 1e3:.1f} ms",
          file=out, flush=True)
    bench.write_json(args.json, {"eps": args.eps, "scale": args.scale, "model": args.model,
                                 "rows": rows})


if __name__ == "__main__":
    main()
