"""Running TORCS races headless (`torcs-bin -r race.xml`, results-only mode) and reading their
results.

Each race runs in a fresh private home folder (TORCS's `~/.torcs`): no race sees what another
wrote, robots that learn between races (bt) start from scratch, and races can run side by side.
The race file, the robot's description (its car) and, for racingline's robot, the line it
follows and its telemetry log all live in that folder.
"""

from __future__ import annotations

import os
import re
import subprocess
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError
from .install import SYSTEM_LIBDIR, Torcs

ROBOT_XML = """<?xml version="1.0" encoding="UTF-8"?>
<params name="racingline" type="robotdef">
  <section name="Robots">
    <section name="index">
{drivers}
    </section>
  </section>
</params>
"""
ROBOT_DRIVER_XML = """      <section name="{idx}">
        <attstr name="name" val="{name}"/>
        <attstr name="team" val="racingline"/>
        <attstr name="desc" val="follows racingline's line for its car"/>
        <attstr name="author" val="racingline"/>
        <attstr name="car name" val="{car}"/>
        <attnum name="race number" val="{idx}"/>
      </section>"""
#: racingline's cars in one race at most (the robot module's driver indices 1-10)
MAX_RACINGLINE = 10


def robot_xml(car: str, n: int = 1) -> str:
    """racingline's robotdef: drivers 1..n ('racingline', 'racingline 2', ...), each a `car`."""
    return ROBOT_XML.format(drivers="\n".join(
        ROBOT_DRIVER_XML.format(idx=i, name="racingline" if i == 1 else f"racingline {i}",
                                car=car) for i in range(1, n + 1)))


def env_suffix(idx: int) -> str:
    """The suffix of racingline's driver idx's environment variables (RACINGLINE_LINE_2)."""
    return "" if idx == 1 else f"_{idx}"


RACE_XML = """<?xml version="1.0" encoding="UTF-8"?>
<params name="Quick Race" type="param" mode="mw">
  <section name="Header"><attstr name="name" val="Quick Race"/></section>
  <section name="Tracks">
    <attnum name="maximum number" val="1"/>
    <section name="1">
      <attstr name="name" val="{track}"/>
      <attstr name="category" val="{category}"/>
    </section>
  </section>
  <section name="Races"><section name="1"><attstr name="name" val="Quick Race"/></section>
  </section>
  <section name="Quick Race">
    <attnum name="distance" val="0"/>
    <attstr name="type" val="race"/>
    <attstr name="starting order" val="drivers list"/>
    <attstr name="restart" val="yes"/>
    <attnum name="laps" val="{laps}"/>
  </section>
  <section name="Drivers">
    <attnum name="maximum number" val="40"/>
    <attstr name="focused module" val="{module}"/>
    <attnum name="focused idx" val="{idx}"/>
{drivers}
  </section>
</params>
"""


@dataclass(frozen=True)
class RaceResult:
    """One driver's race: best lap, laps completed, total time, damage, top speed (m/s), and
    for racingline's robot its lap times and telemetry (the log's columns)."""

    module: str
    car: str
    track: str
    laps: int
    best_lap_s: float | None
    time_s: float | None
    damage: float
    top_speed_mps: float | None
    lap_times_s: tuple[float, ...] = ()
    telemetry: dict[str, np.ndarray] | None = field(default=None, repr=False)


ROBOT_TIMED_OUT = 7  # racingline's robot's exit status past RACINGLINE_MAX_TIME_S


def track_category(datadir: Path, track: str) -> str:
    """The category folder (road, oval, dirt) that holds a TORCS track."""
    for cat in sorted(p.name for p in (datadir / "tracks").iterdir() if p.is_dir()):
        if (datadir / "tracks" / cat / track / f"{track}.xml").exists():
            return cat
    names = sorted(p.parent.name for p in (datadir / "tracks").glob("*/*/*.xml")
                   if p.stem == p.parent.name)
    raise InputError(f"unknown TORCS track '{track}' (tracks: {', '.join(names)})")


CATEGORIES = ("road", "oval", "dirt")  # TORCS's track categories (its tracks/ folders)


def category_tracks(datadir: Path, category: str = "road") -> list[str]:
    """The tracks TORCS ships in `category` (of CATEGORIES), by name."""
    if category not in CATEGORIES:
        raise InputError(f"unknown TORCS track category '{category}' (categories: "
                         f"{', '.join(CATEGORIES)})")
    folder = datadir / "tracks" / category
    if not folder.is_dir():
        return []
    return sorted(p.name for p in folder.iterdir() if (p / f"{p.name}.xml").exists())


def _attrs(section: ET.Element) -> dict[str, str]:
    return {a.get("name"): a.get("val") for a in section if a.tag in ("attstr", "attnum")}


def robotdef_path(datadir: Path, module: str) -> Path:
    """A TORCS robot module's robotdef XML (its drivers: index, name, car); an unknown
    module is an InputError naming the robots there are."""
    path = datadir / "drivers" / module / f"{module}.xml"
    if not path.exists():
        robots = sorted(p.name for p in (datadir / "drivers").iterdir() if p.is_dir())
        raise InputError(f"unknown TORCS robot '{module}' (robots: {', '.join(robots)})")
    return path


def robot_sections(root: ET.Element) -> list[ET.Element]:
    """The driver sections of a robotdef (each named by its index, with its attributes)."""
    return [robot for sec in root.iter("section") if sec.get("name") == "index"
            for robot in sec.findall("section")]


def robot_drivers(datadir: Path, module: str) -> list[tuple[int, str]]:
    """(index, car) of each driver `module`'s robotdef describes, in the file's order."""
    root = ET.parse(robotdef_path(datadir, module)).getroot()
    return [(int(r.get("name")), _attrs(r).get("car name", "")) for r in robot_sections(root)]


def robot_index(datadir: Path, module: str, car: str) -> int:
    """The index of `module`'s robot that drives `car` (from its robotdef XML)."""
    for idx, own in robot_drivers(datadir, module):
        if own == car:
            return idx
    raise InputError(f"TORCS robot '{module}' has no driver for the car '{car}'")


def _parse_ranks(home: Path) -> list[dict[str, str]]:
    """The Rank rows of the race's results file, in finishing order (empty: none)."""
    files = sorted((home / ".torcs" / "results").glob("*/results-*.xml"))
    if not files:
        return []
    text = files[-1].read_text(encoding="utf-8", errors="replace")
    text = re.sub(r"<!DOCTYPE[^>]*>", "", text)
    root = ET.fromstring(text)
    for sec in root.iter("section"):
        if sec.get("name") == "Rank":
            rows = sorted(sec.findall("section"), key=lambda r: int(r.get("name")))
            return [_attrs(r) for r in rows]
    return []


def read_log(path: Path) -> dict[str, np.ndarray] | None:
    """racingline's telemetry log as columns; a last row cut short (TORCS ended before the
    robot's buffer was written out: a crash) is left out."""
    if not path.exists() or path.stat().st_size == 0:
        return None
    lines = path.read_text().splitlines()
    width = lines[0].count(",")
    if lines[-1].count(",") != width:
        lines = lines[:-1]
    data = np.genfromtxt(lines, delimiter=",", names=True)
    if data.size < 2:
        return None
    return {name: np.atleast_1d(data[name]) for name in data.dtype.names}


def lap_times(log: dict[str, np.ndarray] | None) -> tuple[float, ...]:
    """The lap times in the robot's log: each lap's time as it completed."""
    if log is None:
        return ()
    laps, last = log["lap"], log["last_lap_s"]
    out = []
    for k in range(1, len(laps)):
        if laps[k] > laps[k - 1] and last[k] > 0 and laps[k - 1] >= 1:
            out.append(float(last[k]))
    return tuple(out)


def _drivers_xml(drivers: list[tuple[str, int]]) -> str:
    """The race file's driver sections, in grid order."""
    return "\n".join(f'    <section name="{k + 1}">\n      <attnum name="idx" val="{idx}"/>\n'
                     f'      <attstr name="module" val="{module}"/>\n    </section>'
                     for k, (module, idx) in enumerate(drivers))


def _prepare_home(torcs: Torcs, home: Path, car: str, robotdefs: dict[str, str],
                  n_racingline: int = 1) -> Path:
    """TORCS's private config folder in `home`, with racingline's robotdef (`n_racingline`
    drivers, each a `car`) and the given robotdef copies ({module: XML}); returns it."""
    conf = home / ".torcs"
    conf.mkdir()
    setup = subprocess.run(["/bin/bash", str(SYSTEM_LIBDIR / "setup_linux.sh"), str(conf)],
                           cwd=torcs.datadir, capture_output=True, text=True)
    if setup.returncode != 0:
        raise InputError(f"TORCS's setup_linux.sh failed: {setup.stderr.strip()[:200]}")
    own = conf / "drivers" / "racingline"
    own.mkdir(parents=True, exist_ok=True)
    (own / "racingline.xml").write_text(robot_xml(car, n_racingline))
    for module, text in robotdefs.items():
        folder = conf / "drivers" / module
        folder.mkdir(parents=True, exist_ok=True)
        (folder / f"{module}.xml").write_text(text)
    return conf


def _torcs(torcs: Torcs, conf: Path, race: Path, env: dict[str, str], timeout_s: float,
           what: str) -> subprocess.CompletedProcess:
    """TORCS headless on the race file `race` in the config folder `conf`."""
    try:
        return subprocess.run([str(torcs.binary), "-l", str(conf), "-L", str(torcs.libdir),
                               "-D", str(torcs.datadir), "-r", str(race)],
                              cwd=torcs.datadir, env=env, capture_output=True, text=True,
                              timeout=timeout_s)
    except subprocess.TimeoutExpired:
        raise InputError(f"TORCS race {what} did not end within {timeout_s:.0f} s") from None


def _race_env(home: Path, env: dict[str, str] | None, log: Path | None = None,
              line_csv: Path | None = None) -> dict[str, str]:
    """The environment TORCS runs in: the private home, TORCS's libraries, `env`; with `log`
    (racingline's robot in the race) also its line and telemetry log."""
    run_env = dict(os.environ, HOME=str(home), LD_LIBRARY_PATH=str(SYSTEM_LIBDIR / "lib"))
    if log is not None:
        if line_csv is None and not (env or {}).get("RACINGLINE_EXPORT"):
            raise InputError("racingline's robot needs a line")
        if line_csv is not None:
            run_env["RACINGLINE_LINE"] = str(Path(line_csv).resolve())
        run_env["RACINGLINE_LOG"] = str(log)
    run_env.update(env or {})
    return run_env


def run_race(torcs: Torcs, track: str, module: str, car: str, laps: int = 3,
             line_csv: Path | None = None, env: dict[str, str] | None = None,
             timeout_s: float = 600.0, workdir: Path | None = None) -> RaceResult:
    """Run one race of `laps` laps on `track` with one driver, headless, and read its result."""
    category = track_category(torcs.datadir, track)
    idx = 1 if module == "racingline" else robot_index(torcs.datadir, module, car)
    with tempfile.TemporaryDirectory(prefix="racingline-torcs-",
                                     dir=workdir) as tmp:
        home = Path(tmp)
        conf = _prepare_home(torcs, home, car, {})
        race = home / "race.xml"
        race.write_text(RACE_XML.format(track=track, category=category, laps=laps,
                                        module=module, idx=idx,
                                        drivers=_drivers_xml([(module, idx)])))
        log = home / "telemetry.csv"
        run_env = _race_env(home, env, log if module == "racingline" else None, line_csv)
        proc = _torcs(torcs, conf, race, run_env, timeout_s, f"on {track} with {module}")
        if module == "racingline" and proc.returncode == ROBOT_TIMED_OUT:
            # the robot gave up at RACINGLINE_MAX_TIME_S of race time: what its log says
            tele = read_log(log)
            done = int(tele["lap"][-1]) - 1 if tele is not None else 0
            times = lap_times(tele)
            return RaceResult(module=module, car=car, track=track, laps=max(done, 0),
                              best_lap_s=min(times) if times else None, time_s=None,
                              damage=float(tele["damage"][-1]) if tele is not None else 0.0,
                              top_speed_mps=float(tele["v_mps"].max()) if tele is not None
                              else None, lap_times_s=times, telemetry=tele)
        if proc.returncode != 0:
            tail = (proc.stderr or proc.stdout).strip().splitlines()[-1:] or [""]
            raise InputError(f"TORCS exited with {proc.returncode} on {track} ({tail[0][:200]})")
        ranks = _parse_ranks(home)
        res = ranks[0] if ranks else {}
        tele = read_log(log) if module == "racingline" else None
        return _result(res, module, car, track, tele)


def _result(res: dict[str, str], module: str, car: str, track: str,
            tele: dict[str, np.ndarray] | None) -> RaceResult:
    """A RaceResult from a Rank row of TORCS's results (and racingline's log)."""
    def num(key: str) -> float | None:
        v = res.get(key)
        return float(v) if v not in (None, "") else None

    done = int(num("laps") or 0)
    best = num("best lap time")
    return RaceResult(module=module, car=car, track=track, laps=done,
                      best_lap_s=best if best and best > 0 else None,
                      time_s=num("time"), damage=float(num("dammages") or 0.0),
                      top_speed_mps=num("top speed"), lap_times_s=lap_times(tele),
                      telemetry=tele)


@dataclass(frozen=True)
class FieldResult:
    """One field race: each driver's result in finishing order (TORCS's rank: laps done,
    then time), with its grid slot (0: pole) and TORCS's name for it; racingline's row
    carries its telemetry."""

    track: str
    car: str
    laps: int
    rows: tuple[tuple[str, int, int, RaceResult], ...]  # (name, driver index, slot, result)
    grid: tuple[str, ...]  # the drivers as module:index, in grid order


def run_field(torcs: Torcs, track: str, car: str, drivers: list[tuple[str, int]],
              robotdefs: dict[str, str], laps: int,
              racers: list[tuple[Path, dict[str, str]]],
              timeout_s: float = 900.0) -> FieldResult:
    """One race of `laps` laps on `track` with the drivers (module, index) in grid order,
    every car a `car` (`robotdefs`: copies of robotdef XMLs that give other driver indices
    that car, `field.robotdef_copies`); racingline's drivers ("racingline", i) among them,
    `racers[i - 1]` the line file and environment of driver i (read by it with the suffix
    `env_suffix(i)`), each with its own telemetry log."""
    if not 1 <= len(racers) <= MAX_RACINGLINE:
        raise InputError(f"a field race takes 1 to {MAX_RACINGLINE} racingline cars, "
                         f"not {len(racers)}")
    category = track_category(torcs.datadir, track)
    with tempfile.TemporaryDirectory(prefix="racingline-torcs-") as tmp:
        home = Path(tmp)
        conf = _prepare_home(torcs, home, car, robotdefs, len(racers))
        race = home / "race.xml"
        race.write_text(RACE_XML.format(track=track, category=category, laps=laps,
                                        module="racingline", idx=1,
                                        drivers=_drivers_xml(drivers)))
        logs = [home / f"telemetry{env_suffix(i)}.csv" for i in range(1, len(racers) + 1)]
        run_env = _race_env(home, None)
        for i, ((line_csv, env), log) in enumerate(zip(racers, logs, strict=True), start=1):
            sfx = env_suffix(i)
            run_env[f"RACINGLINE_LINE{sfx}"] = str(Path(line_csv).resolve())
            run_env[f"RACINGLINE_LOG{sfx}"] = str(log)
            run_env.update({k + sfx: v for k, v in env.items()})
        proc = _torcs(torcs, conf, race, run_env, timeout_s, f"on {track} with a field")
        teles = [read_log(log) for log in logs]
        if proc.returncode == ROBOT_TIMED_OUT:
            raise InputError(f"TORCS field race on {track}: a racingline car gave up "
                             "(stuck or far too slow)")
        if proc.returncode != 0:
            tail = (proc.stderr or proc.stdout).strip().splitlines()[-1:] or [""]
            raise InputError(f"TORCS exited with {proc.returncode} on {track} ({tail[0][:200]})")
        slots = {d: k for k, d in enumerate(drivers)}
        rows = []
        for res in _parse_ranks(home):
            key = (res.get("module", ""), int(float(res.get("idx", "-1"))))
            tele = teles[key[1] - 1] if key[0] == "racingline" and \
                1 <= key[1] <= len(teles) else None
            rows.append((res.get("name", key[0]), key[1], slots.get(key, -1),
                         _result(res, key[0], res.get("car", car), track, tele)))
        return FieldResult(track, car, laps, tuple(rows),
                           tuple(f"{m}:{i}" for m, i in drivers))
