"""Reading the project's CSV files (tracks, lines, pins) with one-line errors for bad rows.

numpy.loadtxt stops at the first bad row with a message that names neither the column nor,
reliably, the file's line; the CLI promises both, so the few lines of parsing live here.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from .errors import InputError


def read_table(path: str | Path, *, required: Sequence[str], optional: Sequence[str] = (),
               ignored: Sequence[str] = (), headerless: Mapping[int, Sequence[str]] = {},
               what: str = "file", line_numbers: list[int] | None = None
               ) -> dict[str, np.ndarray]:
    """Read a numeric CSV into {column: array}.

    The header is the first non-blank line if it holds letters (a leading '#' is allowed, as in
    the TUM racetrack database); without one, `headerless` maps a column count to the names.
    Columns must be in `required` + `optional` (+ `ignored`, read and dropped); every value must
    be a finite number. Errors name the file, the line and the column. `line_numbers`, if
    given, receives the file line number of each data row.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(f"{path}: no such {what}") from None
    except (OSError, UnicodeDecodeError) as err:
        raise InputError(f"{path}: cannot read {what} ({err})") from None
    names: list[str] | None = None
    rows: list[list[float]] = []
    allowed = set(required) | set(optional) | set(ignored)
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line:
            continue
        if names is None and not rows and _is_header(line):
            names = [c.strip() for c in line.lstrip("#").split(",")]
            for name in names:
                if name not in allowed:
                    raise InputError(f"{path}:{lineno}: unknown column '{name}' (expected "
                                     f"{', '.join(list(required) + list(optional))})")
            for name in required:
                if name not in names:
                    raise InputError(f"{path}:{lineno}: missing column '{name}'")
            if len(set(names)) != len(names):
                raise InputError(f"{path}:{lineno}: a column name appears twice")
            continue
        if line.startswith("#"):
            continue
        if names is None:
            count = len(line.split(","))
            if count not in headerless:
                raise InputError(f"{path}:{lineno}: no header and {count} columns; expected a "
                                 f"header line with {', '.join(required)}")
            names = list(headerless[count])
        cells = line.split(",")
        if len(cells) != len(names):
            raise InputError(f"{path}:{lineno}: expected {len(names)} values "
                             f"({', '.join(names)}), got {len(cells)}")
        row = []
        for name, cell in zip(names, cells, strict=True):
            try:
                value = float(cell)
            except ValueError:
                raise InputError(f"{path}:{lineno}: column '{name}' is not a number: "
                                 f"{cell.strip()!r}") from None
            if not math.isfinite(value):
                raise InputError(f"{path}:{lineno}: column '{name}' is not finite: "
                                 f"{cell.strip()}")
            row.append(value)
        rows.append(row)
        if line_numbers is not None:
            line_numbers.append(lineno)
    if not rows:
        raise InputError(f"{path}: no data rows")
    data = np.asarray(rows, dtype=np.float64)
    return {name: data[:, c].copy() for c, name in enumerate(names or [])
            if name not in ignored}


_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def _is_header(line: str) -> bool:
    """A header: names only (after an optional '#'), none of them a float literal like 'nan'."""
    cells = [c.strip() for c in line.lstrip("#").split(",")]
    return all(_NAME.fullmatch(c) and c.lower() not in ("nan", "inf", "infinity")
               for c in cells)


def write_table(path: str | Path, columns: Mapping[str, np.ndarray], fmt: str = "%.6f") -> None:
    """Write {column: array} as a CSV with a plain header line."""
    names = list(columns)
    data = np.column_stack([np.asarray(columns[c], dtype=np.float64) for c in names])
    np.savetxt(path, data, delimiter=",", header=",".join(names), comments="", fmt=fmt)
