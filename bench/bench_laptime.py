"""Benchmark: time per evaluation of the lap-time estimate (flying lap of each track's centre
line) on every shared track for the three benchmark cars.

Three figures per track and car, side by side in one run:

- kernel_us: the compiled kernel `lap_time_kernel(p, mu, kdf, kd, pm, mode, env, road)` (what the
  optimizers call), called from Python after a warm-up, median over rounds of N calls (N chosen
  so that a round lasts about --round-s); best_us is the fastest round;
- api_us: the full Python API `racingline.lap_time(points, vehicle)` (validation, the profile
  arrays, the LapResult), measured the same way;
- on Spa only, the slow pure-Python reference model of the shared folder (a few calls), its lap
  time, the relative difference of the kernel's and the speed-up of the kernel over it.

Target: Spa (1401 points) <= 60 us per kernel evaluation, for every car (informational: the
script exits 0 either way). Speed figures depend on the machine and its load: compare figures
of one run only.

    python bench/bench_laptime.py [--tracks Spa,Monza] [--cars gt] [--json out.json]
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
import time
from types import ModuleType

import numba
import numpy as np
from _common import (
    CAR_DIR,
    CARS,
    REFERENCE_MODEL,
    Col,
    Table,
    all_tracks,
    car,
    header,
    machine,
    names,
    require_shared,
    time_calls,
    track,
    write_json,
)

import racingline
from racingline.kernels import FLAT_ROAD, lap_time_kernel
from racingline.laptime import MODES, POINT_MASS, vehicle_args

TARGET_TRACK = "Spa"
TARGET_US = 60.0
API_TARGET_US = 45.0  # the public call on Spa, and at most API_TARGET_RATIO of the kernel
API_TARGET_RATIO = 1.30
BATCH = 32  # lines in the batch table
FLYING = MODES.index("flying")


def load_reference() -> ModuleType:
    spec = importlib.util.spec_from_file_location("reference_laptime", REFERENCE_MODEL)
    if spec is None or spec.loader is None:
        sys.exit(f"cannot load the reference model {REFERENCE_MODEL}")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclass needs the module registered
    spec.loader.exec_module(module)
    return module


def kernel_case(name: str, car_name: str, rounds: int, round_s: float) -> dict:
    t = track(name)
    v = car(car_name)
    p = np.ascontiguousarray(t.xy, dtype=np.float64)
    mu = np.full(t.n, v.mu)
    kdf, kd, pm = vehicle_args(v)

    def kernel() -> float:
        return lap_time_kernel(p, mu, kdf, kd, pm, FLYING, POINT_MASS, FLAT_ROAD)

    def api() -> racingline.LapResult:
        return racingline.lap_time(p, v)

    lap_s = kernel()  # warm-up (compiles, or loads numba's cache)
    api_s = api().time_s
    k_med, k_best, k_n = time_calls(kernel, rounds, round_s)
    a_med, a_best, a_n = time_calls(api, rounds, round_s)
    return {"track": name, "points": t.n, "length_km": t.length_m / 1000.0, "car": car_name,
            "lap_time_s": lap_s, "api_lap_time_s": api_s, "kernel_us": k_med * 1e6,
            "kernel_best_us": k_best * 1e6, "kernel_calls_per_round": k_n,
            "api_us": a_med * 1e6, "api_best_us": a_best * 1e6, "api_calls_per_round": a_n,
            "api_over_kernel": a_med / k_med}


def batch_case(car_name: str, rounds: int, round_s: float) -> dict:
    """BATCH lines of Spa (the centre line shifted sideways) through one batch call of
    `racingline.lap_time` against one call per line."""
    t = track(TARGET_TRACK)
    v = car(car_name)
    lo, hi = t.bounds(v.width_m)
    lines = np.stack([t.points(lo + (hi - lo) * f) for f in np.linspace(0.2, 0.8, BATCH)])

    def each() -> list:
        return [racingline.lap_time(q, v) for q in lines]

    def batch() -> list:
        return racingline.lap_time(lines, v)

    same = [a.time_s for a in each()] == [b.time_s for b in batch()]
    e_med, _, _ = time_calls(each, rounds, round_s)
    b_med, _, _ = time_calls(batch, rounds, round_s)
    return {"track": TARGET_TRACK, "car": car_name, "lines": BATCH, "each_ms": e_med * 1e3,
            "batch_ms": b_med * 1e3, "speedup": e_med / b_med, "identical": same}


def reference_case(ref: ModuleType, car_name: str, kernel_row: dict, calls: int) -> dict:
    t = track(TARGET_TRACK)
    rcar = ref.load_car(CAR_DIR / f"{car_name}.toml")
    ref_s, _ = ref.lap(t.xy, rcar)
    per_call = []
    for _ in range(calls):
        t0 = time.perf_counter()
        ref.lap(t.xy, rcar)
        per_call.append(time.perf_counter() - t0)
    ref_us = float(np.median(per_call)) * 1e6
    lap_s = kernel_row["lap_time_s"]
    return {"track": TARGET_TRACK, "car": car_name, "reference_lap_s": ref_s,
            "kernel_lap_s": lap_s, "rel_diff": (lap_s - ref_s) / ref_s,
            "reference_ms": ref_us / 1000.0, "reference_calls": calls,
            "kernel_us": kernel_row["kernel_us"], "speedup": ref_us / kernel_row["kernel_us"]}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tracks", help="comma-separated shared tracks (default: all)")
    ap.add_argument("--cars", help=f"comma-separated cars (default: {','.join(CARS)})")
    ap.add_argument("--rounds", type=int, default=7, help="timing rounds (median taken; 7)")
    ap.add_argument("--round-s", type=float, default=0.2,
                    help="seconds per timing round (0.2)")
    ap.add_argument("--ref-calls", type=int, default=5,
                    help="timed calls of the slow reference model on Spa (5)")
    ap.add_argument("--no-reference", action="store_true", help="skip the reference model")
    ap.add_argument("--json", metavar="PATH",
                    help="also write the results as JSON to PATH ('-': stdout, tables to stderr)")
    args = ap.parse_args(argv)
    require_shared()
    track_names = names(args.tracks, all_tracks())
    car_names = names(args.cars, CARS)
    out = sys.stderr if args.json == "-" else sys.stdout
    header(out)

    print(f"lap-time estimate, flying lap of the centre line; median of {args.rounds} rounds "
          f"of ~{args.round_s:g} s (best_us: fastest round)", file=out)
    tw = max(map(len, track_names))
    table = Table([Col("track", width=tw), Col("points", "d"), Col("km", ".2f"),
                   Col("car", width=7), Col("lap_time_s", ".3f"), Col("kernel_us", ".1f"),
                   Col("best_us", ".1f"), Col("api_us", ".1f"), Col("api/kernel", ".2f")], out)
    rows: dict[tuple[str, str], dict] = {}
    mismatches = []
    for name in track_names:
        for car_name in car_names:
            r = kernel_case(name, car_name, args.rounds, args.round_s)
            rows[(name, car_name)] = r
            if r["lap_time_s"] != r["api_lap_time_s"]:
                mismatches.append(r)
            table.row(track=name, points=r["points"], km=r["length_km"], car=car_name,
                      lap_time_s=r["lap_time_s"], kernel_us=r["kernel_us"],
                      best_us=r["kernel_best_us"], api_us=r["api_us"],
                      **{"api/kernel": r["api_over_kernel"]})
    for r in mismatches:
        print(f"WARNING: kernel and API lap times differ on {r['track']} / {r['car']}: "
              f"{r['lap_time_s']!r} vs {r['api_lap_time_s']!r}", file=out)

    bt = Table([Col("car", width=7), Col("lines", "d"), Col("each_ms", ".2f"),
                Col("batch_ms", ".2f"), Col("speedup", ".2f"), Col("identical", width=9)], out,
               title=f"a batch of {BATCH} lines of {TARGET_TRACK} (k, n, 2) in one call of "
                     f"racingline.lap_time (parallel over {numba.get_num_threads()} threads) "
                     "against one call per line; identical: the same lap times")
    batch_rows = []
    for car_name in car_names:
        r = batch_case(car_name, args.rounds, args.round_s)
        batch_rows.append(r)
        bt.row(car=car_name, lines=r["lines"], each_ms=r["each_ms"], batch_ms=r["batch_ms"],
               speedup=r["speedup"], identical="yes" if r["identical"] else "NO")

    ref_rows = []
    if not args.no_reference:
        ref = load_reference()
        rt = Table([Col("car", width=7), Col("reference_s", ".3f"), Col("kernel_s", ".3f"),
                    Col("rel_diff", "+.2e", 9), Col("reference_ms", ".1f"), Col("kernel_us", ".1f"),
                    Col("speedup", ".0f")], out,
                   title=f"reference model ({REFERENCE_MODEL.name}, pure Python) on "
                         f"{TARGET_TRACK}, median of {args.ref_calls} calls; "
                         "rel_diff = (kernel - reference) / reference")
        for car_name in car_names:
            key = (TARGET_TRACK, car_name)
            if key not in rows:
                rows[key] = kernel_case(TARGET_TRACK, car_name, args.rounds, args.round_s)
            r = reference_case(ref, car_name, rows[key], max(1, args.ref_calls))
            ref_rows.append(r)
            rt.row(car=car_name, reference_s=r["reference_lap_s"], kernel_s=r["kernel_lap_s"],
                   rel_diff=r["rel_diff"], reference_ms=r["reference_ms"],
                   kernel_us=r["kernel_us"], speedup=r["speedup"])

    spa = [rows[(TARGET_TRACK, c)] for c in car_names if (TARGET_TRACK, c) in rows]
    target = None
    if spa:
        worst = max(spa, key=lambda r: r["kernel_us"])
        ok = worst["kernel_us"] <= TARGET_US
        target = {"track": TARGET_TRACK, "points": worst["points"], "limit_us": TARGET_US,
                  "worst_car": worst["car"], "worst_kernel_us": worst["kernel_us"], "pass": ok}
        print(f"\n{'PASS' if ok else 'FAIL'}: {TARGET_TRACK} ({worst['points']} points) kernel "
              f"{worst['kernel_us']:.1f} us per evaluation (median; best round "
              f"{worst['kernel_best_us']:.1f} us; slowest car: {worst['car']}), "
              f"target <= {TARGET_US:g} us (informational)", file=out, flush=True)
        slow = max(spa, key=lambda r: r["api_us"])
        api_ok = all(r["api_us"] <= API_TARGET_US and r["api_over_kernel"] <= API_TARGET_RATIO
                     for r in spa)
        target["api_pass"] = api_ok
        print(f"{'PASS' if api_ok else 'FAIL'}: {TARGET_TRACK} public racingline.lap_time at "
              f"most {slow['api_us']:.1f} us ({slow['car']}), at most "
              f"{max(r['api_over_kernel'] for r in spa):.2f} x the kernel; target <= "
              f"{API_TARGET_US:g} us and <= {API_TARGET_RATIO:.2f} x (informational)",
              file=out, flush=True)
    write_json(args.json, {"benchmark": "laptime", "machine": machine(),
                           "rounds": args.rounds, "round_s": args.round_s,
                           "results": list(rows.values()), "batch": batch_rows,
                           "reference": ref_rows,
                           "target": target})
    return 0


if __name__ == "__main__":
    sys.exit(main())
