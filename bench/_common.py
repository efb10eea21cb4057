"""Shared helpers of the benchmarks: where the shared data is, the cars, tables, JSON output.

The benchmark data lives outside the repository, in the sibling folder `../shared` (tracks of
the TUM racetrack database and the three benchmark cars); nothing of it is copied here.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from racingline import Vehicle
from racingline.track import Track, load_track

SHARED = Path(__file__).resolve().parents[2] / "shared"
TRACK_DIR = SHARED / "tracks" / "tum-racetrack-database" / "tracks"
RACELINE_DIR = SHARED / "tracks" / "tum-racetrack-database" / "racelines"
CAR_DIR = SHARED / "bench" / "cars"
REFERENCE_MODEL = SHARED / "bench" / "reference_laptime.py"
CARS = ("formula", "gt", "road")


def require_shared() -> None:
    """Exit with a clear message when the shared data is not where the benchmarks expect it."""
    missing = [p for p in (TRACK_DIR, CAR_DIR) if not p.is_dir()]
    if missing:
        sys.exit(f"benchmark data not found: {', '.join(map(str, missing))} "
                 f"(expected the shared folder next to the repository, at {SHARED})")


def all_tracks() -> list[str]:
    """Names of every shared track (the CSV stems), sorted."""
    return sorted(p.stem for p in TRACK_DIR.glob("*.csv"))


def track(name: str) -> Track:
    path = TRACK_DIR / f"{name}.csv"
    if not path.is_file():
        sys.exit(f"unknown track '{name}' (shared tracks: {', '.join(all_tracks())})")
    return load_track(path)


def database_raceline(name: str) -> np.ndarray | None:
    """The racetrack database's own racing line of a track (x, y points), None if it has none."""
    path = RACELINE_DIR / f"{name}.csv"
    if not path.is_file():
        return None
    q = np.loadtxt(path, delimiter=",", comments="#", ndmin=2)[:, :2]
    if np.hypot(*(q[-1] - q[0])) == 0.0:  # closed by repeating the first point
        q = q[:-1]
    return np.ascontiguousarray(q)


def car(name: str) -> Vehicle:
    path = CAR_DIR / f"{name}.toml"
    if not path.is_file():
        sys.exit(f"unknown car '{name}' (benchmark cars: {', '.join(CARS)})")
    return Vehicle.load(path)


def names(arg: str | None, default: Sequence[str]) -> list[str]:
    """A comma-separated command-line list, or the default."""
    if not arg:
        return list(default)
    return [s.strip() for s in arg.split(",") if s.strip()]


def add_case_options(ap) -> None:
    """Adds the options of most benchmarks to the parser `ap`: `--tracks` and `--cars` (which
    cases, read with `names`) and `--json` (write_json's destination)."""
    ap.add_argument("--tracks", help="comma-separated shared tracks (default: all 13)")
    ap.add_argument("--cars", help=f"comma-separated cars (default {','.join(CARS)})")
    ap.add_argument("--json", help="also write the results as JSON to this path ('-': stdout)")


def time_calls(fn: Callable[[], Any], rounds: int = 7, round_s: float = 0.2
               ) -> tuple[float, float, int]:
    """Seconds per call of fn: (median, best) over `rounds` rounds of N calls each, N chosen so
    that a round lasts about `round_s`. fn must already be warm (compiled)."""
    n = 1
    while True:  # calibrate: double N until a round takes at least a tenth of round_s
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        dt = time.perf_counter() - t0
        if dt >= round_s / 10 or n >= 1 << 24:
            break
        n *= 2
    n = max(1, int(n * round_s / max(dt, 1e-9)))
    per_call = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        per_call.append((time.perf_counter() - t0) / n)
    return float(np.median(per_call)), float(min(per_call)), n


@dataclass
class Col:
    name: str
    fmt: str = ""  # format spec for the value; text columns leave it empty
    width: int = 0  # 0: the width of the name (at least 6)

    def __post_init__(self) -> None:
        self.width = max(self.width, len(self.name), 6)


class Table:
    """A plain-text table printed row by row (flushed), so long runs show progress."""

    def __init__(self, cols: Sequence[Col], out: TextIO, title: str | None = None) -> None:
        self.cols = list(cols)
        self.out = out
        self.rows: list[dict[str, Any]] = []
        if title:
            print(f"\n{title}", file=out)
        head = "  ".join(self._cell(c, c.name, header=True) for c in self.cols)
        print(head, file=out)
        print("  ".join("-" * c.width for c in self.cols), file=out, flush=True)

    @staticmethod
    def _cell(c: Col, value: Any, header: bool = False) -> str:
        if value is None:
            text = "-"
        elif header or not c.fmt or isinstance(value, str):
            text = str(value)
        else:
            text = format(value, c.fmt)
        left = not c.fmt
        return text.ljust(c.width) if left else text.rjust(c.width)

    def row(self, **values: Any) -> None:
        self.rows.append(values)
        line = "  ".join(self._cell(c, values.get(c.name)) for c in self.cols)
        print(line.rstrip(), file=self.out, flush=True)


def source_revision() -> str:
    """The repository's commit, with '+dirty' when the working tree has uncommitted changes
    (speed figures belong to the code that produced them)."""
    repo = Path(__file__).resolve().parents[1]
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=repo,
                              capture_output=True, text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               cwd=repo, capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return head + ("+dirty" if dirty.strip() else "")


def header(out: TextIO) -> None:
    """One line naming the code and machine the figures come from."""
    m = machine()
    print(f"racingline {m['racingline']} at {m['revision']}; python {m['python']}, numpy "
          f"{m['numpy']}, numba {m['numba']} ({m['numba_threads']} threads), {m['cpus']} CPUs; "
          "timings are wall-clock and depend on the machine's load", file=out, flush=True)


def machine() -> dict[str, Any]:
    import numba

    import racingline
    return {"revision": source_revision(), "python": platform.python_version(),
            "numpy": np.__version__, "numba": numba.__version__,
            "racingline": racingline.__version__, "machine": platform.machine(),
            "cpus": os.cpu_count(), "numba_threads": numba.get_num_threads()}


def write_json(dest: str | None, payload: dict[str, Any]) -> None:
    """Write the results to `dest` ('-': standard output); nothing when dest is None."""
    if dest is None:
        return
    text = json.dumps(payload, indent=2, default=float)
    if dest == "-":
        print(text, flush=True)
    else:
        Path(dest).write_text(text + "\n", encoding="utf-8")


def parse_with_part(ap):
    """Adds `--part K/N` (every N-th case from the K-th: halves side by side) to `ap`, parses
    the command line and prints the header; returns (args, K, N, the table's stream: stderr
    where --json is '-')."""
    ap.add_argument("--part", default="1/1", help="K/N: every N-th track from the K-th")
    args = ap.parse_args()
    try:
        part, parts = (int(x) for x in args.part.split("/"))
        assert 1 <= part <= parts
    except (ValueError, AssertionError):
        ap.error(f"--part: expected K/N with 1 <= K <= N, got '{args.part}'")
    out = sys.stderr if getattr(args, "json", None) == "-" else sys.stdout
    header(out)
    return args, part, parts, out


def field_options(ap, classes: Sequence[str]) -> None:
    """The field-race benches' options: `--tracks` (TORCS's road tracks), `--classes`,
    `--laps` (10), `--json`."""
    ap.add_argument("--tracks", help="comma-separated TORCS tracks (default: the 21 road "
                    "tracks)")
    ap.add_argument("--classes", default=",".join(classes),
                    help=f"comma-separated cars (default {','.join(classes)})")
    ap.add_argument("--laps", type=int, default=10)
    ap.add_argument("--json", help="also write the results as JSON to this path ('-': stdout)")


def field_tracks(args, part: int, parts: int):
    """TORCS set up, and this part's tracks of `--tracks` (default: the road category)."""
    from racingline.torcs.install import setup
    from racingline.torcs.run import category_tracks

    torcs = setup(progress=False)
    tracks = args.tracks.split(",") if args.tracks else category_tracks(torcs.datadir, "road")
    return torcs, tracks[part - 1::parts]
