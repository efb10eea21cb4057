"""Benchmark: how much time a race from the back leaves racingline to pass the field (issue 19).

    python bench/bench_torcs_budget.py [--tracks g-track-1,forza] [--classes car1-trb1]
                                       [--laps 10] [--json PATH] [--part K/N]

Isolates the cause behind bench_torcs_field's lost races: pace, or traffic. For each of TORCS's
21 road tracks and each class, the same race as bench_torcs_field (racingline from the last
grid slot against the default field, `field_race`), then the same `--laps` laps from a
standing start with each car alone: racingline's robot on the very line and setup it raced
(`plan.drive_plan`), and each robot of the field (`run.run_race`, its own driver index for the
car). From those:

- `solo_s` racingline's race alone, `robot` and `robot_s` the fastest robot's alone, and
  `margin_s` = robot_s - solo_s: what its pace gains over the race on clear track;
- `start_m` how far behind the pole its last grid slot is (its telemetry's distance at the start,
  alone and in the field), `start_s` what that costs at the finish: the time its solo race took
  over its last `start_m` metres;
- `budget_s` = margin_s - start_s: the time left to pass every other car; at or below 0 the race
  cannot be won from the last slot unless the field errs; `per_car_s` the budget per car to pass;
- in the field: its position `pos`, `field_s` its race time (on the winner's lap), `lost_s` =
  field_s - solo_s - start_s, the time traffic cost it, `spare_s` what it could have lost
  and still won (the fastest robot's race in the field, less solo_s and start_s: it wins
  where lost_s < spare_s), and `win_lost_s` the winner's own loss against its race alone
  (racingline's solo where it won).

The last lines count the races by budget: wins among those with budget above 0, above 1 s per
car, and the time lost in traffic. About 70 minutes (`--part 1/2` beside `--part 2/2`: two
halves side by side; TORCS runs on race time, so the results do not depend on the load).
Needs TORCS and `racingline torcs setup`.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from _common import Col, Table, field_options, field_tracks, parse_with_part, write_json

from racingline.errors import InputError
from racingline.torcs.car import torcs_car
from racingline.torcs.field import parse_field
from racingline.torcs.plan import drive_plan
from racingline.torcs.race import field_race
from racingline.torcs.run import run_race
from racingline.torcs.tracks import export_track, track_heights

CLASSES = ("car1-trb1", "car1-ow1")


def start_gap(solo: dict, field: dict, length_m: float) -> float:
    """How far behind its solo start (the pole) racingline started in the field (m): the
    telemetry's distance along the track at the first sample of each."""
    return float((solo["dist_m"][0] - field["dist_m"][0]) % length_m)


def last_metres_s(tele: dict, laps: int, gap_m: float, length_m: float) -> float:
    """The time the race took over its last `gap_m` metres (s): what starting `gap_m` behind
    costs at the finish, at the speeds the car finished with."""
    last = tele["lap"] == laps  # the last lap's samples (lap 0: before the line at the start)
    t, d = tele["t_s"][last], tele["dist_m"][last]
    if len(t) < 2:
        return float("nan")
    after = np.flatnonzero(tele["lap"] == laps + 1)  # the robot drives on past the finish
    if len(after):
        k = after[0]
        t_end = tele["t_s"][k] - tele["dist_m"][k] / max(float(tele["v_mps"][k]), 1.0)
    else:
        t_end = t[-1] + (length_m - d[-1]) / max(float(tele["v_mps"][last][-1]), 1.0)
    at = np.searchsorted(d, length_m - gap_m)
    return float(t_end - t[min(at, len(t) - 1)])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    field_options(ap, CLASSES)
    args, part, parts, out = parse_with_part(ap)
    torcs, tracks = field_tracks(args, part, parts)
    cols = [Col("track", width=12), Col("car", width=9), Col("solo_s", ".3f"),
            Col("robot", width=8), Col("robot_s", ".3f"), Col("margin_s", "+.3f"),
            Col("start_m", ".1f"), Col("start_s", ".3f"), Col("budget_s", "+.3f"),
            Col("per_car_s", "+.3f"), Col("pos", "d", width=3), Col("field_s", ".3f"),
            Col("lost_s", "+.3f"), Col("spare_s", "+.3f"), Col("winner", width=10),
            Col("win_lost_s", "+.3f"),
            Col("wall_s", ".1f")]
    table = Table(cols, out, f"TORCS races of {args.laps} laps: racingline from the last grid "
                  "slot with the default field, and each car alone from a standing start")
    for car_name in args.classes.split(","):
        vehicle = torcs_car(torcs.datadir, car_name).vehicle
        field = parse_field("default", car_name)
        for name in tracks:
            t0 = time.perf_counter()
            track = export_track(torcs, name)
            try:
                ft = field_race(torcs, name, track, vehicle, field, laps=args.laps,
                                grid="last", heights=track_heights(torcs, name))
                solo = drive_plan(torcs, name, car_name, ft.table.plan, args.laps,
                                  ft.table.springs)
                alone = {robot: run_race(torcs, name, robot, car_name, args.laps)
                         for robot, _count in field}
            except InputError as err:  # a race that did not end: recorded, the bench goes on
                print(f"{name} / {car_name}: {err}", file=out)
                continue
            ours = ft.ours()
            length = track.length_m
            full = {r: a.time_s for r, a in alone.items() if a.time_s is not None
                    and a.laps == args.laps}
            robot = min(full, key=full.get) if full else None
            gap_m = start_gap(solo.telemetry, ours.telemetry, length)
            start_s = last_metres_s(solo.telemetry, args.laps, gap_m, length)
            solo_s = solo.time_s if solo.laps == args.laps else None
            margin = None if robot is None or solo_s is None else full[robot] - solo_s
            budget = None if margin is None else margin - start_s
            cars = len(ft.result.rows) - 1
            rows = ft.rows()
            pos = next(r["position"] for r in rows
                       if r["module"] == "racingline" and r["index"] == 1)
            field_s = ours.time_s if ours.laps == args.laps else None
            lost = None if field_s is None or solo_s is None else field_s - solo_s - start_s
            robots_s = [r["total_time_s"] for r in rows if r["module"] != "racingline"
                        and r["laps"] == args.laps and r["total_time_s"] is not None]
            spare = None if not robots_s or solo_s is None else \
                min(robots_s) - solo_s - start_s
            win = rows[0]
            win_alone = solo_s if win["module"] == "racingline" else full.get(win["module"])
            win_lost = None if win_alone is None or win["total_time_s"] is None or \
                win["laps"] != args.laps else win["total_time_s"] - win_alone
            table.row(track=name, car=car_name, solo_s=solo_s, robot=robot,
                      robot_s=full.get(robot), margin_s=margin, start_m=gap_m,
                      start_s=start_s, budget_s=budget,
                      per_car_s=None if budget is None else budget / cars, pos=pos,
                      field_s=field_s, lost_s=lost, spare_s=spare, winner=win["module"],
                      win_lost_s=win_lost,
                      wall_s=time.perf_counter() - t0)
    rows = table.rows
    n = len(rows)
    ok = [r for r in rows if r["budget_s"] is not None]
    for label, sel in (("budget at or below 0", [r for r in ok if r["budget_s"] <= 0]),
                       ("budget above 0", [r for r in ok if r["budget_s"] > 0]),
                       ("budget above 1 s per car", [r for r in ok if r["per_car_s"] > 1.0])):
        print(f"{label}: {len(sel)} of {n} races, racingline first in "
              f"{sum(r['pos'] == 1 for r in sel)}", file=out)
    lost = [r["lost_s"] for r in rows if r["lost_s"] is not None]
    if lost:
        print(f"time lost in traffic: median {np.median(lost):+.1f} s, "
              f"{np.min(lost):+.1f} to {np.max(lost):+.1f} s over {len(lost)} races "
              "finished on the winner's lap", file=out)
    spare = [r["spare_s"] for r in rows if r["spare_s"] is not None]
    if spare:
        print(f"time it could have lost and won: median {np.median(spare):+.1f} s, "
              f"{np.min(spare):+.1f} to {np.max(spare):+.1f} s; at or below 0 in "
              f"{sum(x <= 0 for x in spare)} of {len(spare)}", file=out)
    write_json(args.json, {"rows": rows})


if __name__ == "__main__":
    main()
