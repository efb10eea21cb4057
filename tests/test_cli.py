"""The command line: one-line errors with exit code 2 and nothing written; the happy paths of
`optimize` (line.csv, summary.json, plot.png) and `laptime` (--json, --line)."""

from __future__ import annotations

import json
import re
import warnings

import numpy as np
import pytest
from helpers import circle

from racingline import Vehicle, lap_time
from racingline.circuits import builtin_track
from racingline.cli import main
from racingline.linefile import LINE_COLUMNS

TUM_HEADER = "# x_m,y_m,w_tr_right_m,w_tr_left_m"


def ring_rows(n=60, radius=100.0, half=5.0):
    return [f"{x!r},{y!r},{half},{half}" for x, y in circle(radius, n).tolist()]


def write_track(path, rows, header=TUM_HEADER):
    path.write_text("\n".join([header, *rows]) + "\n")
    return path


def toml_text(car: Vehicle, **changes) -> str:
    d = {k: v for k, v in {**car.to_dict(), **changes}.items() if k != "dynamics"}
    return "".join(f"{k} = {v!r}\n" if not isinstance(v, str) else f'{k} = "{v}"\n'
                   for k, v in d.items())


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def assert_one_line_error(code, out, err, *fragments):
    assert code == 2
    assert out == ""
    assert err.startswith("racingline: error: ")
    assert err.endswith("\n") and err.count("\n") == 1, err
    assert "Traceback" not in err
    for fragment in fragments:
        assert fragment in err, (fragment, err)


# ---------------------------------------------------------------- bad inputs


def _short_row(tmp):
    rows = ring_rows()
    rows[1] = "1.0,2.0,5"
    return write_track(tmp / "bad.csv", rows), "gt", ["bad.csv:3", "expected 4 values"]


def _non_numeric(tmp):
    rows = ring_rows()
    rows[1] = rows[1].split(",")[0] + ",abc,5,5"
    return write_track(tmp / "bad.csv", rows), "gt", ["bad.csv:3", "'y_m'", "abc"]


def _nan_cell(tmp):
    rows = ring_rows()
    x, y, _, left = rows[3].split(",")
    rows[3] = f"{x},{y},nan,{left}"
    return write_track(tmp / "bad.csv", rows), "gt", ["bad.csv:5", "'w_tr_right_m'",
                                                      "not finite"]


def _missing_track(tmp):
    return tmp / "missing.csv", "gt", ["missing.csv", "no such track file"]


def _open_polyline(tmp):
    return (write_track(tmp / "open.csv", ring_rows()[:40]), "gt",
            ["open.csv", "not a closed loop"])


def _narrow(tmp):
    rows = ring_rows()
    x, y, _, _ = rows[5].split(",")
    rows[5] = f"{x},{y},0.5,0.5"
    return (write_track(tmp / "narrow.csv", rows), "gt",
            ["narrower than the car", "1.00 m wide", "narrow.csv:7"])


def _unknown_key(tmp):
    car = tmp / "car.toml"
    car.write_text(toml_text(Vehicle.preset("gt")).replace("mass_kg", "mass_kgs"))
    return "oval", car, ["car.toml", "unknown key 'mass_kgs'"]


def _zero_mass(tmp):
    car = tmp / "car.toml"
    car.write_text(toml_text(Vehicle.preset("gt"), mass_kg=0.0))
    return "oval", car, ["car.toml", "'mass_kg'", "positive"]


def _negative_mass(tmp):
    car = tmp / "car.toml"
    car.write_text(toml_text(Vehicle.preset("gt"), mass_kg=-1300.0))
    return "oval", car, ["car.toml", "'mass_kg'", "positive"]


def _missing_key(tmp):
    car = tmp / "car.toml"
    car.write_text("\n".join(line for line in toml_text(Vehicle.preset("gt")).splitlines()
                             if not line.startswith("mu ")))
    return "oval", car, ["car.toml", "missing key 'mu'"]


def _string_value(tmp):
    car = tmp / "car.toml"
    car.write_text(toml_text(Vehicle.preset("gt")).replace("power_kw = 400.0",
                                                           'power_kw = "400"'))
    return "oval", car, ["car.toml", "'power_kw'", "number"]


def _bad_toml(tmp):
    car = tmp / "car.toml"
    car.write_text("name = gt\n")
    return "oval", car, ["car.toml", "not valid TOML"]


def _missing_car(tmp):
    return "oval", tmp / "nofile.toml", ["nofile.toml", "no such vehicle file"]


def _unknown_preset(tmp):
    return "oval", "formla", ["formla", "not a preset"]


def _unknown_track_name(tmp):
    return "ovl", "gt", ["ovl", "not a built-in"]


def _steep_banking(tmp):
    rows = [r + ",0.1" for r in ring_rows()]
    rows[4] = rows[4].rsplit(",", 1)[0] + ",1.2"  # 69 degrees, line 6
    return write_track(tmp / "bank.csv", rows, TUM_HEADER + ",banking_rad"), "gt", [
        "bank.csv:6", "banking_rad", "beyond +-60 deg"]


def _height_jump(tmp):
    rows = [r + ",0.0" for r in ring_rows()]  # about 10.5 m apart
    rows[7] = rows[7].rsplit(",", 1)[0] + ",12.0"
    return write_track(tmp / "jump.csv", rows, TUM_HEADER + ",z_m"), "gt", [
        "jump.csv:9", "the height jumps by 12.00 m"]


def _crossing_bounds(tmp):
    inner, outer = circle(95.0, 60).tolist(), circle(105.0, 60).tolist()  # left: inside
    rows = [f"{o[0]!r},{o[1]!r},0.0,{i[0]!r},{i[1]!r},1.0"
            for i, o in zip(inner, outer, strict=True)]
    x, y, z, lx, ly, lz = rows[10].split(",")
    rows[10] = ",".join([lx, ly, lz, x, y, z])  # row 11 (line 12): left and right swapped
    header = ("right_bound_x,right_bound_y,right_bound_z,left_bound_x,left_bound_y,"
              "left_bound_z")
    return write_track(tmp / "bounds.csv", rows, header), "gt", [
        "bounds.csv:12", "boundaries cross"]


BAD_INPUTS = {f.__name__[1:]: f for f in (
    _steep_banking, _height_jump, _crossing_bounds,
    _short_row, _non_numeric, _nan_cell, _missing_track, _open_polyline, _narrow, _unknown_key,
    _zero_mass, _negative_mass, _missing_key, _string_value, _bad_toml, _missing_car,
    _unknown_preset, _unknown_track_name)}


@pytest.mark.parametrize("command", ["optimize", "laptime"])
@pytest.mark.parametrize("case", sorted(BAD_INPUTS))
def test_bad_input_one_line_error_nothing_written(tmp_path, capsys, case, command):
    track, car, fragments = BAD_INPUTS[case](tmp_path)
    out_dir = tmp_path / "out"
    argv = [command, track, "--car", car]
    if command == "optimize":
        argv += ["--out", out_dir, "--no-progress"]
    code, out, err = run(capsys, *argv)
    assert_one_line_error(code, out, err, *fragments)
    assert not out_dir.exists()
    assert not list(tmp_path.glob(".racingline-*"))  # no temporary folder left behind


def test_narrow_track_error_names_file_and_line(tmp_path, capsys):
    track, car, _ = _narrow(tmp_path)  # the 6th data row, line 7 of narrow.csv
    code, out, err = run(capsys, "laptime", track, "--car", car)
    assert_one_line_error(code, out, err, "narrow.csv", "narrow.csv:7")


@pytest.mark.parametrize("argv, fragments", [
    (["optimize", "oval", "--method", "annealing"], ["--method", "'annealing'"]),
    (["optimize", "oval", "--objective", "speed"], ["--objective", "'speed'"]),
    (["optimize", "oval", "--method", "linear", "--generations", "5"], ["--generations"]),
    (["optimize", "oval", "--method", "ga", "--step-m", "0.5"], ["--step-m"]),
    (["optimize", "oval", "--method", "linear", "--step-m", "-1"], ["--step-m", "positive"]),
    (["optimize", "oval", "--step-m", "0.5"], ["--step-m", "--method linear"]),
    (["optimize", "oval", "--method", "spring", "--levels", "2"], ["--levels", "mintime"]),
    (["optimize", "oval", "--method", "ga", "--population", "0"], ["--population", "positive"]),
    (["optimize", "oval", "--seed", "x"], ["--seed"]),
    (["optimize", "oval", "--spacing-m", "0"], ["--spacing-m", "positive"]),
    (["laptime", "oval", "--spacing-m", "nan"], ["--spacing-m", "positive"]),
    (["optimize", "oval", "--method", "ga", "--population", "1"], ["--population", "2"]),
    (["optimize", "oval", "--init", "nowhere.csv"], ["nowhere.csv", "no such line file"]),
    (["laptime", "oval", "--frobnicate"], ["--frobnicate"]),
    (["fly", "oval"], ["'fly'"]),
])
def test_bad_options_one_line_error(tmp_path, capsys, argv, fragments):
    out_dir = tmp_path / "out"
    extra = ["--out", out_dir, "--no-progress"] if argv[0] == "optimize" else []
    code, out, err = run(capsys, *argv, *extra)
    assert_one_line_error(code, out, err, *fragments)
    assert not out_dir.exists()


def test_bad_line_file(tmp_path, capsys):
    line = tmp_path / "line.csv"
    line.write_text("x_m,y_m\n0,0\n1,nan\n1,1\n")
    code, out, err = run(capsys, "laptime", "oval", "--car", "gt", "--line", line)
    assert_one_line_error(code, out, err, "line.csv:3", "'y_m'")
    line.write_text("x_m,y_m\n0,0\n1,0\n1,0\n0,1\n")
    code, out, err = run(capsys, "laptime", "oval", "--car", "gt", "--line", line)
    assert_one_line_error(code, out, err, "line.csv", "coincide")


def test_out_is_a_file(tmp_path, capsys):
    target = tmp_path / "out"
    target.write_text("keep me")
    code, out, err = run(capsys, "optimize", "oval", "--out", target, "--no-progress")
    assert_one_line_error(code, out, err, "out", "not a folder")
    assert target.read_text() == "keep me"


# ---------------------------------------------------------------- happy paths


@pytest.fixture(scope="module")
def oval_run(tmp_path_factory):
    out_dir = tmp_path_factory.mktemp("cli") / "result"
    code = main(["optimize", "oval", "--car", "road", "--out", str(out_dir), "--no-progress"])
    assert code == 0
    return out_dir


def test_optimize_writes_line_summary_and_plot(oval_run):
    header = (oval_run / "line.csv").read_text().splitlines()[0]
    assert header == "s_m,x_m,y_m,offset_m,curvature_1pm,v_mps,t_s"
    assert tuple(header.split(",")) == LINE_COLUMNS
    data = np.loadtxt(oval_run / "line.csv", delimiter=",", skiprows=1)
    track = builtin_track("oval")
    car = Vehicle.preset("road")
    assert data.shape == (track.n, 7)
    s, x, y, o, k, v, t = data.T
    summary = json.loads((oval_run / "summary.json").read_text())
    for key in ("lap_time_s", "length_m", "method", "objective", "runtime_s", "track",
                "vehicle"):
        assert key in summary
    assert summary["track"] == "oval" and summary["vehicle"] == "road"
    assert summary["method"] == "mintime" and summary["objective"] == "time"  # the default
    assert summary["runtime_s"] >= 0 and summary["mode"] == "flying"
    # the file's line is on the track, at its offsets, and its figures are its own
    lo, hi = track.bounds(car.width_m)
    assert np.all(o >= lo - 1e-9) and np.all(o <= hi + 1e-9)
    np.testing.assert_allclose(np.column_stack([x, y]), track.points(o), atol=1e-6)
    lap = lap_time(np.column_stack([x, y]), car)
    assert summary["lap_time_s"] == pytest.approx(lap.time_s, rel=1e-8)
    assert summary["length_m"] == pytest.approx(lap.length_m, rel=1e-8)
    np.testing.assert_allclose(v, lap.v_mps, rtol=1e-8)
    np.testing.assert_allclose(k, lap.curvature_1pm, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(s, lap.s_m, rtol=1e-9, atol=1e-6)
    np.testing.assert_allclose(t, lap.t_s, rtol=1e-9, atol=1e-6)
    assert summary["lap_time_s"] < lap_time(track.xy, car).time_s  # it did optimize
    png = (oval_run / "plot.png").read_bytes()
    assert len(png) > 1000 and png[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(oval_run.parent.glob(".racingline-*"))


def test_laptime_of_written_line_matches_summary(oval_run, capsys):
    code, out, err = run(capsys, "laptime", "oval", "--car", "road",
                         "--line", oval_run / "line.csv", "--json")
    assert code == 0 and err == ""
    report = json.loads(out)
    summary = json.loads((oval_run / "summary.json").read_text())
    assert report["lap_time_s"] == pytest.approx(summary["lap_time_s"], rel=1e-6)
    assert report["length_m"] == pytest.approx(summary["length_m"], rel=1e-6)
    assert report["line"] == "line.csv" and report["points"] == builtin_track("oval").n


@pytest.mark.parametrize("standing", [False, True])
@pytest.mark.parametrize("car", ["formula", "gt", "road"])
def test_laptime_json(capsys, car, standing):
    argv = ["laptime", "club", "--car", car, "--json"] + (["--standing-start"] if standing
                                                         else [])
    code, out, err = run(capsys, *argv)
    assert code == 0 and err == ""
    report = json.loads(out)
    lap = lap_time(builtin_track("club").xy, Vehicle.preset(car), standing_start=standing)
    assert report["lap_time_s"] == pytest.approx(lap.time_s, rel=1e-12)
    assert report["length_m"] == pytest.approx(lap.length_m, rel=1e-12)
    assert report["v_max_mps"] == pytest.approx(lap.v_max_mps, rel=1e-12)
    assert report["mode"] == ("standing" if standing else "flying")
    assert report["track"] == "club" and report["vehicle"] == car


def test_laptime_text_and_car_file(tmp_path, capsys):
    car_file = tmp_path / "mycar.toml"
    car_file.write_text(toml_text(Vehicle.preset("gt"), name="mine", mu=1.2))
    code, out, err = run(capsys, "laptime", "oval", "--car", car_file)
    assert code == 0 and err == ""
    lap = lap_time(builtin_track("oval").xy, Vehicle.preset("gt").replace(mu=1.2))
    assert f"{lap.time_s:.3f} s" in out and "mine" in out


def test_laptime_reads_a_tum_track_file(tmp_path, capsys):
    path = write_track(tmp_path / "ring.csv", ring_rows(80, 60.0, 4.0))
    code, out, err = run(capsys, "laptime", path, "--car", "road", "--json")
    assert code == 0
    report = json.loads(out)
    lap = lap_time(circle(60.0, 80), Vehicle.preset("road"))
    assert report["track"] == "ring"
    assert report["lap_time_s"] == pytest.approx(lap.time_s, rel=1e-9)


def test_optimize_ga_seeded_is_reproducible(tmp_path, capsys):
    # from a zigzag (which the GA improves; the centre line it rarely does) a seed fixes the line
    oval, gt = builtin_track("oval"), Vehicle.preset("gt")
    lo, hi = oval.bounds(gt.width_m)
    zigzag = oval.points(np.where(np.arange(oval.n) % 2 == 0, lo, hi) * 0.5)
    start = tmp_path / "zigzag.csv"
    start.write_text("x_m,y_m\n" + "".join(f"{x!r},{y!r}\n" for x, y in zigzag.tolist()))
    runs = {}
    for name, seed, init in (("a", 4, [start]), ("b", 4, [start]), ("c", 5, [start]),
                             ("d", 4, ["centerline"]), ("e", 4, [])):
        code, out, err = run(capsys, "optimize", "oval", "--car", "gt", "--method", "ga",
                             "--generations", 4, "--population", 8, "--seed", seed,
                             *(["--init", *init] if init else []),
                             "--out", tmp_path / name, "--no-progress")
        assert code == 0, err
        runs[name] = (tmp_path / name / "line.csv").read_text()
        summary = json.loads((tmp_path / name / "summary.json").read_text())
        assert summary["method"] == "ga" and summary["seed"] == seed
        assert summary["init"] == (str(init[0]) if init else "default")
        assert summary["status"] == 0 and summary["message"]
    assert runs["a"] == runs["b"]
    assert runs["a"] != runs["c"]
    # never slower than the centre line, with --init centerline or with no --init at all
    centre = lap_time(oval.xy, gt).time_s
    for name in ("d", "e"):
        assert json.loads((tmp_path / name / "summary.json").read_text())["lap_time_s"] <= centre


def test_optimize_init_from_a_line_file(oval_run, tmp_path, capsys):
    """--init LINE.csv continues from a written line: never worse than it."""
    code, out, err = run(capsys, "optimize", "oval", "--car", "road", "--init",
                         oval_run / "line.csv", "--out", tmp_path / "again", "--no-progress")
    assert code == 0, err
    before = json.loads((oval_run / "summary.json").read_text())["lap_time_s"]
    after = json.loads((tmp_path / "again" / "summary.json").read_text())["lap_time_s"]
    assert after <= before * (1 + 1e-9)


def test_laptime_line_uses_the_track_grip(tmp_path, capsys):
    track = builtin_track("oval")
    rows = [f"{x!r},{y!r},{r!r},{left!r},0.8" for (x, y), r, left in
            zip(track.xy.tolist(), track.width_right_m.tolist(), track.width_left_m.tolist(),
                strict=True)]
    path = write_track(tmp_path / "wet.csv", rows, "x_m,y_m,w_tr_right_m,w_tr_left_m,mu_scale")
    assert main(["optimize", str(path), "--car", "road", "--out", str(tmp_path / "o"),
                 "--no-progress"]) == 0
    capsys.readouterr()
    code, out, err = run(capsys, "laptime", path, "--car", "road", "--line",
                         tmp_path / "o" / "line.csv", "--json")
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert json.loads(out)["lap_time_s"] == pytest.approx(summary["lap_time_s"], rel=1e-6)


def test_open_stage_from_the_command_line(tmp_path, capsys):
    """--open: a point-to-point stage from rest, for laptime and optimize, honest round trip."""
    stage = tmp_path / "stage.csv"
    rows = ring_rows()
    stage.write_text("x_m,y_m,w_tr_right_m,w_tr_left_m\n" + "\n".join(rows[: len(rows) // 2])
                     + "\n")
    code, out, err = run(capsys, "laptime", stage, "--car", "gt", "--open", "--json")
    assert code == 0, err
    centre = json.loads(out)
    assert centre["mode"] == "open"
    code, out, err = run(capsys, "optimize", stage, "--car", "gt", "--open", "--out",
                         tmp_path / "o", "--no-progress")
    assert code == 0, err
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["mode"] == "open"
    assert summary["lap_time_s"] < centre["lap_time_s"]
    code, out, err = run(capsys, "laptime", stage, "--car", "gt", "--open", "--json",
                         "--line", tmp_path / "o" / "line.csv")
    assert code == 0, err
    assert json.loads(out)["lap_time_s"] == summary["lap_time_s"]
    # without --open the half ring is not a loop, and the error says what to do
    code, out, err = run(capsys, "laptime", stage, "--car", "gt")
    assert code == 2 and "not a closed loop" in err and "--open" in err


def test_pins_from_the_command_line(tmp_path, capsys):
    pins = tmp_path / "pins.csv"
    pins.write_text("s_m,offset_m\n100,-3\n700,2.5\n")
    code, out, err = run(capsys, "optimize", "oval", "--car", "road", "--pins", pins, "--pin",
                         "400:1", "--method", "mincurv", "--out", tmp_path / "o", "--no-progress")
    assert code == 0, err
    offsets = np.loadtxt(tmp_path / "o" / "line.csv", delimiter=",", skiprows=1)[:, 3]
    for value in (-3.0, 2.5, 1.0):
        assert np.min(np.abs(offsets - value)) < 1e-9
    for bad, fragment in (("abc", "S_M:OFFSET_M"), ("100:99", "off the track")):
        code, out, err = run(capsys, "optimize", "oval", "--pin", bad, "--out", tmp_path / "x",
                             "--no-progress")
        assert code == 2 and fragment in err and err.count("\n") == 1
        assert not (tmp_path / "x").exists()


# ---------------------------------------------------------------- a line of another track


def _write_xy(path, xy):
    path.write_text("x_m,y_m\n" + "".join(f"{x!r},{y!r}\n" for x, y in xy.tolist()))
    return path


def test_a_line_of_another_track_is_an_error(oval_run, tmp_path, capsys):
    """The oval's line on club (or anywhere off club): one line naming the file, for laptime,
    drive and optimize --init; nothing written."""
    line = oval_run / "line.csv"
    for argv in (["laptime", "club", "--line", line],
                 ["drive", "club", "--line", line, "--laps", "1", "--out", tmp_path / "d",
                  "--no-progress"],
                 ["optimize", "club", "--init", line, "--out", tmp_path / "o",
                  "--no-progress"]):
        code, out, err = run(capsys, *argv)
        assert_one_line_error(code, out, err, str(line), "past the edge of track club",
                              "not a line of this track")
    assert not (tmp_path / "d").exists() and not (tmp_path / "o").exists()


def test_a_line_on_part_of_the_track_is_an_error(tmp_path, capsys):
    """A line on the track that runs only a fifth of it (out and back on the same road)."""
    track = builtin_track("club")
    k = track.n // 5
    there = track.points(np.full(track.n, 2.0))[:k]
    back = track.points(np.full(track.n, -2.0))[:k][::-1]
    line = _write_xy(tmp_path / "part.csv", np.vstack([there, back]))
    code, out, err = run(capsys, "laptime", "club", "--line", line)
    assert_one_line_error(code, out, err, "part.csv", "does not run the whole of track club")


def test_a_line_far_past_the_edge_names_its_line(tmp_path, capsys):
    track = builtin_track("club")
    off = np.zeros(track.n)
    off[100] = track.width_left_m[100] + 10.0  # 10 m past the left edge at one point
    line = _write_xy(tmp_path / "wide.csv", track.points(off))
    code, out, err = run(capsys, "laptime", "club", "--line", line)
    # the header is line 1, point 100 (from 0) is line 102
    assert_one_line_error(code, out, err, "wide.csv:102:", "10.0 m past the edge")


@pytest.mark.parametrize("past_m", [0.0, 1.0, 3.0])
def test_a_real_lap_a_little_wide_still_works(tmp_path, capsys, past_m):
    """Lines on the edge, or a few metres past it (kerbs, a car's centre past the edge) keep
    working: up to 1 m plus a quarter of the width (4 m on club)."""
    track = builtin_track("club")
    off = np.where(np.arange(track.n) % 50 < 25, track.width_left_m + past_m,
                   -track.width_right_m - past_m)
    line = _write_xy(tmp_path / "wide.csv", track.points(off))
    code, out, err = run(capsys, "laptime", "club", "--line", line, "--json")
    assert code == 0, err
    assert json.loads(out)["lap_time_s"] == lap_time(track.points(off),
                                                     Vehicle.preset("gt")).time_s


# ---------------------------------------------------------------- output folders


def test_each_command_has_its_own_default_folder(tmp_path, capsys, monkeypatch):
    """optimize writes ./out/optimize, drive ./out/drive: the drive no longer replaces the
    optimized line.csv (whose summary.json then no longer matched it)."""
    monkeypatch.chdir(tmp_path)
    code, out, err = run(capsys, "optimize", "oval", "--car", "road", "--no-progress")
    assert code == 0, err
    assert "-> out/optimize/" in out
    line = (tmp_path / "out" / "optimize" / "line.csv").read_text()
    code, out, err = run(capsys, "drive", "oval", "--car", "road", "--laps", "1",
                         "--line", tmp_path / "out" / "optimize" / "line.csv", "--no-progress")
    assert code == 0, err
    assert (tmp_path / "out" / "drive" / "telemetry.csv").exists()
    assert (tmp_path / "out" / "optimize" / "line.csv").read_text() == line
    assert not (tmp_path / "out" / "line.csv").exists()
    # `report out` takes the run folders in it; the one-lap drive's lap ends with the
    # telemetry (its last row was repeated once, a zero time step: a NaN warning)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        code, out, err = run(capsys, "report", tmp_path / "out", "-o", tmp_path / "r.html")
    assert code == 0, err
    assert "4 laps" in out  # the drive, its planned line, the optimized line, the centre line


def test_another_commands_folder_needs_force(oval_run, tmp_path, capsys):
    folder = tmp_path / "run"
    assert run(capsys, "optimize", "oval", "--car", "road", "--out", folder,
               "--no-progress")[0] == 0
    before = {p.name: p.read_bytes() for p in folder.iterdir()}
    code, out, err = run(capsys, "drive", "oval", "--car", "road", "--laps", "1", "--line",
                         folder / "line.csv", "--out", folder, "--no-progress")
    assert_one_line_error(code, out, err, str(folder), "`racingline optimize`", "--force")
    assert {p.name: p.read_bytes() for p in folder.iterdir()} == before
    code, out, err = run(capsys, "drive", "oval", "--car", "road", "--laps", "1", "--line",
                         oval_run / "line.csv", "--out", folder, "--force", "--no-progress")
    assert code == 0, err
    # the optimize run's files are gone: the folder is the drive's alone
    assert sorted(p.name for p in folder.iterdir()) == ["drive.png", "laps.json", "line.csv",
                                                        "telemetry.csv", "track.csv"]
    # the same command replaces its own run without --force
    code, out, err = run(capsys, "drive", "oval", "--car", "road", "--laps", "1", "--line",
                         oval_run / "line.csv", "--out", folder, "--no-progress")
    assert code == 0, err
    assert not list(tmp_path.rglob(".racingline-*"))


def _help(capsys, command):
    with pytest.raises(SystemExit):
        main([command, "--help"])
    return " ".join(capsys.readouterr().out.split())


def test_help_tells_the_code_defaults(capsys):
    """The defaults the help texts name are the code's (--min-step-m said 0.02, the code
    0.001; --margin-m left out the formula car's thesis margin)."""
    import inspect

    from racingline.optimize import curvature, genetic, linear, spring
    from racingline.sim import LINE_MARGIN_M, driver

    def default(fn, name):
        return inspect.signature(fn).parameters[name].default

    text = _help(capsys, "optimize")
    assert f"last step (linear, {default(linear.run, 'min_step_m'):g})" in text
    assert f"first step (linear, {default(linear.run, 'step_m')})" in text
    assert f"generations (ga, {default(genetic.run, 'generations')})" in text
    assert f"population size (ga, {default(genetic.run, 'population')})" in text
    assert default(curvature.run_mincurv, "iterations") == 1
    assert default(curvature.run_shortest, "iterations") == 1
    assert f"(default 1) or steps of spring ({default(spring.run, 'iterations')})" in text
    text = _help(capsys, "drive")
    assert f"default {LINE_MARGIN_M:g} m for the tracking driver" in text
    assert f"{driver.THESIS_MARGIN_M:g} m, {driver.THESIS_MARGIN_BY_CAR['formula']:g} m " \
        "with the formula preset" in text
    assert set(driver.THESIS_MARGIN_BY_CAR.values()) == {driver.THESIS_MARGIN_M,
                                                         driver.THESIS_MARGIN_BY_CAR["formula"]}


# ---------------------------------------------------------------- Ctrl-C


@pytest.mark.parametrize("delay_s", [0.3, 1.0, 2.5])
def test_ctrl_c_at_any_moment(tmp_path, delay_s):
    """SIGINT during the imports, numba's compilation or the run: the message, exit 130, no
    traceback, nothing written (started as the console script starts it; the delay counts
    from its `from racingline.cli import main`, so that a slow interpreter start on a busy
    machine does not decide the test)."""
    import signal
    import subprocess
    import sys
    import time

    out_dir = tmp_path / "o"
    script = ("import sys; print('start', flush=True); from racingline.cli import main; "
              "sys.exit(main())")
    # with SIGINT's default, as from a terminal: a shell's background job (`cmd &` without job
    # control) ignores SIGINT, Python then never raises KeyboardInterrupt, and the run goes on
    proc = subprocess.Popen(
        [sys.executable, "-c", script, "optimize", "club", "--method", "ga", "--generations",
         "100000", "--out", str(out_dir), "--no-progress"], stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    assert proc.stdout.readline() == "start\n"
    time.sleep(delay_s)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    assert err.strip() == "racingline: interrupted; nothing written"
    assert not out_dir.exists() and not list(tmp_path.glob(".racingline-*"))


def test_drive_video_shows_its_progress(tmp_path, capsys, monkeypatch):
    """--video draws for about as long as the drive took: a bar counts its frames."""
    import functools

    from racingline.report import drive as report_drive

    monkeypatch.setattr(report_drive, "write_video",
                        functools.partial(report_drive.write_video, speedup=40.0))
    code, out, err = run(capsys, "drive", "oval", "--car", "formula", "--laps", "1", "--video",
                         "--out", tmp_path / "d")
    assert code == 0, err
    frames = re.findall(r"video:.*?(\d+)/(\d+) \[", err)
    assert frames and frames[-1][0] == frames[-1][1] and int(frames[-1][1]) > 5
    assert (tmp_path / "d" / "drive.gif").exists()
