"""Track model (5.1-5.3): loading, bounds, normals, offsets, resampling, built-in tracks."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import CARS, circle, tum_track

from racingline import InputError, Vehicle
from racingline.circuits import BUILTIN, GEOMETRIC, builtin_file, builtin_track, resolve_track
from racingline.track import Track, load_track, offsets_from_line


def write_csv(path, header, rows):
    lines = ([header] if header is not None else []) + [
        ",".join(repr(float(v)) for v in row) for row in rows]
    path.write_text("\n".join(lines) + "\n")
    return path


def ring(n=60, radius=100.0):
    return circle(radius, n)


# ---------------------------------------------------------------- loading


def test_tum_csv_keeps_asymmetric_widths(tmp_path):
    xy = ring()
    right = np.linspace(3.0, 4.0, len(xy))
    left = np.linspace(6.0, 5.0, len(xy))
    path = write_csv(tmp_path / "asym.csv", "# x_m,y_m,w_tr_right_m,w_tr_left_m",
                     np.column_stack([xy, right, left]))
    track = load_track(path)
    assert track.name == "asym" and track.closed and track.n == len(xy)
    np.testing.assert_allclose(track.xy, xy, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(track.width_right_m, right)
    np.testing.assert_array_equal(track.width_left_m, left)
    np.testing.assert_allclose(track.width_m, right + left)
    car_width = 2.0
    lo, hi = track.bounds(car_width)
    np.testing.assert_allclose(lo, -(right - car_width / 2))
    np.testing.assert_allclose(hi, left - car_width / 2)
    assert track.mu_scale is None


def test_tum_real_track_matches_the_file():
    raw = np.loadtxt(builtin_file("Spa"), delimiter=",", comments="#")
    track = tum_track("Spa")
    assert track.n == len(raw) == 1401
    np.testing.assert_array_equal(track.xy, raw[:, :2])
    np.testing.assert_array_equal(track.width_right_m, raw[:, 2])
    np.testing.assert_array_equal(track.width_left_m, raw[:, 3])
    assert track.length_m == pytest.approx(7.0e3, rel=0.01)  # the facts': 7.0 km


@pytest.mark.parametrize("header", ["x_m,y_m,width_m", "# x_m,y_m,width_m", None])
def test_simple_width_form(tmp_path, header):
    xy = ring()
    width = np.full(len(xy), 9.0)
    path = write_csv(tmp_path / "simple.csv", header, np.column_stack([xy, width]))
    track = load_track(path)
    np.testing.assert_allclose(track.width_right_m, 4.5)
    np.testing.assert_allclose(track.width_left_m, 4.5)
    lo, hi = track.bounds(1.852)
    np.testing.assert_allclose(lo, -(9.0 - 1.852) / 2)  # (5.3)
    np.testing.assert_allclose(hi, (9.0 - 1.852) / 2)


def test_headerless_tum_form_and_columns_in_any_order(tmp_path):
    xy = ring()
    rows = np.column_stack([xy, np.full(len(xy), 2.0), np.full(len(xy), 7.0)])
    a = load_track(write_csv(tmp_path / "a.csv", None, rows))
    b = load_track(write_csv(tmp_path / "b.csv", "w_tr_left_m,x_m,w_tr_right_m,y_m",
                             rows[:, [3, 0, 2, 1]]))
    for track in (a, b):
        np.testing.assert_allclose(track.width_right_m, 2.0)
        np.testing.assert_allclose(track.width_left_m, 7.0)
        np.testing.assert_allclose(track.xy, xy, atol=1e-12)


def test_mu_scale_column(tmp_path):
    xy = ring()
    mu = np.linspace(0.5, 1.0, len(xy))
    path = write_csv(tmp_path / "wet.csv", "x_m,y_m,width_m,mu_scale",
                     np.column_stack([xy, np.full(len(xy), 10.0), mu]))
    np.testing.assert_array_equal(load_track(path).mu_scale, mu)


def test_repeated_first_point_closes_the_loop(tmp_path):
    xy = ring()
    rows = np.column_stack([xy, np.full(len(xy), 10.0)])
    track = load_track(write_csv(tmp_path / "rep.csv", "x_m,y_m,width_m",
                                 np.vstack([rows, rows[:1]])))
    assert track.n == len(xy)


@pytest.mark.parametrize("text, fragments", [
    ("x_m,y_m,width_m\n0,0,10\n1,0\n", ["bad.csv:3", "expected 3 values"]),
    ("x_m,y_m,width_m\n0,0,10\n1,zz,10\n", ["bad.csv:3", "'y_m'", "zz"]),
    ("x_m,y_m,width_m\n0,0,10\n1,1,nan\n", ["bad.csv:3", "'width_m'", "not finite"]),
    ("x_m,y_m,width_m\n\n0,0,10\n1,1,inf\n", ["bad.csv:4", "'width_m'"]),
    ("x_m,y_m,wdth_m\n0,0,10\n", ["bad.csv:1", "'wdth_m'"]),
    ("x_m,width_m\n0,10\n", ["bad.csv:1", "'y_m'"]),
    ("x_m,y_m\n0,0\n1,0\n", ["bad.csv", "width"]),
    ("x_m,y_m,width_m\n0,0,10\n1,0,-3\n", ["bad.csv:3", "negative"]),
    ("x_m,y_m,width_m\n0,0,10\n0,0,10\n5,5,10\n0,5,10\n", ["bad.csv", "bad.csv:3"]),
    ("x_m,y_m,width_m\n", ["bad.csv", "no data"]),
])
def test_bad_files_name_file_line_and_column(tmp_path, text, fragments):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(InputError) as err:
        load_track(path)
    message = str(err.value)
    assert "\n" not in message
    for fragment in fragments:
        assert fragment in message


def test_open_polyline_is_not_a_loop(tmp_path):
    xy = ring(60)[:40]  # two thirds of a circle: the last point is far from the first
    path = write_csv(tmp_path / "arc.csv", "x_m,y_m,width_m",
                     np.column_stack([xy, np.full(len(xy), 10.0)]))
    with pytest.raises(InputError, match="not a closed loop"):
        load_track(path)
    track = load_track(path, closed=False)
    assert not track.closed and track.n == 40
    assert track.length_m == pytest.approx(np.hypot(*np.diff(xy, axis=0).T).sum())


# ---------------------------------------------------------------- geometry


@pytest.mark.parametrize("name", ["club", "oval", "Budapest"])
def test_normals_unit_perpendicular_and_left(name):
    track = builtin_track(name)
    nrm = track.normals
    np.testing.assert_allclose(np.hypot(*nrm.T), 1.0, rtol=1e-12)
    xy = track.xy
    a = xy - np.roll(xy, 1, axis=0)
    b = np.roll(xy, -1, axis=0) - xy
    bisector = a / np.hypot(*a.T)[:, None] + b / np.hypot(*b.T)[:, None]  # (5.1)
    np.testing.assert_allclose(np.sum(nrm * bisector, axis=1), 0.0, atol=1e-12)
    # the chord R_{i-1} -> R_{i+1}: perpendicular up to the unequal spacing of the points
    chord = np.roll(xy, -1, axis=0) - np.roll(xy, 1, axis=0)
    chord /= np.hypot(*chord.T)[:, None]
    assert np.abs(np.sum(nrm * chord, axis=1)).max() < 0.02
    # left of the direction of travel: cross(chord, n) > 0
    assert np.all(chord[:, 0] * nrm[:, 1] - chord[:, 1] * nrm[:, 0] > 0.99)


def test_normals_on_a_circle_point_to_the_centre():
    track = Track("ring", ring(90), np.full(90, 5.0), np.full(90, 5.0))
    chord = np.roll(track.xy, -1, axis=0) - np.roll(track.xy, 1, axis=0)
    np.testing.assert_allclose(np.sum(track.normals * chord, axis=1), 0.0, atol=1e-10)
    np.testing.assert_allclose(track.normals, -track.xy / 100.0, atol=1e-12)


def test_points_lie_on_the_normal_at_distance_of_the_offset():
    track = builtin_track("club")
    rng = np.random.default_rng(3)
    o = rng.uniform(-5.0, 5.0, track.n)
    p = track.points(o)
    delta = p - track.xy
    np.testing.assert_allclose(np.hypot(*delta.T), np.abs(o), atol=1e-10)
    np.testing.assert_allclose(np.sum(delta * track.normals, axis=1), o, atol=1e-10)
    # positive offsets to the left of the direction of travel (5.2)
    t = track.tangents
    np.testing.assert_array_equal(np.sign(t[:, 0] * delta[:, 1] - t[:, 1] * delta[:, 0]),
                                  np.sign(o))
    np.testing.assert_array_equal(track.points(np.zeros(track.n)), track.xy)


@pytest.mark.parametrize("name", ["club", "Monza"])
def test_offsets_from_line_recovers_offsets(name):
    track = builtin_track(name)
    lo, hi = track.bounds(Vehicle.preset("gt").width_m)
    s = track.s_m / track.length_m
    o = lo + (hi - lo) * (0.5 + 0.45 * np.sin(2 * np.pi * 7 * s))  # a smooth weave, in bounds
    back = offsets_from_line(track, track.points(o))
    np.testing.assert_allclose(back, o, atol=1e-8)
    # and from the line through a rotated start point (any start, same line)
    back = offsets_from_line(track, np.roll(track.points(o), 11, axis=0))
    np.testing.assert_allclose(back, o, atol=1e-8)


def test_offsets_from_line_of_a_finer_line():
    """A line with other vertices than the track (here: the centre line, densified) crosses
    each normal at its own offset, ~0 for the centre line."""
    track = builtin_track("oval")
    xy = np.vstack([track.xy, track.xy[:1]])
    mid = (xy[:-1] + xy[1:]) / 2
    dense = np.empty((2 * track.n, 2))
    dense[0::2], dense[1::2] = track.xy, mid
    np.testing.assert_allclose(offsets_from_line(track, dense), 0.0, atol=1e-9)


def test_offsets_from_line_rejects_a_line_elsewhere():
    track = builtin_track("oval")
    with pytest.raises(InputError, match="does not cross"):
        offsets_from_line(track, np.array([[5000.0, 0.0], [5001.0, 0.0], [5001.0, 1.0]]))


def test_bounds_reject_a_car_wider_than_the_track():
    track = Track("narrow", ring(40), np.full(40, 1.0), np.r_[np.full(39, 1.0), 0.2])
    lo, hi = track.bounds(1.1)
    assert np.all(lo < hi)
    with pytest.raises(InputError, match="narrower than the car") as err:
        track.bounds(1.5)
    assert "vertex 39" in str(err.value)


# ---------------------------------------------------------------- resampling


@pytest.mark.parametrize("name, spacing", [("Spa", 5.0), ("Budapest", 2.5), ("club", 3.0),
                                           ("oval", 7.0)])
def test_resample_spacing_and_closed_loop(name, spacing):
    track = builtin_track(name)
    fine = track.resample(spacing)
    assert fine.closed
    seg = fine.segment_lengths_m  # the closing segment included
    assert len(seg) == fine.n
    assert seg.mean() == pytest.approx(spacing, rel=0.03)
    assert seg.max() < 1.1 * spacing and seg.min() > 0.9 * spacing
    # the closing segment is an ordinary one (no duplicated or missing end point)
    assert seg[-1] == pytest.approx(spacing, rel=0.1)
    assert fine.n == pytest.approx(track.length_m / spacing, rel=0.03)
    assert fine.length_m == pytest.approx(track.length_m, rel=0.01)
    # widths interpolated between the original ones
    assert fine.width_m.min() >= track.width_m.min() - 1e-9
    assert fine.width_m.max() <= track.width_m.max() + 1e-9
    # the new points lie near the old centre line
    d = np.min(np.hypot(*(fine.xy[:, None, :] - track.xy[None, ::1, :]).transpose(2, 0, 1)),
               axis=1)
    assert d.max() < max(np.median(track.segment_lengths_m), spacing)


def test_resolve_track_resamples_and_rejects_unknown_names(tmp_path):
    assert resolve_track("oval").n == builtin_track("oval").n
    assert resolve_track("oval", spacing_m=10.0).n == pytest.approx(1302.6 / 10, abs=1)
    with pytest.raises(InputError, match="unknown track"):
        resolve_track("ovl")
    with pytest.raises(InputError, match="positive"):
        builtin_track("oval").resample(0.0)


# ---------------------------------------------------------------- built-in tracks


@pytest.mark.parametrize("car_name", CARS)
@pytest.mark.parametrize("name", GEOMETRIC)
def test_builtin_tracks_fit_every_preset_car(name, car_name):
    track = builtin_track(name)
    car = Vehicle.preset(car_name)
    lo, hi = track.bounds(car.width_m)
    assert np.all(hi - lo >= 8.0)  # at least 8 m of room for the line everywhere
    assert track.closed and track.n > 100
    assert np.all(track.segment_lengths_m > 0)


def test_builtin_track_geometry():
    oval = builtin_track("oval")
    assert oval.length_m == pytest.approx(800 + 2 * np.pi * 80, rel=1e-3)
    np.testing.assert_allclose(oval.width_m, 14.0)
    club = builtin_track("club")
    assert 2500 < club.length_m < 3200
    assert club.width_m.min() == pytest.approx(11.0, abs=0.05)
    assert club.width_m.max() == pytest.approx(12.0, abs=1e-6)
    # counter-clockwise overall: positive signed area
    x, y = club.xy.T
    assert 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) > 0
    with pytest.raises(InputError, match="unknown built-in"):
        builtin_track("monaco")


#: each bundled circuit's published length (km), which its centre line is within 1 % of (LVMS's
#: reference line, inside its 1.5-mile oval's measured line, within 3 %)
PUBLISHED_KM = {"Austin": 5.513, "BrandsHatch": 3.908, "Budapest": 4.381, "Catalunya": 4.655,
                "Hockenheim": 4.574, "IMS": 4.023, "Melbourne": 5.303, "Monza": 5.793,
                "Norisring": 2.3, "Silverstone": 5.891, "Spa": 7.004, "Suzuka": 5.807,
                "Zandvoort": 4.307, "LVMS": 2.414, "MountPanorama": 6.213}


def test_the_builtins_are_the_two_made_here_and_the_bundled_circuits():
    assert BUILTIN[:2] == GEOMETRIC == ("club", "oval")
    assert set(BUILTIN[2:]) == set(PUBLISHED_KM) and len(BUILTIN) == 17


@pytest.mark.parametrize("name", BUILTIN)
def test_every_builtin_loads_closed_with_positive_widths(name):
    track = builtin_track(name)
    assert track.name == name and track.closed and track.n > 100
    assert np.all(track.width_right_m > 0) and np.all(track.width_left_m > 0)
    assert np.all(track.segment_lengths_m > 0)
    assert track.bounds(Vehicle.preset("gt").width_m)  # the widest preset fits
    if name in PUBLISHED_KM:
        rel = 0.03 if name == "LVMS" else 0.01
        assert track.length_m == pytest.approx(PUBLISHED_KM[name] * 1e3, rel=rel)
    assert track.is_3d == (name in ("LVMS", "MountPanorama"))


def test_builtin_names_are_case_insensitive():
    assert resolve_track("spa").name == "Spa" and builtin_track("SPA").name == "Spa"
    np.testing.assert_array_equal(resolve_track("brandshatch").xy, builtin_track(
        "BrandsHatch").xy)
    assert resolve_track("lvms").is_3d and resolve_track("Club").name == "club"
    assert resolve_track("mountpanorama", spacing_m=10.0).n == pytest.approx(623, abs=2)


@pytest.mark.parametrize("spec, nearest", [("Spaa", "Spa"), ("monaco", "Monza"),
                                           ("silverstone-gp", "Silverstone"),
                                           ("ovl", "oval"), ("lvm", "LVMS")])
def test_an_unknown_name_suggests_the_nearest_builtin(spec, nearest):
    for call, what in ((resolve_track, "unknown track"), (builtin_track, "unknown built-in")):
        with pytest.raises(InputError, match=what) as err:
            call(spec)
        message = str(err.value)
        assert f"did you mean '{nearest}'?" in message and "\n" not in message
        assert "`racingline tracks`" in message


def test_a_name_nothing_is_near_lists_the_builtins():
    with pytest.raises(InputError, match="not a built-in nor a CSV file") as err:
        resolve_track("xyzzy")
    assert "club, oval, Austin" in str(err.value) and "MountPanorama" in str(err.value)


def test_a_file_that_exists_wins_over_a_builtin_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    write_csv(tmp_path / "Spa", "x_m,y_m,width_m", np.column_stack([ring(), np.full(60, 9.0)]))
    assert resolve_track("Spa").n == 60
    assert resolve_track("spa").n == 1401  # no file of that spelling
    (tmp_path / "Monza").mkdir()  # a folder is no track file
    assert resolve_track("Monza").n == builtin_track("Monza").n


def test_a_builtin_is_no_open_stage():
    with pytest.raises(InputError, match="built-in track 'Spa' is a closed loop"):
        resolve_track("spa", closed=False)
