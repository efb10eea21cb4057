"""Vehicle model (thesis 2.3, 5.2): the properties that shape the optimal line.

Drive is constant power through a continuously variable transmission, a_drive = P / (m v)
(5.4 with a_ref * v_ref = P / m); drag is turbulent (2.9), downforce quadratic in speed (2.12).
"""

from __future__ import annotations

import difflib
import math
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from .dynamics import PRESET_NAMES, dynamics_for, dynamics_from_dict
from .errors import InputError

G = 9.80665  # m/s^2
RHO = 1.2041  # kg/m^3, air at 20 degC, sea level

PRESETS = PRESET_NAMES

_FIELDS = {
    "name": str,
    "width_m": float,
    "mass_kg": float,
    "mu": float,
    "power_kw": float,
    "frontal_area_m2": float,
    "drag_coefficient": float,
    "downforce_coefficient": float,
}
_POSITIVE = ("width_m", "mass_kg", "mu", "power_kw", "frontal_area_m2")
_NON_NEGATIVE = ("drag_coefficient", "downforce_coefficient")


@dataclass(frozen=True)
class Vehicle:
    """A car, in SI units with the unit in each field's name (the TOML keys, one to one)."""

    name: str
    width_m: float
    mass_kg: float
    mu: float
    power_kw: float
    frontal_area_m2: float
    drag_coefficient: float
    downforce_coefficient: float
    #: the simulator's data (racingline.dynamics.Dynamics) from the TOML's optional
    #: [dynamics] table; None: the preset's by name. Not part of equality: the optimizer's
    #: figures are the point mass's above.
    dynamics: Any = field(default=None, compare=False)

    def __post_init__(self) -> None:
        _check(self.__dict__, "vehicle")

    @property
    def power_w(self) -> float:
        return self.power_kw * 1000.0

    @property
    def k_drag(self) -> float:
        """k_d = rho S c_d / (2 m): drag deceleration per v^2 (2.9, 2.11), 1/m."""
        return RHO * self.frontal_area_m2 * self.drag_coefficient / (2.0 * self.mass_kg)

    @property
    def k_downforce(self) -> float:
        """rho S c_df / (2 m): downforce per unit mass per v^2 (2.12), 1/m."""
        return RHO * self.frontal_area_m2 * self.downforce_coefficient / (2.0 * self.mass_kg)

    @property
    def power_per_mass(self) -> float:
        """P / m = a_ref * v_ref of (5.4), W/kg."""
        return self.power_w / self.mass_kg

    def to_dict(self) -> dict:
        out = {k: getattr(self, k) for k in _FIELDS}
        if self.dynamics is not None:
            out["dynamics"] = self.dynamics.to_dict()
        return out

    def replace(self, **changes: Any) -> Vehicle:
        return Vehicle(**{**{k: getattr(self, k) for k in _FIELDS},
                          "dynamics": self.dynamics, **changes})

    def widened(self, margin_m: float) -> Vehicle:
        """The car 2 margin_m wider: a line optimized for it keeps `margin_m` to spare on each
        side of this car."""
        if not (math.isfinite(margin_m) and margin_m >= 0.0):
            raise InputError(f"margin must be a finite number >= 0 m, got {margin_m}")
        return self.replace(width_m=self.width_m + 2.0 * margin_m)

    def at_grip(self, factor: float) -> Vehicle:
        """The car with its grip scaled by `factor`: mu and the downforce (2.13 scales as
        mu (g + k_df v^2), so both make the grip; a calibration's grip factor scales both)."""
        if not (math.isfinite(factor) and factor > 0.0):
            raise InputError(f"grip factor must be a positive finite number, got {factor}")
        return self.replace(mu=self.mu * factor,
                            downforce_coefficient=self.downforce_coefficient * factor)

    @classmethod
    def from_dict(cls, data: dict, source: str = "vehicle") -> Vehicle:
        """Build from a mapping with exactly the TOML keys (and an optional [dynamics] table,
        whose keys override the preset's of the same name, else gt's); `source` names it in
        errors."""
        data = dict(data)
        table = data.pop("dynamics", None)
        unknown = sorted(set(data) - set(_FIELDS))
        if unknown:
            close = difflib.get_close_matches(unknown[0], list(_FIELDS), n=1)
            hint = f"did you mean '{close[0]}'?" if close else f"allowed: {', '.join(_FIELDS)}"
            raise InputError(f"{source}: unknown key '{unknown[0]}' ({hint})")
        missing = [k for k in _FIELDS if k not in data]
        if missing:
            raise InputError(f"{source}: missing key '{missing[0]}'")
        values = {}
        for key, kind in _FIELDS.items():
            value = data[key]
            if kind is float:
                if isinstance(value, bool) or not isinstance(value, int | float):
                    raise InputError(f"{source}: field '{key}' must be a number, got {value!r}")
                value = float(value)
            elif not isinstance(value, str) or not value:
                raise InputError(f"{source}: field '{key}' must be a non-empty string")
            values[key] = value
        _check(values, source)
        dynamics = None
        if table is not None:
            base = dynamics_for(cls(**values))
            dynamics = dynamics_from_dict(table, source, base)
        return cls(**values, dynamics=dynamics)

    @classmethod
    def load(cls, path: str | Path) -> Vehicle:
        """Read a vehicle TOML file (exactly the keys of the dataclass)."""
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except FileNotFoundError:
            raise InputError(f"{path}: no such vehicle file") from None
        except (OSError, UnicodeDecodeError) as err:
            raise InputError(f"{path}: cannot read ({err})") from None
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as err:
            raise InputError(f"{path}: not valid TOML ({err})") from None
        return cls.from_dict(data, str(path))

    @classmethod
    def preset(cls, name: str) -> Vehicle:
        """One of the built-in cars: 'formula', 'gt', 'road' (the benchmark vehicles) or 'av21'
        (the Dallara AV21 of TUM's 3-D racing-line planning, its figures traced in its TOML)."""
        if name not in PRESETS:
            raise InputError(f"unknown vehicle preset '{name}' (presets: {', '.join(PRESETS)})")
        text = resources.files("racingline").joinpath("cars", f"{name}.toml").read_text()
        return cls.from_dict(tomllib.loads(text), f"preset '{name}'")


def _check(values: dict, source: str) -> None:
    for key in _POSITIVE:
        v = values[key]
        if not math.isfinite(v) or v <= 0.0:
            raise InputError(f"{source}: field '{key}' must be a positive finite number, got {v}")
    for key in _NON_NEGATIVE:
        v = values[key]
        if not math.isfinite(v) or v < 0.0:
            raise InputError(f"{source}: field '{key}' must be a finite number >= 0, got {v}")


def resolve_vehicle(spec: str | Path | Vehicle) -> Vehicle:
    """A Vehicle from a preset name, a TOML path or a Vehicle (the CLI's CAR argument)."""
    if isinstance(spec, Vehicle):
        return spec
    if isinstance(spec, str) and spec in PRESETS:
        return Vehicle.preset(spec)
    path = Path(spec)
    if path.suffix.lower() != ".toml" and not path.exists():
        raise InputError(f"unknown vehicle '{spec}': not a preset ({', '.join(PRESETS)}) "
                         "nor a .toml file")
    return Vehicle.load(path)
