"""What the package ships and says about itself: its licence, the bundled data sets (each with
its licence, named in NOTICE, unmodified, in the wheel's package data), `racingline --version`
and `racingline tracks`; and that the tests read nothing outside the clone."""

from __future__ import annotations

import hashlib
import json
import re
import tomllib
from importlib.metadata import version
from pathlib import Path

import pytest

import racingline
from racingline.circuits import BUILTIN, DATA, builtin_file
from racingline.cli import main

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "racingline"
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
#: each bundled data set's folder, its upstream repository, and the SHA-256 of its files as
#: copied from upstream (their paths and bytes, in order): the NOTICE says "unmodified"
DATA_SETS = {
    "tum-racetrack-database": ("github.com/TUMFTM/racetrack-database",
                               "e93362f4b0ce9533484df3f1efda7ba424c6f0b4be92fef9f839f3ec349ccc19"),
    "tum-3d": ("github.com/TUMFTM/online_3D_racing_line_planning",
               "0fbee4e5bca55bf615fb15fff274068e9c3999b0c9139a16203a1b484f1fa887"),
}


def test_the_licence_is_the_declared_mit():
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("MIT License\n")
    assert "Copyright (c) 2026 the racingline developers" in text
    assert PYPROJECT["project"]["license"] == {"text": "MIT"}


def test_notice_names_every_bundled_data_set_its_source_and_licence():
    notice = (DATA / "NOTICE").read_text()
    assert (ROOT / "NOTICE").read_text() == notice  # the repository's is the package's
    assert {p.name for p in DATA.iterdir() if p.is_dir()} == set(DATA_SETS)
    for folder, (source, _) in DATA_SETS.items():
        assert f"racingline/data/{folder}/LICENSE" in notice and source in notice
        licence = (DATA / folder / "LICENSE").read_text()
        assert licence.lstrip().startswith("GNU LESSER GENERAL PUBLIC LICENSE")
        assert "Version 3, 29 June 2007" in licence
    assert notice.count("(LGPL-3.0)") == len(DATA_SETS)
    for name in BUILTIN:  # every bundled built-in is named, and its file is in a data set
        path = builtin_file(name)
        if path is not None:
            assert path.relative_to(DATA).parts[0] in DATA_SETS
            assert name in notice or path.name in notice


@pytest.mark.parametrize("folder", DATA_SETS)
def test_the_bundled_data_are_as_copied(folder):
    h = hashlib.sha256()
    base = DATA / folder
    for path in sorted(p for p in base.rglob("*") if p.is_file()):
        h.update(str(path.relative_to(base)).encode() + b"\0" + path.read_bytes())
    assert h.hexdigest() == DATA_SETS[folder][1], f"{base} differs from the upstream copy"


def test_the_package_data_ship_every_bundled_file():
    """pyproject's package-data globs (setuptools' glob: no '**') cover every file under
    data/, so a wheel or sdist has the built-ins and their licences."""
    patterns = PYPROJECT["tool"]["setuptools"]["package-data"]["racingline"]
    shipped = {p for pattern in patterns for p in PACKAGE.glob(pattern) if p.is_file()}
    bundled = {p for p in DATA.rglob("*") if p.is_file() and "__pycache__" not in p.parts}
    assert bundled and not bundled - shipped, sorted(map(str, bundled - shipped))


def test_version_is_the_installed_distributions(capsys):
    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0
    assert capsys.readouterr().out == f"racingline {version('racingline')}\n"
    assert racingline.__version__ == version("racingline") == PYPROJECT["project"]["version"]


def test_tracks_lists_the_builtins(capsys):
    assert main(["tracks"]) == 0
    out, err = capsys.readouterr()
    lines = out.splitlines()
    assert err == "" and lines[0].split() == ["name", "length_m", "mean_width_m", "source"]
    rows = {line.split()[0]: line.split() for line in lines[1:]}
    assert list(rows) == list(BUILTIN) and len(rows) == 17
    assert rows["Spa"][1:3] == ["7000", "9.8"] and "TUM racetrack-database" in lines[13]
    assert rows["club"][1] == "2723" and rows["oval"][1:3] == ["1303", "14.0"]
    assert "online_3D_racing_line_planning" in out and "LGPL-3.0" in out
    assert main(["tracks", "--json"]) == 0
    table = json.loads(capsys.readouterr().out)
    assert [t["name"] for t in table] == list(BUILTIN)
    spa = table[BUILTIN.index("Spa")]
    assert spa["length_m"] == pytest.approx(7000.05, abs=0.01) and not spa["is_3d"]
    assert {t["name"] for t in table if t["is_3d"]} == {"LVMS", "MountPanorama"}
    assert all(1000 < t["length_m"] < 7100 and 8 < t["mean_width_m"] < 16 for t in table)


#: what would make a test read outside the clone: a path above the repository's root, a
#: relative one out of it, or the project's shared folder by name
OUTSIDE = [re.compile(p) for p in (r"parents\[[2-9]\]", r"[\"']\.\./", r"[\"']shared[\"'/]")]


def test_no_test_reads_outside_the_clone():
    """Every test runs from a clone alone: no test module names a path outside it (the
    built-ins and the repository's files are what they read)."""
    found = [f"{path.name}:{n}: {line.strip()}"
             for path in sorted((ROOT / "tests").glob("*.py"))
             for n, line in enumerate(path.read_text().splitlines(), 1)
             if any(p.search(line) for p in OUTSIDE)]
    assert not found, "\n".join(found)
