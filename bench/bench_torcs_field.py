"""Benchmark: racingline's robot in one race with a full field of TORCS robots (issue 19).

    python bench/bench_torcs_field.py [--tracks g-track-1,forza] [--classes car1-trb1]
                                      [--laps 10] [--grid last|first|random] [--seed 0]
                                      [--json PATH] [--part K/N]

For each of TORCS's 21 road tracks and each class, racingline's robot on its calibrated line
(`racingline torcs race TRACK --field default`: the calibration's test races alone, as
bench_torcs makes them) in one race of `--laps` laps (10) from the last grid slot against the
default field (car1-trb1: inferno, berniw, olethros and bt, two of each; car1-ow1: inferno and
olethros, two of each): its finishing position (`pos`), its race time (`total_s`: against
bench_torcs_budget's `solo_s` and `start_s`, what traffic cost it), `gap_s` its lead over
the second at the line (positive: it won; negative: its gap behind the winner, where it
finished on the winner's lap), its damage, split by where the nearest car was as it rose
(`race.damage_sources`: `ahead` more than 2 m along the line in front, the robot ran into it;
`beside`; `behind`, it ran into the robot; `alone`, none within 7 m: a wall or kerb; `lap1`
the first lap's share of it), its contacts (episodes of its damage rising with another car
within reach), its overtakes and the times it was overtaken (its race position's steps), the
passes it began (`passes`: a pass held until done or given up counts once), the
first lap it led at the line (`led_from`), its best lap against the field's best (`best_s`,
`field_best_s`), and the wall time. The last lines count the issue's targets: first on all
42, no damage in at least 40 and at most 50 points in any, in the lead by lap 3 in at least 35.
`--part K/N` runs every N-th track from the K-th (two halves side by side). Needs TORCS and
`racingline torcs setup`.
"""

from __future__ import annotations

import argparse
import time

from _common import Col, Table, field_options, field_tracks, parse_with_part, write_json

from racingline.errors import InputError
from racingline.torcs.car import torcs_car
from racingline.torcs.field import GRIDS, parse_field
from racingline.torcs.race import SOURCES, field_race
from racingline.torcs.tracks import export_track, track_heights

CLASSES = ("car1-trb1", "car1-ow1")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    field_options(ap, CLASSES)
    ap.add_argument("--grid", default="last", choices=GRIDS)
    ap.add_argument("--seed", type=int, default=0)
    args, part, parts, out = parse_with_part(ap)
    torcs, tracks = field_tracks(args, part, parts)
    cols = [Col("track", width=12), Col("car", width=9), Col("grip", ".3f"),
            Col("cars", "d", width=4), Col("pos", "d", width=3), Col("total_s", ".3f"),
            Col("gap_s", "+.3f"),
            Col("damage", ".0f"), Col("ahead", ".0f"), Col("beside", ".0f"),
            Col("behind", ".0f"), Col("alone", ".0f"), Col("lap1", ".0f"),
            Col("contacts", "d", width=8), Col("overtakes", "d"),
            Col("overtaken", "d"), Col("passes", "d"), Col("led_from", "d", width=8),
            Col("best_s", ".3f"),
            Col("field_best_s", ".3f", width=12), Col("wall_s", ".1f")]
    table = Table(cols, out, f"TORCS races with the default field, {args.laps} laps, "
                  f"racingline from grid slot '{args.grid}'")
    for car_name in args.classes.split(","):
        vehicle = torcs_car(torcs.datadir, car_name).vehicle
        field = parse_field("default", car_name)
        for name in tracks:
            t0 = time.perf_counter()
            try:
                ft = field_race(torcs, name, export_track(torcs, name), vehicle, field,
                                laps=args.laps, grid=args.grid, seed=args.seed,
                                heights=track_heights(torcs, name))
            except InputError as err:  # a race that did not end: recorded, the bench goes on
                print(f"{name} / {car_name}: {err}", file=out)
                continue
            rows = ft.rows()
            ours = next(r for r in rows if r["module"] == "racingline" and r["index"] == 1)
            if ours["position"] == 1 and len(rows) > 1 and rows[1]["laps"] == ours["laps"] \
                    and rows[1]["total_time_s"] is not None:
                gap = rows[1]["total_time_s"] - ours["total_time_s"]
            else:
                gap = None if ours["gap_s"] is None else -ours["gap_s"]
            table.row(track=name, car=car_name, grip=ft.table.grip, cars=len(rows),
                      pos=ours["position"], total_s=ours["total_time_s"], gap_s=gap,
                      damage=ours["damage"],
                      **ours["damage_by"],
                      contacts=ours["contacts"], overtakes=ours["overtakes"],
                      overtaken=ours["overtaken"], passes=ours["passes"],
                      led_from=ours["first_led_lap"],
                      best_s=ours["best_lap_s"],
                      field_best_s=min((r["best_lap_s"] for r in rows
                                        if r["module"] != "racingline" and r["best_lap_s"]),
                                       default=None),
                      wall_s=time.perf_counter() - t0)
    rows = table.rows
    n = len(rows)
    print(f"first: {sum(r['pos'] == 1 for r in rows)} of {n}; no damage: "
          f"{sum(r['damage'] == 0 for r in rows)} of {n}; at most 50 points: "
          f"{sum(r['damage'] <= 50 for r in rows)} of {n}; in the lead by lap 3: "
          f"{sum(r['led_from'] is not None and r['led_from'] <= 3 for r in rows)} of {n}; "
          f"contacts {sum(r['contacts'] for r in rows)} in all", file=out)
    dmg = sum(r["damage"] for r in rows)
    print(f"damage {dmg:.0f} points: " + ", ".join(
        f"{k} {sum(r[k] for r in rows):.0f}" for k in (*SOURCES, "lap1"))
        + f"; no damage but from behind or alone: "
        f"{sum(r['ahead'] + r['beside'] == 0 for r in rows)} of {n}", file=out)
    write_json(args.json, {"rows": rows})


if __name__ == "__main__":
    main()
