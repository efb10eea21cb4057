"""The arguments the optimizers' kernels take for one problem, by name."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class KernelArgs(NamedTuple):
    """What a line's objective needs besides its points: the objective's id
    (`objectives.OBJECTIVES`), whether the line is closed, the friction coefficient at each
    vertex, the vehicle's k_df, k_d (1/m) and P/m (W/kg), the lap mode's id
    (`laptime.MODES`), the model's envelope (`kernels.envelope`; empty: the point mass) and
    the road's terms (`kernels.road`; empty: flat)."""

    obj: int
    closed: bool
    mu: np.ndarray
    kdf: float
    kd: float
    pm: float
    mode: int
    env: np.ndarray
    road: np.ndarray
