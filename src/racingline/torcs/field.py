"""A field of TORCS robots for one race with racingline's car: who starts, in which slot.

`--field default` is, for car1-trb1, inferno, berniw, olethros and bt, two of each; for
car1-ow1 inferno and olethros, two of each (issue 19). `ROBOT[:N],...` names the robots and how
many of each. A TORCS robot module describes one driver per car it offers (its robotdef XML,
`drivers/<module>/<module>.xml`: index, name, car); a second instance of a robot in the same
car is another of its driver indices, given that car in a copy of the robotdef in the race's
private home (TORCS reads a module's robotdef from the local folder first), so that it drives
the same car with the same code (its setup: that index's own, as TORCS's robots ship them per
index).

The grid: TORCS starts the drivers in the order of the race file's list (`starting order`
"drivers list"); racingline's car goes last, first, or at a slot drawn with `seed`, the robots
keep the order the field names them in.
"""

from __future__ import annotations

import random
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError
from .run import robot_drivers, robot_sections, robotdef_path

#: the issue's default fields per car: robot, count
DEFAULT_FIELDS = {"car1-trb1": (("inferno", 2), ("berniw", 2), ("olethros", 2), ("bt", 2)),
                  "car1-ow1": (("inferno", 2), ("olethros", 2))}
GRIDS = ("last", "first", "random")
#: at most this many cars of one robot module (TORCS's robots offer 10 driver indices)
MAX_PER_ROBOT = 10


@dataclass(frozen=True)
class Entry:
    """One driver of a field: the robot module, its driver index, and the car it was
    described with (before a copy of the robotdef gives it the race's car)."""

    module: str
    idx: int
    own_car: str


def parse_field(text: str, car: str) -> tuple[tuple[str, int], ...]:
    """(robot, count) pairs from `--field`: 'default' (DEFAULT_FIELDS for `car`) or
    'ROBOT[:N],...' (N from 1 to MAX_PER_ROBOT, 1 when left out; a robot named twice adds
    up)."""
    text = text.strip()
    if text == "default":
        if car not in DEFAULT_FIELDS:
            raise InputError(f"--field default: no default field for the car '{car}' "
                             f"(defaults for {', '.join(DEFAULT_FIELDS)}); name the robots, "
                             "e.g. --field inferno:2,berniw:2")
        return DEFAULT_FIELDS[car]
    counts: dict[str, int] = {}
    for part in text.split(","):
        part = part.strip()
        m = re.fullmatch(r"([A-Za-z0-9_\-]+)(?::(\S+))?", part)
        if not m:
            raise InputError(f"--field: '{part}' is not ROBOT or ROBOT:N "
                             "(e.g. --field inferno:2,berniw:2)")
        name, n = m.group(1), m.group(2)
        if n is None:
            count = 1
        elif n.isdigit() and 1 <= int(n) <= MAX_PER_ROBOT:
            count = int(n)
        else:
            raise InputError(f"--field: the count of '{name}' must be a whole number from 1 "
                             f"to {MAX_PER_ROBOT}, got '{n}'")
        if name == "racingline":
            raise InputError("--field: racingline's car is always in the race; name the "
                             "TORCS robots it races")
        counts[name] = counts.get(name, 0) + count
    return tuple(counts.items())


def field_entries(datadir: Path, field: tuple[tuple[str, int], ...], car: str
                  ) -> list[Entry]:
    """The drivers of `field` in `car`: each robot's own driver for the car first, then its
    other driver indices in the robotdef's order (to be given the car by `robotdef_copies`)."""
    out: list[Entry] = []
    for module, count in field:
        try:
            drivers = robot_drivers(datadir, module)
        except InputError as err:
            raise InputError(f"--field: {err}") from None
        own = [(i, c) for i, c in drivers if c == car]
        if not own:
            raise InputError(f"--field: TORCS robot '{module}' has no driver for the car "
                             f"'{car}'")
        others = [(i, c) for i, c in drivers if c != car]
        chosen = (own + others)[:count]
        if len(chosen) < count:
            raise InputError(f"--field: TORCS robot '{module}' offers {len(drivers)} "
                             f"drivers, not {count}")
        out += [Entry(module, i, c) for i, c in chosen]
    return out


def robotdef_copies(datadir: Path, entries: list[Entry], car: str) -> dict[str, str]:
    """{module: robotdef XML text} for each module whose entries include a driver described
    with another car: the module's robotdef with those drivers' car set to `car` (written to
    the race's private home, `drivers/<module>/<module>.xml`)."""
    out = {}
    for module in sorted({e.module for e in entries if e.own_car != car}):
        root = ET.parse(robotdef_path(datadir, module)).getroot()
        idxs = {e.idx for e in entries if e.module == module}
        for robot in robot_sections(root):
            if int(robot.get("name")) in idxs:
                for a in robot:
                    if a.get("name") == "car name":
                        a.set("val", car)
        out[module] = ET.tostring(root, encoding="unicode")
    return out


def grid_slot(n_robots: int, grid: str, seed: int) -> int:
    """racingline's slot (0: pole) on a grid of n_robots + 1 cars."""
    if grid == "last":
        return n_robots
    if grid == "first":
        return 0
    if grid == "random":
        return random.Random(seed).randrange(n_robots + 1)
    raise InputError(f"--grid must be one of {', '.join(GRIDS)}, got '{grid}'")
