"""Races with a field (issue 19, torcs/field.py, run.run_field, race.field_race): the field's
syntax and its one-line errors, the drivers a field takes from TORCS's robotdefs (a second
instance of a robot in the same car is another of its driver indices, given that car), the
grid slot, a real race from the back of the grid, and several racingline cars in one race
(the robot's driver indices, each with its own line, setup and log)."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET

import pytest
from torcs_helpers import need_torcs, set_up_torcs

from racingline.cli import main
from racingline.errors import InputError
from racingline.torcs.field import (
    DEFAULT_FIELDS,
    field_entries,
    grid_slot,
    parse_field,
    robotdef_copies,
)
from racingline.torcs.install import DATADIR
from racingline.torcs.race import parse_teammates
from racingline.torcs.run import env_suffix, read_log, robot_sections, robot_xml


def test_field_syntax():
    assert parse_field("default", "car1-trb1") == DEFAULT_FIELDS["car1-trb1"]
    assert parse_field("default", "car1-ow1") == (("inferno", 2), ("olethros", 2))
    assert parse_field("inferno:2, berniw", "car1-trb1") == (("inferno", 2), ("berniw", 1))
    assert parse_field("bt:2,bt:3", "car1-trb1") == (("bt", 5),)


@pytest.mark.parametrize(("text", "what"), [
    ("inferno:0", "count of 'inferno' must be a whole number from 1 to 10, got '0'"),
    ("inferno:11", "got '11'"), ("inferno:two", "got 'two'"), ("inferno:-1", "got '-1'"),
    ("inferno::2", "got ':2'"), ("infer no", "'infer no' is not ROBOT or ROBOT:N"),
    ("inferno,", "'' is not ROBOT"), ("racingline:2", "always in the race")])
def test_bad_fields_are_one_line_errors(text, what):
    with pytest.raises(InputError, match=what) as err:
        parse_field(text, "car1-trb1")
    assert "\n" not in str(err.value)


def test_default_field_needs_a_known_car():
    with pytest.raises(InputError, match="no default field for the car 'p406'"):
        parse_field("default", "p406")


@pytest.fixture(scope="module")
def datadir():
    need_torcs(build=False)
    return DATADIR


def test_field_entries_take_the_cars_own_driver_first(datadir):
    entries = field_entries(datadir, (("inferno", 2), ("bt", 1)), "car1-trb1")
    assert [(e.module, e.idx) for e in entries][0] == ("inferno", 3)
    assert entries[0].own_car == "car1-trb1" and entries[1].own_car != "car1-trb1"
    assert entries[2].module == "bt" and entries[2].own_car == "car1-trb1"
    # the copy of inferno's robotdef gives the second driver the race's car, and nothing else
    text = robotdef_copies(datadir, entries, "car1-trb1")
    assert set(text) == {"inferno"}
    cars = {}
    for sec in ET.fromstring(text["inferno"]).iter("section"):
        if sec.get("name") == "index":
            for robot in sec.findall("section"):
                cars[int(robot.get("name"))] = {a.get("name"): a.get("val")
                                                for a in robot}["car name"]
    assert cars[entries[1].idx] == "car1-trb1" and cars[3] == "car1-trb1"
    assert sum(c == "car1-trb1" for c in cars.values()) == 2


def test_field_entries_errors(datadir):
    with pytest.raises(InputError, match="unknown TORCS robot 'nobody'"):
        field_entries(datadir, (("nobody", 1),), "car1-trb1")
    with pytest.raises(InputError, match="no driver for the car 'no-such-car'"):
        field_entries(datadir, (("inferno", 1),), "no-such-car")


def test_grid_slot():
    assert grid_slot(8, "last", 0) == 8 and grid_slot(8, "first", 5) == 0
    slots = {grid_slot(8, "random", seed) for seed in range(40)}
    assert slots <= set(range(9)) and len(slots) > 4
    assert grid_slot(8, "random", 3) == grid_slot(8, "random", 3)
    with pytest.raises(InputError, match="--grid must be one of"):
        grid_slot(8, "middle", 0)


def test_cli_rejects_a_bad_field_before_any_race(capsys):
    need_torcs(build=False)
    code = main(["torcs", "race", "g-track-1", "--field", "inferno:2,nobody"])
    err = capsys.readouterr().err
    assert code == 2 and "unknown TORCS robot 'nobody'" in err and err.count("\n") == 1


def test_a_real_field_race_from_the_back(capsys):
    """racingline's robot (at a given grip: no calibration) starts last of three on
    g-track-1 in one 3-lap race with inferno and berniw: every car is a car1-trb1, the table
    has each driver once in finishing order with its grid slot, racingline's row its laps
    and a pass held, and the same race run again gives the same table."""
    set_up_torcs()
    argv = ["torcs", "race", "g-track-1", "--field", "inferno,berniw", "--laps", "3",
            "--grip", "0.729", "--wings-deg", "car", "--json"]
    assert main(argv) == 0
    res = json.loads(capsys.readouterr().out)
    finish = res["finish"]
    assert [r["position"] for r in finish] == [1, 2, 3]
    assert sorted(r["module"] for r in finish) == ["berniw", "inferno", "racingline"]
    ours = next(r for r in finish if r["module"] == "racingline")
    assert ours["grid"] == 3 and ours["laps"] == 3 and res["grid_slot"] == 3
    # a pass was held from the step it began on (the log shows the car being passed): a pass
    # re-decided at every step, as before stop 35, logs none
    assert ours["passes"] >= 1
    assert res["field"][-1] == "racingline:1"
    times = [r["total_time_s"] for r in finish if r["laps"] == 3]
    assert times == sorted(times)
    assert main(argv) == 0
    assert json.loads(capsys.readouterr().out)["finish"] == finish


def test_laps_led_and_racecraft_from_the_log():
    """Who led each lap is read where the leader's lap count steps (its first step is the
    start line at the start, no lap); overtakes and times overtaken are the race position's
    steps down and up; a pass begun is counted once however many rows it is held; contacts
    the robot's own count."""
    import numpy as np

    from racingline.torcs.race import laps_led, racecraft

    tele = {"leader_laps": np.array([0, 1, 1, 2, 2, 3, 3, 4]),
            "leader_slot": np.array([0, 0, 0, 0, 2, 2, 2, 2]),
            "race_pos": np.array([3, 3, 2, 2, 1, 2, 1, 1]),
            "contacts": np.array([0, 0, 0, 1, 1, 1, 1, 1]),
            "pass_car": np.array([-1, 4, 4, 4, -1, 6, 2, 2])}
    led = laps_led(tele)
    assert led == [0, 2, 2]  # laps 1, 2, 3: slot 0, then slot 2 twice
    craft = racecraft(tele, led, 2)
    assert craft == {"overtakes": 3, "overtaken": 1, "passes": 3, "contacts": 1,
                     "first_led_lap": 2}
    assert racecraft(tele, led, 5)["first_led_lap"] is None
    assert laps_led(None) == [] and racecraft(None, [], 0)["overtakes"] == 0


def test_damage_is_split_by_where_the_nearest_car_was():
    """Each rise of racingline's damage goes to the nearest car's place at that row: in front
    (more than 2 m along the line), beside, behind, or none within 7 m (a wall); the first
    lap's share apart."""
    import numpy as np

    from racingline.torcs.race import damage_sources

    tele = {"damage": np.array([0, 10, 10, 30, 30, 34, 40, 40, 140]),
            "near_gap_m": np.array([50.0, 3.0, 3.0, -1.0, 9.0, -4.0, 100.0, 1e9, 1.5]),
            "lap": np.array([1, 1, 1, 1, 2, 2, 2, 2, 3])}
    got = damage_sources(tele)
    assert got == {"ahead": 10.0, "beside": 120.0, "behind": 4.0, "alone": 6.0, "lap1": 30.0}
    assert sum(got[k] for k in ("ahead", "beside", "behind", "alone")) == tele["damage"][-1]
    assert damage_sources(None) == dict.fromkeys(got, 0.0)


def test_racinglines_robotdef_and_environment_per_driver():
    """racingline's robotdef lists drivers 1..n, each the race's car, named as the robot's
    welcome names them; driver i reads its variables with the suffix _i (1: none)."""
    root = ET.fromstring(robot_xml("car1-ow1", 3))
    sections = robot_sections(root)
    assert [int(r.get("name")) for r in sections] == [1, 2, 3]
    attrs = [{a.get("name"): a.get("val") for a in r} for r in sections]
    assert [a["name"] for a in attrs] == ["racingline", "racingline 2", "racingline 3"]
    assert {a["car name"] for a in attrs} == {"car1-ow1"}
    assert [env_suffix(i) for i in (1, 2, 10)] == ["", "_2", "_10"]


@pytest.mark.parametrize("text, what", [("", "expected WINGS"), ("20/25,", "expected WINGS"),
                                        ("20/95", "0 to 90"), ("up", "car, best or"),
                                        (",".join(["best"] * 10), "at most 9")])
def test_bad_teammates_are_one_line_errors(text, what):
    with pytest.raises(InputError, match=what) as err:
        parse_teammates(text)
    assert "\n" not in str(err.value) and str(err.value).startswith("--teammates: ")


def test_teammates_need_a_field(capsys):
    need_torcs(build=False)
    code = main(["torcs", "race", "g-track-1", "--teammates", "20/25"])
    err = capsys.readouterr().err
    assert code == 2 and "--teammates: only in a --field race" in err and err.count("\n") == 1


def test_two_racingline_cars_race_on_their_own_lines_without_touching(capsys):
    """racingline's car (the car's wings) and a teammate with more wing (20/25 deg, its own
    line for them) start at the back behind inferno and berniw on g-track-1: both finish the
    3 laps with no damage and no contact (each robot's own count, any car), each driving
    its own line (their best laps differ; the teammate's setup is reported), and the
    teammate, on its own log, is on the table with its own racecraft row."""
    set_up_torcs()
    argv = ["torcs", "race", "g-track-1", "--field", "inferno,berniw", "--laps", "3",
            "--grip", "0.729", "--wings-deg", "car", "--teammates", "20/25", "--json"]
    assert main(argv) == 0
    res = json.loads(capsys.readouterr().out)
    assert [f.split(":")[0] for f in res["field"]] == ["inferno", "berniw", "racingline",
                                                        "racingline"]
    assert res["field"][2:] == ["racingline:2", "racingline:1"]
    assert res["grid_slot"] == 4 and res["team"][0]["wings_deg"] == [20.0, 25.0]
    ours = {r["driver"]: r for r in res["finish"] if r["module"] == "racingline"}
    assert set(ours) == {"racingline", "racingline 2"}
    assert ours["racingline"]["grid"] == 4 and ours["racingline 2"]["grid"] == 3
    for row in ours.values():
        assert row["laps"] == 3 and row["damage"] == 0 and row["contacts"] == 0
    assert ours["racingline"]["best_lap_s"] != ours["racingline 2"]["best_lap_s"]


def test_a_log_cut_short_by_a_crash_loses_only_its_last_row(tmp_path):
    """TORCS ending mid-row (a crash before the robot's buffer is written out) leaves a last
    row with fewer columns: it is dropped, the rest read; a whole log reads as it is."""
    path = tmp_path / "telemetry.csv"
    path.write_text("t_s,lap,v_mps\n0.0,1,0.0\n0.1,1,1.5\n0.2,1,3.0\n0.3,1")
    log = read_log(path)
    assert list(log["t_s"]) == [0.0, 0.1, 0.2] and list(log["v_mps"]) == [0.0, 1.5, 3.0]
    path.write_text("t_s,lap,v_mps\n0.0,1,0.0\n0.1,1,1.5\n")
    assert list(read_log(path)["v_mps"]) == [0.0, 1.5]


def test_racingline_wins_a_short_race_from_the_back_without_a_scratch(capsys):
    """g-track-1 in car1-ow1, 10 laps with the default field (inferno and olethros, two of
    each), racingline's car from the last slot at its plan's grip (no calibration) in the
    car's own setup: first at the line, with no damage and no contact, having passed the
    cars ahead of it."""
    set_up_torcs()
    argv = ["torcs", "race", "g-track-1", "--car", "car1-ow1", "--field", "default",
            "--laps", "10", "--grip", "0.81", "--wings-deg", "car", "--json"]
    assert main(argv) == 0
    res = json.loads(capsys.readouterr().out)
    first = res["finish"][0]
    assert res["grid_slot"] == 5 and len(res["finish"]) == 5
    assert first["module"] == "racingline" and first["laps"] == 10
    assert first["damage"] == 0 and first["contacts"] == 0 and first["overtakes"] >= 4
    second = res["finish"][1]
    assert second["laps"] == 10 and second["total_time_s"] > first["total_time_s"]
