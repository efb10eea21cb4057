"""Sweeps (racingline.sweep): the grid's parsing and its one-line errors; a small real sweep on
the built-ins whose lap times are `optimize`'s, grow with mass and record the failing cells;
resuming (only the missing cells are computed, after a deletion or a Ctrl-C); the same table
on a Dask cluster of two worker processes as in one process; and the CLI's files and errors."""

from __future__ import annotations

import shutil

import numpy as np
import pandas as pd
import pytest

import racingline.sweep as sw
from racingline.circuits import builtin_track
from racingline.cli import main
from racingline.errors import InputError
from racingline.optimize import optimize
from racingline.vehicle import Vehicle

TRACKS = ["club", "oval"]
#: 2 tracks x gt x 3 masses x 2 widths: club is 11-12 m wide, so width 13 m fails there
VARY = ["mass_kg=1200:1400:100", "width_m=2:13:11"]


def without_runtime(table: pd.DataFrame) -> pd.DataFrame:
    return table.drop(columns=["runtime_s"])


@pytest.fixture(scope="module")
def single(tmp_path_factory):
    """The small sweep in this process, with its output folder."""
    out = tmp_path_factory.mktemp("sweep") / "out"
    table = sw.sweep(TRACKS, ["gt"], VARY, out=out, scheduler="single", progress=False)
    return table, out


# ---------------------------------------------------------------- the grid


def test_parse_vary_grid():
    assert sw.parse_vary("mass_kg=600:800:20").values == tuple(600.0 + 20 * i
                                                               for i in range(11))
    # STOP off the grid: the last value is the grid's last below it
    assert sw.parse_vary("mass_kg=600:810:20").values[-1] == 800.0
    assert sw.parse_vary("mass_kg=600:600:20").values == (600.0,)
    # no float noise of START + i STEP: 1.1, 1.2, 1.3 exactly as written
    assert sw.parse_vary(" mu = 1.0:1.3:0.1").values == (1.0, 1.1, 1.2, 1.3)
    axes = sw.grid_axes({"power_kw": [400, 300, 400]})
    assert axes == [sw.Axis("power_kw", (300.0, 400.0))]
    assert set(sw.VARY_KEYS) == {"width_m", "mass_kg", "mu", "power_kw", "frontal_area_m2",
                                 "drag_coefficient", "downforce_coefficient"}


@pytest.mark.parametrize("vary, fragments", [
    (["mass_kg"], ["expected KEY=START:STOP:STEP"]),
    (["mass_kg=600:800"], ["expected KEY=START:STOP:STEP"]),
    (["mass_kg=600:800:20:1"], ["expected KEY=START:STOP:STEP"]),
    (["mass=600:800:20"], ["unknown key 'mass'", "did you mean 'mass_kg'"]),
    (["name=1:2:1"], ["unknown key 'name'"]),
    (["mass_kg=a:800:20"], ["must be numbers"]),
    (["mass_kg=600:nan:20"], ["must be finite"]),
    (["mass_kg=600:800:0"], ["STEP must be positive"]),
    (["mass_kg=600:800:-20"], ["STEP must be positive"]),
    (["mass_kg=800:600:20"], ["below START"]),
    (["mass_kg=0:1e9:1"], ["more than"]),
    (["mass_kg=600:800:20", "mass_kg=1:2:1"], ["given twice"]),
])
def test_bad_vary_is_one_line_error_before_anything_runs(vary, fragments, tmp_path,
                                                         monkeypatch):
    monkeypatch.setattr(sw, "optimize", pytest.fail)
    with pytest.raises(InputError) as err:
        sw.sweep(["oval"], ["gt"], vary, out=tmp_path / "out", scheduler="single",
                 progress=False)
    text = str(err.value)
    assert "\n" not in text
    for fragment in fragments:
        assert fragment in text, (fragment, text)
    assert not (tmp_path / "out").exists()


def test_bad_tracks_cars_and_options_fail_before_anything_runs(tmp_path, monkeypatch):
    monkeypatch.setattr(sw, "optimize", pytest.fail)
    cases = [(dict(tracks=["nope"]), "unknown track 'nope'"),
             (dict(cars=["nope"]), "unknown vehicle 'nope'"),
             (dict(tracks=["oval", "oval"]), "two tracks named 'oval'"),
             (dict(method="nope"), "unknown method 'nope'"),
             (dict(options={"nope": 1}), "has no option 'nope'"),
             (dict(workers=0), "workers must be at least 1"),
             (dict(workers=2, scheduler="tcp://127.0.0.1:1"), "either it or a scheduler")]
    for change, fragment in cases:
        kw = {"tracks": ["oval"], "cars": ["gt"], **change}
        with pytest.raises(InputError, match=fragment):
            sw.sweep(kw.pop("tracks"), kw.pop("cars"), ["mass_kg=1:2:1"], progress=False,
                     out=tmp_path / "out", **kw)
    assert not (tmp_path / "out").exists()


# ---------------------------------------------------------------- a real sweep


def test_sweep_lap_times_are_optimizes_and_grow_with_mass(single):
    table, out = single
    assert list(table.columns) == ["track", "car", "mass_kg", "width_m", "lap_time_s",
                                   "top_speed_mps", "runtime_s", "status", "message",
                                   "line_file"]
    assert len(table) == 12 and table.attrs["computed"] == 12 and table.attrs["failed"] == 3
    # the grid's order: tracks as given, then each key's values ascending, the first slowest
    assert list(table["track"]) == ["club"] * 6 + ["oval"] * 6
    assert list(table["mass_kg"][:6]) == [1200.0, 1200.0, 1300.0, 1300.0, 1400.0, 1400.0]
    assert list(table["width_m"][:2]) == [2.0, 13.0]
    gt = Vehicle.preset("gt")
    for row in table[table["status"] != "error"].itertuples():
        res = optimize(builtin_track(row.track), gt.replace(mass_kg=row.mass_kg,
                                                          width_m=row.width_m))
        assert row.lap_time_s == res.time_s
        assert row.top_speed_mps == res.lap.v_max_mps
        assert row.status == "ok" and row.message == res.message
        line = pd.read_csv(out / row.line_file)
        np.testing.assert_array_equal(line[["x_m", "y_m"]].to_numpy(), res.points)
    for (track, width), rows in table.groupby(["track", "width_m"]):
        if track == "club" and width == 13.0:
            continue
        assert (np.diff(rows.sort_values("mass_kg")["lap_time_s"]) > 0).all(), (track, width)
    failed = table[table["status"] == "error"]
    assert list(zip(failed["track"], failed["width_m"], strict=True)) == [("club", 13.0)] * 3
    for row in failed.itertuples():
        assert "narrower than the car (13.00 m)" in row.message and "\n" not in row.message
        assert np.isnan(row.lap_time_s) and row.line_file == ""
    # the files: the table (parquet and csv alike), a plot per key, a line per good cell
    pd.testing.assert_frame_equal(sw.read_sweep(out), table)
    csv = pd.read_csv(out / "sweep.csv", keep_default_na=False,
                      na_values={"lap_time_s": [""], "top_speed_mps": [""]})
    pd.testing.assert_frame_equal(csv.astype(table.dtypes.to_dict()), table)
    assert (out / "mass_kg.png").stat().st_size > 0 and (out / "width_m.png").is_file()
    assert len(list((out / "lines").glob("*.csv"))) == 9
    assert not list(out.rglob(".racingline-*"))


def test_failing_mass_is_recorded(tmp_path):
    table = sw.sweep(["oval"], ["gt"], {"mass_kg": [0.0, 1300.0]}, scheduler="single",
                     progress=False)
    assert list(table["status"]) == ["error", "ok"]
    assert "'mass_kg' must be a positive finite number" in table["message"][0]


# ---------------------------------------------------------------- resuming


def counting(monkeypatch) -> list:
    """Count the optimizations (of the single-process path)."""
    calls = []

    def counted(*args, **kwargs):
        calls.append(args[0].name)
        return optimize(*args, **kwargs)

    monkeypatch.setattr(sw, "optimize", counted)
    return calls


def test_resume_computes_only_missing_cells(single, tmp_path, monkeypatch):
    table, first = single
    out = tmp_path / "out"
    shutil.copytree(first, out)
    cells = sorted((out / "cells").glob("*.json"))
    (out / "cells" / "oval_gt_mass_kg=1300_width_m=2.json").unlink()
    (out / "cells" / "club_gt_mass_kg=1400_width_m=13.json").unlink()  # a failed cell
    (out / "lines" / "club_gt_mass_kg=1200_width_m=2.csv").unlink()  # its record stays
    calls = counting(monkeypatch)
    again = sw.sweep(TRACKS, ["gt"], VARY, out=out, scheduler="single", progress=False)
    assert again.attrs["computed"] == 3 and again.attrs["kept"] == 9
    assert sorted(calls) == ["club", "club", "oval"]
    pd.testing.assert_frame_equal(without_runtime(again), without_runtime(table))
    assert sorted((out / "cells").glob("*.json")) == cells
    # other inputs under the same names are computed again: other settings of the method
    calls.clear()
    more = sw.sweep(TRACKS, ["gt"], VARY, out=out, scheduler="single", progress=False,
                    method="mintime", options={"levels": 2})
    assert more.attrs["computed"] == 12 and len(calls) == 12


def test_interrupted_sweep_keeps_cells_and_resumes(tmp_path, monkeypatch, capsys):
    out = tmp_path / "out"
    calls = []

    def interrupted(*args, **kwargs):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return optimize(*args, **kwargs)

    monkeypatch.setattr(sw, "optimize", interrupted)
    code = main(["sweep", "--tracks", "oval", "--cars", "gt", "--vary",
                 "mass_kg=1200:1500:100", "--workers", "1", "--out", str(out), "--no-progress"])
    _, err = capsys.readouterr()
    assert code == 130
    assert err == f"racingline: interrupted; 2 of 4 cells done, kept in {out} (run again to " \
        "resume)\n"
    kept = sw.read_sweep(out)
    assert list(kept["mass_kg"]) == [1200.0, 1300.0] and len(list(out.glob("cells/*"))) == 2
    calls.clear()
    table = sw.sweep(["oval"], ["gt"], ["mass_kg=1200:1500:100"], out=out, workers=1,
                     progress=False)
    assert len(calls) == 2 and table.attrs["computed"] == 2
    assert list(table["status"]) == ["ok"] * 4
    pd.testing.assert_frame_equal(table.iloc[:2], kept)


# ---------------------------------------------------------------- on Dask


def test_local_cluster_of_two_processes_gives_the_single_table(single, tmp_path, monkeypatch):
    import distributed  # a dependency of the package (dask[distributed])
    table, first = single
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        out = tmp_path / "out"
        on = sw.sweep(TRACKS, ["gt"], VARY, out=out, scheduler=cluster.scheduler_address,
                      progress=False)
        assert on.attrs["scheduler"] == cluster.scheduler_address
        assert on.attrs["workers"] == 2
        pd.testing.assert_frame_equal(without_runtime(on), without_runtime(table))
        for line in (first / "lines").glob("*.csv"):
            assert (out / "lines" / line.name).read_bytes() == line.read_bytes()
        # the environment's scheduler, when neither scheduler nor workers is given
        monkeypatch.setenv("DASK_SCHEDULER_ADDRESS", cluster.scheduler_address)
        small = sw.sweep(["oval"], ["gt"], ["mass_kg=1200:1300:100"], progress=False)
        assert small.attrs["scheduler"] == cluster.scheduler_address
        pd.testing.assert_frame_equal(without_runtime(small),
                                      without_runtime(table.iloc[6:10:2].reset_index(
                                          drop=True).drop(columns="width_m")).assign(
                                          line_file=""))


def test_default_is_a_local_cluster(monkeypatch):
    monkeypatch.delenv("DASK_SCHEDULER_ADDRESS", raising=False)
    on = sw.sweep(["oval"], ["gt"], ["mass_kg=1200:1300:100"], workers=2, progress=False)
    assert on.attrs["scheduler"] == "local" and on.attrs["workers"] == 2
    one = sw.sweep(["oval"], ["gt"], ["mass_kg=1200:1300:100"], workers=1, progress=False)
    assert one.attrs["scheduler"] == "single"
    pd.testing.assert_frame_equal(without_runtime(on), without_runtime(one))


# ---------------------------------------------------------------- the CLI


def test_cli_writes_table_plot_and_lines(tmp_path, capsys):
    out = tmp_path / "out"
    code = main(["sweep", "--tracks", "oval", "--cars", "gt,road", "--vary",
                 "mass_kg=1200:1300:100", "--workers", "1", "--out", str(out),
                 "--no-progress"])
    text, err = capsys.readouterr()
    assert code == 0, err
    assert text.startswith("sweep: 4 cells (4 computed), 0 failed, ")
    assert f"-> {out}/ (sweep.parquet, sweep.csv, mass_kg.png, lines/)" in text
    table = pd.read_parquet(out / "sweep.parquet")
    assert list(table["car"]) == ["gt", "gt", "road", "road"]
    assert len(pd.read_csv(out / "sweep.csv")) == 4
    assert (out / "mass_kg.png").stat().st_size > 0
    assert len(list((out / "lines").glob("*.csv"))) == 4


@pytest.mark.parametrize("argv, fragment", [
    (["--vary", "mass_kg=1:2"], "expected KEY=START:STOP:STEP"),
    (["--vary", "weight=1:2:1"], "unknown key 'weight'"),
    (["--tracks", "nope"], "unknown track 'nope'"),
    (["--cars", "nope"], "unknown vehicle 'nope'"),
    (["--workers", "0"], "workers must be at least 1"),
    (["--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "either it or a scheduler"),
    (["--method", "nope"], "invalid choice"),
])
def test_cli_bad_input_is_exit_2_one_line(tmp_path, capsys, argv, fragment):
    out = tmp_path / "out"
    base = {"--tracks": "oval", "--vary": "mass_kg=1200:1300:100"}
    for flag, value in zip(argv[::2], argv[1::2], strict=True):
        base[flag] = value
    code = main(["sweep", *[a for kv in base.items() for a in kv], "--out", str(out),
                 "--no-progress"])
    text, err = capsys.readouterr()
    assert code == 2 and text == ""
    assert err.startswith("racingline: error: ") and err.count("\n") == 1, err
    assert fragment in err
    assert not out.exists()
