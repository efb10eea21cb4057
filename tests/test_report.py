"""The report (issue 6): laps timed on the track's stations, corners, the HTML file, GPS input,
tracks from GPS and a recorded lap compared with the optimum."""

from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
import time
import urllib.request

import numpy as np
import pytest
from pyproj import Geod

from racingline.circuits import builtin_track
from racingline.cli import main
from racingline.demo import write_demo_recording
from racingline.gps import GeoOrigin, read_recording, track_from_gps, write_gpx
from racingline.optimize import optimize
from racingline.report.html import report_data, write_report
from racingline.report.runs import path_lap
from racingline.report.timing import corners, lap_timing, project_path, sector_times
from racingline.sim import drive
from racingline.vehicle import Vehicle

GT = Vehicle.preset("gt")


@pytest.fixture(scope="module")
def club_opt():
    track = builtin_track("club")
    return track, optimize(track, GT)


def _rotated(result, k):
    """The optimized line as a path starting at vertex k, closed, with its times."""
    lap, xy = result.lap, result.points
    pts = np.vstack([xy[k:], xy[:k], xy[k:k + 1]])
    t = np.concatenate([lap.t_s[k:] - lap.t_s[k], lap.time_s - lap.t_s[k] + lap.t_s[:k],
                        [lap.time_s]])
    v = np.concatenate([lap.v_mps[k:], lap.v_mps[:k], lap.v_mps[k:k + 1]])
    return pts, t, v


def test_projection_recovers_offsets_and_lap_time(club_opt):
    track, res = club_opt
    pts, t, v = _rotated(res, 0)
    s, off = project_path(track, pts)
    # vertex i lies on track normal i; the projection measures to the nearest segment
    assert np.allclose(off[:-1], res.offsets, atol=0.05)
    assert (np.diff(s) > 0).all() and abs(s[-1] - s[0] - track.length_m) < 1e-6
    timing = lap_timing(track, s, t, v, periodic=True)
    # the stations are the centre line's: the line's own times interpolated there
    assert timing.lap_time_s == pytest.approx(res.time_s, rel=5e-4)
    assert timing.t_s[0] == 0.0 and (np.diff(timing.t_s) > 0).all()


def test_timing_does_not_depend_on_where_the_path_starts(club_opt):
    track, res = club_opt
    def timed(k, periodic):
        pts, t, v = _rotated(res, k)
        return lap_timing(track, project_path(track, pts)[0], t, v, periodic=periodic)

    ref = timed(0, True)
    for k in (37, 300, 350, 544):
        other = timed(k, True)
        assert other.lap_time_s == pytest.approx(ref.lap_time_s, abs=1e-9)
        assert np.allclose(other.t_s, ref.t_s, atol=1e-9)
        # as an open recording of one lap, the lap from the first station past its start is
        # completed over the few metres `ext` beyond its end at the rate its station grew
        # over its last step; the lap truly goes on as it began, at its first step's rate, so
        # the error is at most ext times the difference of their inverses (at club's exit at
        # vertex 300 the car's speed, the old extension, erred by 4.7 ms: the line runs off
        # the centre line there, so its station grows faster than the car moves)
        pts, t, _ = _rotated(res, k)
        s = project_path(track, pts)[0]
        s0 = s[0] % track.length_m
        ext = (track.s_m[np.searchsorted(track.s_m, s0) % track.n] - s0) % track.length_m
        slow_first = (t[1] - t[0]) / (s[1] - s[0])
        slow_last = (t[-1] - t[-2]) / (s[-1] - s[-2])
        bound = 1.05 * ext * abs(slow_last - slow_first) + 1e-6  # 5 %: the rate varies
        assert abs(timed(k, False).lap_time_s - ref.lap_time_s) <= bound


def test_short_or_backward_paths_are_errors(club_opt):
    track, res = club_opt
    pts, t, v = _rotated(res, 0)
    s, _ = project_path(track, pts)
    with pytest.raises(Exception, match="less than one lap"):
        lap_timing(track, s[:300], t[:300], v[:300])


def test_corners_of_the_oval_and_club():
    oval = builtin_track("oval")
    cs = corners(oval)
    assert len(cs) == 2  # two 180-degree turns
    assert {c.direction for c in cs} == {"left"}
    club = corners(builtin_track("club"))
    assert len(club) == 7
    # sectors tile the lap
    assert all(a.sector_end_m == pytest.approx(b.sector_start_m)
               for a, b in zip(club, club[1:] + club[:1], strict=True))


def test_sector_times_add_up_to_the_lap(club_opt):
    track, res = club_opt
    pts, t, v = _rotated(res, 120)
    timing = lap_timing(track, project_path(track, pts)[0], t, v, periodic=True)
    for vref in (None, timing.v_mps):
        st = sector_times(timing, track, corners(track, vref))
        assert st.sum() == pytest.approx(timing.lap_time_s, abs=1e-9)
        assert (st > 0).all()


def test_geo_projection_round_trip_and_true_distances():
    o = GeoOrigin(46.05, 14.47)
    rng = np.random.default_rng(3)
    xy = rng.uniform(-3000, 3000, (50, 2))
    lat, lon = o.to_latlon(xy)
    assert np.allclose(o.to_xy(lat, lon), xy, atol=1e-6)
    # metres in the projection are metres on the ellipsoid (a few km from the origin)
    _, _, dist = Geod(ellps="WGS84").inv(lon[:-1], lat[:-1], lon[1:], lat[1:])
    assert np.allclose(np.hypot(*np.diff(xy, axis=0).T), dist, rtol=2e-4)


def test_read_recordings(tmp_path):
    o = GeoOrigin(46.05, 14.47)
    xy = np.column_stack([np.linspace(0, 300, 31), 10 * np.sin(np.linspace(0, 3, 31))])
    t = np.linspace(0, 6, 31)
    write_gpx(tmp_path / "a.gpx", xy, t, o)
    rec, _ = read_recording(tmp_path / "a.gpx", o)
    assert np.allclose(rec.xy, xy, atol=1e-6) and np.allclose(rec.t_s, t, atol=1e-6)
    lat, lon = o.to_latlon(xy)
    (tmp_path / "b.csv").write_text("lat,lon,t\n" + "\n".join(
        f"{a:.12f},{b:.12f},{c:.3f}" for a, b, c in zip(lat, lon, t + 100.0, strict=True)) + "\n")
    rec, _ = read_recording(tmp_path / "b.csv", o)
    assert np.allclose(rec.xy, xy, atol=1e-6) and rec.t_s[0] == 0.0
    (tmp_path / "c.csv").write_text("x_m,y_m,t_s\n0,0,0\n1,0,1\n2,0,0.5\n3,0,3\n")
    with pytest.raises(Exception, match="time goes backwards at point 3"):
        read_recording(tmp_path / "c.csv")
    (tmp_path / "d.csv").write_text("a,b\n0,0\n1,0\n2,0\n3,0\n")
    with pytest.raises(Exception, match="unknown column|needs columns"):
        read_recording(tmp_path / "d.csv")


def test_track_from_gps_recovers_the_centre_line(tmp_path):
    club = builtin_track("club")
    o = GeoOrigin(46.05, 14.47)
    rng = np.random.default_rng(11)
    write_gpx(tmp_path / "centre.gpx", club.xy + rng.normal(0, 0.3, club.xy.shape), None, o)
    track, origin = track_from_gps(tmp_path / "centre.gpx", width_m=12.0)
    assert track.closed and np.allclose(track.width_m, 12.0)
    assert track.length_m == pytest.approx(club.length_m, rel=5e-3)
    from scipy.spatial import cKDTree
    d = cKDTree(club.xy).query(o.to_xy(*origin.to_latlon(track.xy)))[0]  # in the club's metres
    assert np.sqrt(np.mean(d**2)) < 1.5  # within the 5 m spacing's chord error and the noise
    # an open path is refused
    write_gpx(tmp_path / "open.gpx", club.xy[:300], None, o)
    with pytest.raises(Exception, match="not a closed loop"):
        track_from_gps(tmp_path / "open.gpx", width_m=12.0)


def _run(args, capsys):
    code = main(args)
    out = capsys.readouterr()
    return code, out.out, out.err


def test_report_cli_writes_one_self_contained_file(tmp_path, capsys):
    a, b, c = tmp_path / "a", tmp_path / "b", tmp_path / "c"
    assert _run(["optimize", "club", "--out", str(a), "--no-progress"], capsys)[0] == 0
    assert _run(["optimize", "club", "--method", "mincurv", "--out", str(b), "--no-progress"],
                capsys)[0] == 0
    assert _run(["drive", "club", "--laps", "2", "--out", str(c), "--no-progress"],
                capsys)[0] == 0
    out = tmp_path / "r.html"
    code, text, _ = _run(["report", str(a), str(b), str(c), "-o", str(out)], capsys)
    assert code == 0 and "club" in text
    html = out.read_text()
    # offline: no script or style from elsewhere (the browser test checks no request is made)
    assert not re.search(r"<script[^>]+src=", html) and not re.search(r"<link[^>]+href=", html)
    data = json.loads(re.search(r"const REPORT = (.*?);</script>", html, re.S).group(1))
    names = [lap["name"] for lap in data["laps"]]
    assert names == ["mintime", "mincurv", "drive (tracking)", "planned line", "centre line"]
    summary = json.loads((a / "summary.json").read_text())
    mint = data["laps"][0]
    assert mint["lap_time_s"] == pytest.approx(summary["lap_time_s"], rel=5e-4)
    assert sum(mint["sectors_s"]) == pytest.approx(mint["lap_time_s"], abs=1e-3)
    drive_lap = data["laps"][2]
    laps = json.loads((c / "laps.json").read_text())
    assert drive_lap["lap_time_s"] == pytest.approx(laps["best_lap_s"], abs=0.02)
    assert "replay" in drive_lap and len(drive_lap["replay"]["t_s"]) > 100
    assert {"gear", "throttle", "brake"} <= set(drive_lap["ch"])
    assert data["laps"][4]["lap_time_s"] > data["laps"][1]["lap_time_s"] > mint["lap_time_s"]


def test_report_cli_errors(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    code, _, err = _run(["report", str(tmp_path / "empty")], capsys)
    assert code == 2 and "no track.csv" in err and len(err.strip().splitlines()) == 1
    code, _, err = _run(["report", str(tmp_path / "nope")], capsys)
    assert code == 2 and "no such run folder" in err
    a, b = tmp_path / "a", tmp_path / "b"
    _run(["optimize", "club", "--out", str(a), "--no-progress"], capsys)
    _run(["optimize", "oval", "--out", str(b), "--no-progress"], capsys)
    code, _, err = _run(["report", str(a), str(b), "-o", str(tmp_path / "r.html")], capsys)
    assert code == 2 and "another track" in err and not (tmp_path / "r.html").exists()


def test_compare_finds_the_corners_where_the_line_differs(tmp_path, capsys):
    # the simulator's drive of a line that leaves the optimum in T2 and T5 of club (there it
    # follows the centre line), as 10 Hz GPX with 0.7 m of noise, and the centre line as GPX
    changed = write_demo_recording(tmp_path, "club", "gt", ("T2", "T5"))
    code, text, err = _run(["track", "from-gps", str(tmp_path / "centre.gpx"), "--width-m", "12",
                            "--out", str(tmp_path / "club_gps.csv")], capsys)
    assert code == 0, err
    assert (tmp_path / "club_gps.geo.json").exists()
    out = tmp_path / "cmp"
    code, text, err = _run(["compare", str(tmp_path / "club_gps.csv"),
                            str(tmp_path / "recorded.gpx"), "--car", "gt", "--reference", "drive",
                            "--out", str(out), "--no-progress"], capsys)
    assert code == 0, err
    res = json.loads((out / "compare.json").read_text())
    rows = {r["corner"]: r for r in res["corners"]}
    worst = res["worst"][:2]
    # the two corners that lose most are the two whose sectors hold the changes
    hit = {name for name, r in rows.items() for m in changed
           if r["sector_start_m"] <= m <= r["sector_end_m"]}
    assert set(worst) == hit and len(hit) == 2
    # they lose far more than any other corner, and the corners' losses add up to the lap's
    others = [r["lost_s"] for n, r in rows.items() if n not in hit]
    assert min(rows[n]["lost_s"] for n in hit) > 3 * max(max(others), 0.05)
    assert sum(r["lost_s"] for r in res["corners"]) == pytest.approx(res["lost_s"], abs=1e-3)
    assert (out / "report.html").exists() and worst[0] in text


def test_compare_errors(tmp_path, capsys):
    o = GeoOrigin(46.05, 14.47)
    write_gpx(tmp_path / "r.gpx", builtin_track("club").xy, np.arange(545.0), o)
    code, _, err = _run(["compare", "club", str(tmp_path / "r.gpx"), "--no-progress"], capsys)
    assert code == 2 and "geo origin" in err
    (tmp_path / "short.csv").write_text("x_m,y_m,t_s\n0,0,0\n10,0,1\n20,0,2\n30,0,3\n")
    code, _, err = _run(["compare", "club", str(tmp_path / "short.csv"), "--no-progress"],
                        capsys)
    assert code == 2 and "less than one lap" in err
    (tmp_path / "bad.gpx").write_text("<gpx")
    code, _, err = _run(["compare", "club", str(tmp_path / "bad.gpx")], capsys)
    assert code == 2 and "bad.gpx: not a valid GPX file" in err
    (tmp_path / "bad.csv").write_text("lat,lon,foo\n1,2,3\n")
    code, _, err = _run(["compare", "club", str(tmp_path / "bad.csv")], capsys)
    assert code == 2 and "bad.csv:1: unknown column 'foo'" in err
    code, _, err = _run(["track", "from-gps", str(tmp_path / "r.gpx"), "--width-m", "nan"],
                        capsys)
    assert code == 2 and "--width-m must be a positive number" in err


def test_path_lap_of_a_drive_matches_its_lap_time():
    track = builtin_track("oval")
    r = drive(track, GT, laps=3)
    tele = r.telemetry
    sel = np.flatnonzero(tele["lap"] == 1)
    sel = np.append(sel, sel[-1] + 1)
    lap = path_lap(track, "d", "drive", "-", np.column_stack([tele["x_m"][sel], tele["y_m"][sel]]),
                   tele["t_s"][sel], v=tele["v_mps"][sel], yaw=tele["yaw_rad"][sel])
    # a lap by the track's start/finish line, not the driven line's: the same to a few ms
    assert lap.lap_time_s == pytest.approx(r.lap_times_s[1], abs=0.02)
    # the lateral acceleration (speed times yaw rate) is v^2 kappa of the path, mid-turn (the
    # stations of the top fifth of |a_y|: a single sample's peak is a transient)
    path = track.xy + lap.st["offset_m"][:, None] * track.normals
    kap = _curvature(path)
    ay = np.abs(lap.st["ay_g"]) * 9.80665
    turn = ay >= np.quantile(ay, 0.8)
    ratio = ay[turn] / (lap.st["v_mps"][turn] ** 2 * np.abs(kap[turn]))
    assert float(np.median(ratio)) == pytest.approx(1.0, rel=0.1)


def _curvature(xy):
    prv, nxt = np.roll(xy, 1, axis=0), np.roll(xy, -1, axis=0)
    e1, e2 = xy - prv, nxt - xy
    cross = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    return 2.0 * cross / (np.hypot(*e1.T) * np.hypot(*e2.T) * np.hypot(*(nxt - prv).T))


def test_view_serves_the_report(tmp_path):
    a = tmp_path / "a"
    assert main(["optimize", "oval", "--out", str(a), "--no-progress"]) == 0
    # started with SIGINT ignored, as a shell's background job is: Ctrl-C must still stop it
    proc = subprocess.Popen([sys.executable, "-m", "racingline.cli", "view", str(a),
                             "--no-browser"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    try:
        line = proc.stdout.readline()
        url = re.search(r"http://\S+", line).group(0)
        html = urllib.request.urlopen(url, timeout=10).read().decode()
        assert "const REPORT" in html
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            code = proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            raise
    assert code == 130
    time.sleep(0.1)


def test_report_data_names_duplicates(club_opt, tmp_path):
    track, res = club_opt
    pts, t, v = _rotated(res, 0)
    a = path_lap(track, "mintime", "line", str(tmp_path / "x"), pts[:-1], t, v=v[:-1],
                 closed=True)
    b = path_lap(track, "mintime", "line", str(tmp_path / "y"), pts[:-1], t, v=v[:-1],
                 closed=True)
    data = report_data(track, [a, b])
    assert [lap["name"] for lap in data["laps"]] == ["mintime [x]", "mintime [y]"]
    write_report(tmp_path / "r.html", track, [a, b])
    assert not (tmp_path / ".r.html.tmp").exists()


def test_a_pinned_and_a_free_line_compare(tmp_path, capsys):
    """Pins move vertices (the pinned run's track differs): the report times both lines on the
    track's own stations, whichever comes first, and also reads a pinned run folder whose
    track.csv holds the moved vertices (as older versions wrote it)."""
    free, pinned = tmp_path / "free", tmp_path / "pinned"
    assert _run(["optimize", "club", "--out", str(free), "--no-progress"], capsys)[0] == 0
    assert _run(["optimize", "club", "--pin", "500:2", "--pin", "1500:-3", "--out",
                 str(pinned), "--no-progress"], capsys)[0] == 0
    times = {f: json.loads((f / "summary.json").read_text())["lap_time_s"]
             for f in (free, pinned)}
    assert times[pinned] > times[free]  # the pins cost time: two different lines
    track = builtin_track("club")
    moved = optimize(track, GT, method="mincurv", pins=[(500.0, 2.0), (1500.0, -3.0)]).track
    assert not np.allclose(moved.xy, track.xy)
    old = tmp_path / "old"  # the pinned run with its moved vertices in track.csv
    old.mkdir()
    for name in ("line.csv", "summary.json"):
        (old / name).write_bytes((pinned / name).read_bytes())
    from racingline.track import write_track

    write_track(old / "track.csv", moved)
    for order in ([free, pinned], [pinned, free], [old, free], [free, old]):
        out = tmp_path / "r.html"
        code, text, err = _run(["report", *map(str, order), "-o", str(out), "--no-centre-line"],
                               capsys)
        assert code == 0, err
        html = out.read_text()
        data = json.loads(re.search(r"const REPORT = (.*?);</script>", html, re.S).group(1))
        got = [lap["lap_time_s"] for lap in data["laps"]]
        want = [times[pinned if f in (pinned, old) else free] for f in order]
        assert got == pytest.approx(want, rel=5e-4)


def test_report_of_a_folder_of_runs_and_of_a_compare(tmp_path, capsys):
    from racingline.report.runs import run_folders

    for name in ("b", "a"):
        (tmp_path / "out" / name).mkdir(parents=True)
        (tmp_path / "out" / name / "track.csv").write_text("")
    (tmp_path / "out" / "notes").mkdir()
    assert run_folders([tmp_path / "out"]) == [tmp_path / "out" / "a", tmp_path / "out" / "b"]
    assert run_folders([tmp_path / "out" / "a"]) == [tmp_path / "out" / "a"]
    assert run_folders([tmp_path / "none"]) == [tmp_path / "none"]


def test_compare_in_three_lines_of_python(tmp_path):
    """The analysis of `racingline compare` as a function: its result is what the command
    writes, and the optimum is timed in memory exactly as its folder gives it back."""
    from racingline.report.compare import compare
    from racingline.report.runs import load_runs

    write_demo_recording(tmp_path, "club", "gt", ("T2", "T5"))
    track, origin = track_from_gps(tmp_path / "centre.gpx", width_m=12.0)
    from racingline.gps import write_geo
    from racingline.track import write_track

    write_track(tmp_path / "club_gps.csv", track)
    write_geo(tmp_path / "club_gps.csv", origin)
    for reference in ("estimate", "drive"):
        result = compare(tmp_path / "club_gps.csv", tmp_path / "recorded.gpx", "gt",
                         reference=reference)
        result.write(tmp_path / reference)
        written = json.loads((tmp_path / reference / "compare.json").read_text())
        assert written == json.loads(json.dumps(result.summary()))
        assert result.worst == written["worst"]
        _, laps = load_runs([tmp_path / reference / "optimum"])
        assert laps[0].lap_time_s == result.optimum.lap_time_s  # to the last bit
        assert (tmp_path / reference / "report.html").exists()
    # a compare folder is not another command's: written again without --force
    result.write(tmp_path / "drive")


def test_run_folder_writes_all_or_nothing(tmp_path):
    """An interrupted command (here a KeyboardInterrupt after two files) leaves the folder as
    it was: no half-written file, no temporary file, no new folder; a finished one replaces
    the earlier run's files, stale ones included."""
    from racingline.runfolder import RunFolder, atomic_path, write_json

    with pytest.raises(KeyboardInterrupt), RunFolder(tmp_path / "new" / "run", "optimize") as run:
        write_json(run / "summary.json", {"a": 1})
        (run / "line.csv").write_text("x_m,y_m\n")
        raise KeyboardInterrupt
    assert not (tmp_path / "new").exists()
    folder = tmp_path / "run"
    with RunFolder(folder, "drive") as run:
        for name in ("laps.json", "telemetry.csv", "drive.gif"):
            (run / name).write_text("first")
    with pytest.raises(KeyboardInterrupt), RunFolder(folder, "drive") as run:
        (run / "laps.json").write_text("second")
        raise KeyboardInterrupt
    assert {p.name: p.read_text() for p in folder.iterdir()} == {
        "laps.json": "first", "telemetry.csv": "first", "drive.gif": "first"}
    with RunFolder(folder, "drive") as run:  # a drive without --video: the old gif goes
        for name in ("laps.json", "telemetry.csv"):
            (run / name).write_text("second")
    assert {p.name: p.read_text() for p in folder.iterdir()} == {
        "laps.json": "second", "telemetry.csv": "second"}
    with pytest.raises(OSError), atomic_path(folder / "laps.json") as tmp:
        tmp.write_text("half")
        raise OSError("disk full")
    assert (folder / "laps.json").read_text() == "second"
    assert sorted(p.name for p in folder.iterdir()) == ["laps.json", "telemetry.csv"]


def test_video_reports_its_frames(tmp_path):
    from racingline.report.drive import write_video

    track = builtin_track("oval")
    result = drive(track, GT, laps=1)
    calls = []
    write_video(tmp_path / "d.gif", track, result, speedup=40.0,
                progress=lambda k, total: calls.append((k, total)))
    total = calls[0][1]
    assert total > 5 and calls == [(k, total) for k in range(total)]
    assert (tmp_path / "d.gif").read_bytes()[:6] == b"GIF89a"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.gif"]


def test_report_refuses_a_line_that_is_not_its_tracks(tmp_path, capsys):
    """A run folder whose line.csv is not a line of its track.csv (copied from elsewhere)."""
    a, b = tmp_path / "a", tmp_path / "b"
    assert _run(["optimize", "oval", "--out", str(a), "--no-progress"], capsys)[0] == 0
    assert _run(["optimize", "club", "--out", str(b), "--no-progress"], capsys)[0] == 0
    (a / "line.csv").write_bytes((b / "line.csv").read_bytes())
    code, _, err = _run(["report", str(a), "-o", str(tmp_path / "r.html")], capsys)
    assert code == 2 and f"{a / 'line.csv'}:" in err and "not a line of this track" in err
    assert len(err.strip().splitlines()) == 1 and not (tmp_path / "r.html").exists()
