"""3-D tracks (track.py): heights and banking read from the TUM 3-D forms, carried through
resampling and subsets, written back; a flat file stays flat."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from helpers import circle

from racingline.circuits import builtin_file
from racingline.errors import InputError
from racingline.track import Track, load_track, write_track


def _banked_oval(path: Path, n: int = 80) -> Path:
    """A 150 m circle (counter-clockwise) banked 0.1-0.3 rad, right edge up (negative)."""
    xy = circle(150.0, n)
    bank = -0.2 + 0.1 * np.cos(np.linspace(0.0, 2.0 * math.pi, n, endpoint=False))
    rows = [f"{x!r},{y!r},6.0,7.0,{b!r}"
            for (x, y), b in zip(xy.tolist(), bank.tolist(), strict=True)]
    path.write_text("x_m,y_m,w_tr_right_m,w_tr_left_m,banking_rad\n" + "\n".join(rows) + "\n")
    return path


def test_banking_is_read_resampled_and_written_back(tmp_path):
    track = load_track(_banked_oval(tmp_path / "oval.csv"))
    assert track.is_3d and track.z_m is None
    assert track.banking_rad.min() == pytest.approx(-0.3) and track.banking_rad.max() == \
        pytest.approx(-0.1)
    fine = track.resample(2.0)
    assert fine.is_3d and fine.n > track.n
    # linear between the file's vertices: within the neighbours' range everywhere
    assert track.banking_rad.min() - 1e-12 <= fine.banking_rad.min()
    assert fine.banking_rad.max() <= track.banking_rad.max() + 1e-12
    assert np.allclose(track.take(np.arange(0, track.n, 2)).banking_rad,
                       track.banking_rad[::2])
    assert np.array_equal(track.with_mu_scale(np.full(track.n, 0.9)).banking_rad,
                          track.banking_rad)
    write_track(tmp_path / "back.csv", track)
    back = load_track(tmp_path / "back.csv")
    assert np.array_equal(back.banking_rad, track.banking_rad)
    assert np.array_equal(back.xy, track.xy) and back.z_m is None


def test_boundary_pairs_give_centre_widths_height_and_banking(tmp_path):
    """Right and left boundaries 10 m apart in the ground plane, the left 2 m higher: the
    centre midway, each width half the 10.2 m across the surface, the height their mean and
    the banking atan(2 / 10)."""
    n = 90
    inner, outer = circle(145.0, n), circle(155.0, n)  # counter-clockwise: left is inside
    z_right = 5.0 + np.sin(np.linspace(0.0, 2.0 * math.pi, n, endpoint=False))
    rows = [f"{o[0]!r},{o[1]!r},{zr!r},{i[0]!r},{i[1]!r},{zr + 2.0!r}"
            for i, o, zr in zip(inner.tolist(), outer.tolist(), z_right.tolist(),
                                   strict=True)]
    path = tmp_path / "bounds.csv"
    path.write_text("right_bound_x,right_bound_y,right_bound_z,left_bound_x,left_bound_y,"
                    "left_bound_z\n" + "\n".join(rows) + "\n")
    track = load_track(path)
    assert track.n == n and track.is_3d
    assert np.allclose(np.hypot(*track.xy.T), 150.0)
    assert np.allclose(track.width_right_m, 0.5 * math.hypot(10.0, 2.0))
    assert np.allclose(track.width_left_m, track.width_right_m)
    assert np.allclose(track.z_m, z_right + 1.0)
    assert np.allclose(track.banking_rad, math.atan2(2.0, 10.0))
    # the centre line's normal points to the left boundary (inside)
    assert np.all(np.einsum("ij,ij->i", track.normals, -track.xy) > 0.0)


def test_a_flat_file_stays_flat(tmp_path):
    xy = circle(100.0, 50)
    path = tmp_path / "flat.csv"
    path.write_text("x_m,y_m,w_tr_right_m,w_tr_left_m\n"
                    + "\n".join(f"{x!r},{y!r},5,5" for x, y in xy.tolist()) + "\n")
    track = load_track(path)
    assert not track.is_3d and track.z_m is None and track.banking_rad is None
    assert not track.resample(3.0).is_3d


def test_a_track_object_refuses_steep_banking_and_nan_heights():
    xy = circle(100.0, 20)
    with pytest.raises(InputError, match="beyond"):
        Track("t", xy, np.full(20, 5.0), np.full(20, 5.0), banking_rad=np.full(20, 1.1))
    z = np.zeros(20)
    z[3] = np.nan
    with pytest.raises(InputError, match="z_m is not finite at point 3"):
        Track("t", xy, np.full(20, 5.0), np.full(20, 5.0), z_m=z)


def test_the_tum_3d_tracks():
    """LVMS turns left and is banked 6-20 degrees with its right (outer) edge up; Mount
    Panorama climbs about 175 m, its boundaries closing into a 6.2 km loop (the bundled
    files, read as any track file is)."""
    lvms = load_track(builtin_file("LVMS"))
    assert lvms.closed and lvms.z_m is None
    e = np.diff(np.vstack([lvms.xy, lvms.xy[:1]]), axis=0)
    f = np.roll(e, -1, axis=0)
    turn = np.sum(np.arctan2(e[:, 0] * f[:, 1] - e[:, 1] * f[:, 0],
                             np.einsum("ij,ij->i", e, f)))
    assert turn == pytest.approx(2.0 * math.pi, abs=0.1)  # counter-clockwise
    assert -20.1 < np.degrees(lvms.banking_rad.min()) < -19.9
    assert np.degrees(lvms.banking_rad.max()) < -5.9
    mp = load_track(builtin_file("MountPanorama"))
    assert 170.0 < np.ptp(mp.z_m) < 180.0
    assert 6000.0 < mp.length_m < 6500.0
    assert np.abs(np.degrees(mp.banking_rad)).max() < 10.0


def test_the_cli_times_a_banked_track_on_its_banking(tmp_path, capsys):
    """The banked oval (outer edge up) laps faster than the same file without its banking
    column, which laps as a flat track."""
    from racingline.cli import main

    path = _banked_oval(tmp_path / "oval.csv")
    assert main(["laptime", str(path), "--car", "gt"]) == 0
    out, err = capsys.readouterr()
    assert "oval / gt / centre line" in out and err == ""
    flat = tmp_path / "flat.csv"
    flat.write_text("\n".join(line.rsplit(",", 1)[0] for line in path.read_text().splitlines())
                    + "\n")
    assert main(["laptime", str(flat), "--car", "gt"]) == 0
    out2, _ = capsys.readouterr()
    banked_s = float(out.split(":")[1].split()[0])
    flat_s = float(out2.split(":")[1].split()[0])
    assert banked_s < 0.95 * flat_s
