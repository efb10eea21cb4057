"""Pins (the patent's feature): stations s_m where the line must pass at offset_m from the
centre line (left positive), as `optimize(..., pins=...)` takes them, from text or a CSV file."""

from __future__ import annotations

import math
from pathlib import Path

from .csvfile import read_table
from .errors import InputError


def parse_pin(text: str) -> tuple[float, float]:
    """'S_M:OFFSET_M' (e.g. '350:-2.5') as (s_m, offset_m); the error names `--pin`."""
    parts = text.split(":")
    try:
        if len(parts) != 2:
            raise ValueError
        st, off = float(parts[0]), float(parts[1])
    except ValueError:
        raise InputError(f"--pin {text}: expected S_M:OFFSET_M, e.g. 350:-2.5") from None
    if not (math.isfinite(st) and math.isfinite(off)):
        raise InputError(f"--pin {text}: not finite")
    return st, off


def read_pins(path: str | Path) -> list[tuple[float, float]]:
    """The pins of a CSV with columns s_m,offset_m (or two headerless columns)."""
    cols = read_table(path, required=("s_m", "offset_m"), headerless={2: ("s_m", "offset_m")},
                      what="pins file")
    return list(zip(cols["s_m"].tolist(), cols["offset_m"].tolist(), strict=True))
