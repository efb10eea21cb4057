"""What every line optimizer's `run` returns (`MethodResult`) and the progress it reports
(`Progress`), one type each, so that `optimize` reads every method the same way.

Status codes follow scipy.optimize: 0 is success; the message says how the run ended (IPOPT's
return status, a fallback to the start line, why a search stopped).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

#: the run ended as designed: converged, or its whole schedule done
SUCCESS = 0
#: the run stopped at an iteration, sweep or time limit before it converged
LIMIT = 1
#: the solver failed (an IPOPT failure, a crashed child); the line is the best it had
FAILED = 2


@dataclass(frozen=True, eq=False)
class MethodResult:
    """One method's answer: the line's offsets and the method's own objective value of it,
    what it cost (objective evaluations, iterations in the method's own unit), how it ended
    (`status` as scipy's, `message`), `history` (the method's figure per iteration: the GA's
    best objective per generation, mincurv's sum kappa^2 per iterate) and `info` (figures of
    that method alone, e.g. the NLP's own speeds)."""

    offsets: np.ndarray
    value: float
    evaluations: int
    iterations: int
    status: int = SUCCESS
    message: str = ""
    history: tuple[float, ...] = ()
    info: Mapping[str, Any] = field(default_factory=dict)

    @property
    def success(self) -> bool:
        return self.status == SUCCESS

    def replace(self, **changes: Any) -> MethodResult:
        """A copy with these fields changed."""
        return dataclasses.replace(self, **changes)


@dataclass(frozen=True)
class Progress:
    """One progress event: `method` (the method reporting), `stage` (what it is doing, in
    words), `value` (its current objective or figure, if any), `fraction` (0..1 of the run
    done, where known), and, set by `optimize`: `step` (events so far, 1, 2, ...), `unit` (what
    a step is, e.g. 'sweep') and `done` (the last event of the run)."""

    method: str
    stage: str
    value: float | None = None
    fraction: float | None = None
    step: int = 0
    unit: str = "step"
    done: bool = False


#: what `optimize` and each method's `run` take as `callback`
ProgressCallback = Callable[[Progress], Any]
