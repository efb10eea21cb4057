"""Benchmark: racingline's robot against TORCS's robots on TORCS's road, oval and dirt tracks.

    python bench/bench_torcs.py [--tracks g-track-1,forza] [--categories road,oval,dirt]
                                [--classes car1-trb1] [--laps 3] [--json PATH]
                                [--wings-deg car|best] [--power derived|identify]
                                [--model car|point-mass] [--part K/N]

For each track shipped with TORCS in the `--categories` (21 road, 9 oval, 8 dirt) and each
class (car1-trb1 against inferno, berniw, olethros and bt; car1-ow1 against inferno and
olethros, the robots that drive it): racingline's robot on its calibrated line (`racingline
torcs race`: planned on the track's 3-D road, its heights and banking), the grip factor, the
car setup's spring factor (`springs`), the line's margin (`margin_m`) and the speed profile
(`profile`: flat, over the track's 3-D road under the line `road`, or over it capped on
crests and in dips `caps`) the calibration chose, its best lap,
each robot's best lap (a race of its own each, 3 laps from a standing start), the gap to the
fastest robot, damage, and whether racingline won cleanly (`won`: no damage, inside the edges,
faster than every robot's best valid lap, a lap of a race with every lap done and no damage
(`valid_s`, `valid_gap_s`; `robots_damaged` counts the robots whose race had damage: TORCS's
results give a race's damage, not a lap's); where no robot has one, a clean race of all laps
wins; `beats_all`: clean and faster than every robot's best lap, valid or not), the lap-time
model (`--model`: the car's own by default, or the point mass), its estimate, the raced lap's
gap to it (`plan_gap_pct`) and the number of test races the calibration took (`tests`). The
last lines count the wins per class and category. `--part K/N` runs every N-th track from the
K-th (two halves side by side: 1/2 and 2/2). Needs TORCS and `racingline torcs setup`.
"""

from __future__ import annotations

import argparse
import time

from _common import Col, Table, parse_with_part, write_json

from racingline.errors import InputError
from racingline.torcs.car import torcs_car
from racingline.torcs.install import setup
from racingline.torcs.plan import judge
from racingline.torcs.race import race
from racingline.torcs.run import CATEGORIES, category_tracks, track_category
from racingline.torcs.tracks import export_track, track_heights

CLASSES = {"car1-trb1": ("inferno", "berniw", "olethros", "bt"),
           "car1-ow1": ("inferno", "olethros")}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tracks", help="comma-separated TORCS tracks (default: all of the "
                    "--categories)")
    ap.add_argument("--categories", default=",".join(CATEGORIES),
                    help="comma-separated TORCS track categories (default: road, oval and "
                    "dirt: 21 + 9 + 8 tracks)")
    ap.add_argument("--classes", default=",".join(CLASSES),
                    help=f"comma-separated cars (default {','.join(CLASSES)})")
    ap.add_argument("--laps", type=int, default=3)
    ap.add_argument("--json", help="also write the results as JSON to this path ('-': stdout)")
    ap.add_argument("--wings-deg", default="best", choices=("car", "best"),
                    help="the setup's wings: `calibration.choose_wings`'s (default) or the car's")
    ap.add_argument("--power", default="derived", choices=("derived", "identify"),
                    help="the plan's power and drag: the car's XML's (default) or "
                    "`calibration.identify`'s")
    ap.add_argument("--model", default="car", choices=("car", "point-mass"),
                    help="the plans' lap-time model (default car)")
    args, part, parts, out = parse_with_part(ap)
    torcs = setup(progress=False)

    try:
        tracks = args.tracks.split(",") if args.tracks else \
            [t for cat in args.categories.split(",") for t in category_tracks(torcs.datadir, cat)]
    except InputError as err:
        ap.error(f"--categories: {err}")
    tracks = tracks[part - 1::parts]
    robots = sorted({r for c in args.classes.split(",") for r in CLASSES[c]})
    cols = [Col("track", width=12), Col("category", width=8), Col("car", width=9),
            Col("grip", ".3f"),
            Col("springs", "g", width=7), Col("margin_m", ".1f", width=8),
            Col("profile", width=7), Col("model", width=10), Col("estimate_s", ".3f"),
            Col("racingline_s", ".3f"), Col("plan_gap_pct", "+.2f", width=12),
            Col("tests", "d", width=5)]
    cols += [Col(f"{r}_s", ".3f") for r in robots]
    cols += [Col("robots_damaged", "d", width=14), Col("valid_s", ".3f"), Col("gap_s", "+.3f"),
             Col("valid_gap_s", "+.3f", width=11), Col("damage", ".0f"), Col("edge_m", ".2f"),
             Col("won", width=4), Col("beats_all", width=9), Col("wall_s", ".1f")]
    table = Table(cols, out, f"TORCS races, {args.laps} laps from a standing start, each driver "
                  "alone; best laps")
    for car_name in args.classes.split(","):
        vehicle = torcs_car(torcs.datadir, car_name).vehicle
        for name in tracks:
            t0 = time.perf_counter()
            track = export_track(torcs, name)
            tab = race(torcs, name, track, vehicle, laps=args.laps, vs=CLASSES[car_name],
                       wings=None if args.wings_deg == "car" else "best",
                       heights=track_heights(torcs, name), power=args.power,
                       model=args.model)
            own = tab.racingline
            row = {"track": name, "category": track_category(torcs.datadir, name),
                   "car": car_name, "grip": tab.grip, "springs": tab.springs,
                   "profile": tab.profile,
                   "margin_m": tab.margin_m,
                   "model": tab.model, "estimate_s": tab.estimate_s,
                   "racingline_s": own.best_lap_s if own else None,
                   "plan_gap_pct": None if own is None or own.best_lap_s is None else
                   100.0 * (own.best_lap_s / tab.estimate_s - 1.0),
                   "tests": len(tab.tests)}
            for r in CLASSES[car_name]:
                row[f"{r}_s"] = tab.robots[r].best_lap_s
            best_robot = min((tab.robots[r].best_lap_s for r in CLASSES[car_name]
                              if tab.robots[r].best_lap_s), default=None)
            # a robot's lap is valid where its race was: every lap done, no damage (TORCS's
            # results give a race's damage, not a lap's)
            valid = [tab.robots[r] for r in CLASSES[car_name]
                     if tab.robots[r].best_lap_s and tab.robots[r].damage == 0
                     and tab.robots[r].laps >= args.laps]
            best_valid = min((r.best_lap_s for r in valid), default=None)
            row["valid_s"] = best_valid
            row["robots_damaged"] = sum(tab.robots[r].damage > 0 for r in CLASSES[car_name])
            edge = None
            if own is not None and own.telemetry is not None:
                edge = float(own.telemetry["edge_min_m"].min())
            clean = own is not None and judge(own, args.laps)[0]
            row["gap_s"] = (None if own is None or own.best_lap_s is None or best_robot is None
                            else own.best_lap_s - best_robot)
            row["damage"] = own.damage if own else None
            row["edge_m"] = edge
            row["valid_gap_s"] = (None if own is None or own.best_lap_s is None
                                  or best_valid is None else own.best_lap_s - best_valid)
            # won (issue 18): clean and faster than every robot's best valid lap; where no
            # robot has one, a clean race of all laps counts; beats_all: clean and faster
            # than every robot's best lap, valid or not
            beaten = best_valid is None or (row["valid_gap_s"] is not None
                                            and row["valid_gap_s"] < 0)
            row["won"] = "yes" if clean and beaten else "no"
            row["beats_all"] = "yes" if clean and row["gap_s"] is not None and \
                row["gap_s"] < 0 else "no"
            row["wall_s"] = time.perf_counter() - t0
            table.row(**row)
    raced = {r["category"] for r in table.rows}
    for car_name, cat in [(c, cat) for c in args.classes.split(",") for cat in CATEGORIES
                          if cat in raced]:
        rows = [r for r in table.rows if r["car"] == car_name and r["category"] == cat]
        wins = sum(r["won"] == "yes" for r in rows)
        beats = sum(r["beats_all"] == "yes" for r in rows)
        gaps = [r["gap_s"] for r in rows if r["gap_s"] is not None]
        span = f"{min(gaps):+.3f} to {max(gaps):+.3f} s" if gaps else "-"
        pcts = [r["plan_gap_pct"] for r in rows if r["plan_gap_pct"] is not None]
        within = sum(abs(x) <= 2.0 for x in pcts)
        print(f"{car_name}, {cat}: racingline won {wins} of {len(rows)} (clean and faster than "
              f"every valid lap of {', '.join(CLASSES[car_name])}; faster than every lap, "
              f"valid or not, in {beats}); gap to the fastest robot {span}; raced "
              f"within 2 % of the plan in {within} of {len(rows)}"
              + (f" ({min(pcts):+.2f} to {max(pcts):+.2f} %)" if pcts else "")
              + f"; test races {max((r['tests'] for r in rows), default=0)} at most", file=out)
    write_json(args.json, {"rows": table.rows})


if __name__ == "__main__":
    main()
