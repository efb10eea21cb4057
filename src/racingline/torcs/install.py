"""Setting TORCS up for racingline: the installed game, its robot headers, racingline's robot
(built from `robot/` beside this module with its own Makefile) and a private library folder.

TORCS 1.3.7 (Debian's `torcs` package) ships no headers; Debian's source package has them. The
setup downloads that package's upstream tarball from the Debian archive (checked against the
SHA-256 of its .dsc), extracts only the robot interface's headers into the cache and deletes
the tarball. TORCS loads robots only from `<libdir>/drivers/NAME/`, so the setup lays out a
libdir of links to the system's `lib`, `modules` and robots, plus racingline's. Every step is
skipped when its result is already there.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tarfile
import urllib.request
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from ..errors import InputError

SYSTEM_LIBDIR = Path("/usr/lib/x86_64-linux-gnu/torcs")
DATADIR = Path("/usr/share/games/torcs")
PLIB_HEADER = Path("/usr/include/plib/sg.h")  # TORCS's car.h includes plib's sg.h
#: Debian bookworm's torcs source: its upstream tarball and that file's SHA-256 from the .dsc
SOURCE_VERSION = "1.3.7+dfsg-5"
TARBALL = "torcs_1.3.7+dfsg.orig.tar.xz"
TARBALL_SHA256 = "e496ded17dcae1698abe43bb7b564f7d48082f9bbebd127b0cabb0107191bbbf"
MIRROR = "http://deb.debian.org/debian"
#: the headers a robot needs, as (folder in the tarball, folder in the include dir)
HEADER_DIRS = (("src/interfaces/", ""), ("src/libs/tgf/", ""), ("src/libs/robottools/", ""),
               ("src/libs/txml/", ""), ("src/linux/osspec.h", ""), ("src/libs/math/", "tmath/"))
HOW_TO_INSTALL = "install it with: sudo apt-get install torcs libplib-dev"


@dataclass(frozen=True)
class Torcs:
    """A TORCS set up for racingline: the game's binary and data, the private libdir holding
    racingline's robot, and the cache folder."""

    binary: Path
    libdir: Path
    datadir: Path
    cache: Path

    @property
    def robot(self) -> Path:
        return self.libdir / "drivers" / "racingline" / "racingline.so"


def cache_dir() -> Path:
    """$RACINGLINE_CACHE/torcs, else ~/.cache/racingline/torcs."""
    base = os.environ.get("RACINGLINE_CACHE")
    root = Path(base) if base else Path(os.environ.get("XDG_CACHE_HOME",
                                                         Path.home() / ".cache")) / "racingline"
    return root / "torcs"


def missing_dependency(build: bool = True) -> str | None:
    """What is missing to race in TORCS, as one line naming it and how to install it, or None:
    the game and its data and, with `build`, what the robot's build needs besides the
    downloaded headers (`fetch_headers`): plib's headers, make and a C++ compiler."""
    if not (SYSTEM_LIBDIR / "torcs-bin").exists():
        return (f"TORCS is not installed ({SYSTEM_LIBDIR / 'torcs-bin'} is missing); "
                + HOW_TO_INSTALL)
    if not (DATADIR / "tracks").is_dir():
        return f"TORCS's data is missing ({DATADIR / 'tracks'}); " + HOW_TO_INSTALL
    if not build:
        return None
    if not PLIB_HEADER.exists():
        return (f"plib's headers are missing ({PLIB_HEADER}; TORCS's car.h needs them); "
                + HOW_TO_INSTALL)
    if shutil.which("make") is None or shutil.which(os.environ.get("CXX", "g++")) is None:
        return ("make and a C++ compiler are needed to build the robot; install them with: "
                "sudo apt-get install build-essential")
    return None


def check_installed() -> None:
    """A one-line error naming what is missing (`missing_dependency`), with how to install
    it."""
    problem = missing_dependency()
    if problem is not None:
        raise InputError(problem)


def headers_ready(cache: Path) -> bool:
    """Whether the robot headers are in `cache/include` (`fetch_headers` has run)."""
    return (cache / "include" / ".complete").exists()


def _download(url: str, dest: Path, progress: bool) -> None:
    tmp = dest.with_name(dest.name + ".part")
    try:
        with urllib.request.urlopen(url, timeout=60) as r, tmp.open("wb") as f:
            total = int(r.headers.get("Content-Length") or 0)
            bar = None
            if progress:
                from tqdm import tqdm

                bar = tqdm(total=total, unit="B", unit_scale=True, desc="TORCS source",
                           leave=False)
            while chunk := r.read(1 << 20):
                f.write(chunk)
                if bar is not None:
                    bar.update(len(chunk))
            if bar is not None:
                bar.close()
    except OSError as err:
        tmp.unlink(missing_ok=True)
        raise InputError(f"cannot download {url} ({err}); set RACINGLINE_DEBIAN_MIRROR to "
                         "another Debian mirror") from None
    tmp.replace(dest)


def fetch_headers(cache: Path, progress: bool = True) -> Path:
    """The robot headers of TORCS 1.3.7 in `cache/include` (downloaded once)."""
    include = cache / "include"
    if headers_ready(cache):
        return include
    cache.mkdir(parents=True, exist_ok=True)
    tarball = cache / TARBALL
    if not tarball.exists():
        mirror = os.environ.get("RACINGLINE_DEBIAN_MIRROR", MIRROR).rstrip("/")
        _download(f"{mirror}/pool/main/t/torcs/{TARBALL}", tarball, progress)
    digest = hashlib.sha256()
    with tarball.open("rb") as f:
        while chunk := f.read(1 << 22):
            digest.update(chunk)
    if digest.hexdigest() != TARBALL_SHA256:
        tarball.unlink()
        raise InputError(f"{TARBALL}: its SHA-256 is not the one of Debian's torcs "
                         f"{SOURCE_VERSION}; deleted it, run the setup again")
    tmp = cache / "include.part"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir()
    count = 0
    with tarfile.open(tarball, "r|xz") as tf:
        for member in tf:
            rel = member.name.split("/", 1)[1] if "/" in member.name else ""
            if not member.isfile() or not rel.endswith(".h"):
                continue
            for src, dst in HEADER_DIRS:
                if rel.startswith(src) and "/" not in rel[len(src):]:
                    data = tf.extractfile(member).read()
                    out = tmp / dst / Path(rel).name
                    out.parent.mkdir(parents=True, exist_ok=True)
                    out.write_bytes(data)
                    count += 1
    if not (tmp / "robot.h").exists() or not (tmp / "tmath" / "linalg_t.h").exists():
        raise InputError(f"{TARBALL}: the robot headers were not found in it")
    (tmp / ".complete").write_text(f"torcs {SOURCE_VERSION}: {count} headers\n")
    shutil.rmtree(include, ignore_errors=True)
    tmp.replace(include)
    tarball.unlink()
    return include


def robot_source() -> Path:
    return Path(str(resources.files("racingline.torcs").joinpath("robot")))


def build_robot(cache: Path, include: Path) -> Path:
    """Build racingline.so with the robot's Makefile (rebuilt when its source is newer)."""
    src = robot_source()
    out = cache / "build" / "racingline.so"
    out.parent.mkdir(parents=True, exist_ok=True)
    newest = max(p.stat().st_mtime for p in src.iterdir())
    if out.exists() and out.stat().st_mtime >= newest:
        return out
    proc = subprocess.run(["make", "-s", "-C", str(src), f"INCLUDE={include}", f"OUT={out}",
                           f"TORCS_LIB={SYSTEM_LIBDIR / 'lib'}"], capture_output=True, text=True)
    if proc.returncode != 0:
        last = (proc.stderr or proc.stdout).strip().splitlines()[-1:] or ["(no output)"]
        raise InputError(f"building the TORCS robot failed: {last[0]}")
    return out


def make_libdir(cache: Path, robot: Path) -> Path:
    """The private libdir: links to the system's lib, modules and robots, and racingline's."""
    libdir = cache / "libdir"
    drivers = libdir / "drivers"
    drivers.mkdir(parents=True, exist_ok=True)
    for name in ("lib", "modules"):
        link = libdir / name
        if not link.is_symlink():
            link.symlink_to(SYSTEM_LIBDIR / name)
    for d in sorted((SYSTEM_LIBDIR / "drivers").iterdir()):
        link = drivers / d.name
        if not link.exists() and not link.is_symlink():
            link.symlink_to(d)
    own = drivers / "racingline"
    own.mkdir(exist_ok=True)
    target = own / "racingline.so"
    if not target.exists() or target.stat().st_mtime < robot.stat().st_mtime:
        shutil.copy2(robot, target)
    return libdir


def setup(progress: bool = True) -> Torcs:
    """Check the installation, fetch the headers, build the robot, lay out the libdir."""
    check_installed()
    cache = cache_dir()
    include = fetch_headers(cache, progress)
    robot = build_robot(cache, include)
    libdir = make_libdir(cache, robot)
    return Torcs(SYSTEM_LIBDIR / "torcs-bin", libdir, DATADIR, cache)
