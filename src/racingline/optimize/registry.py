"""The line optimizers by name: each method registered once, with its `run`, its options and
its progress unit.

A method's `run(problem, init, *, <options>, callback=None) -> MethodResult` (`init`: start
offsets or None for the method's own start; the GA also takes `seed`). Its options are read
from the signatures of `run` and of the functions it hands its other keywords to (`forwards`),
so the table of options cannot drift from the code, and `optimize` checks a call's options
once, against them. The glue some methods need lives here too: the linear search's warm
starts, mintime's stage events, the NLP's start from mintime's line and its fallback.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InputError
from . import curvature, genetic, linear, mintime, nlp, spring
from .problem import LineProblem
from .result import MethodResult, Progress, ProgressCallback

#: keywords that `optimize` itself passes, never options
RESERVED = ("callback", "seed")


@dataclass(frozen=True)
class Method:
    """A registered method: `run`, its `options` (from the signatures), `unit` (what one of
    its progress steps is) and `seeded` (its run takes `seed`)."""

    name: str
    run: Callable[..., MethodResult]
    unit: str
    options: tuple[str, ...]
    seeded: bool

    def check(self, options: Mapping[str, Any]) -> None:
        """An InputError naming the first option this method does not have."""
        unknown = sorted(set(options) - set(self.options))
        if unknown:
            raise InputError(f"method '{self.name}' has no option '{unknown[0]}' (options: "
                             f"{', '.join(self.options) or 'none'})")


def keyword_options(*functions: Callable[..., Any]) -> tuple[str, ...]:
    """The keyword parameters of these functions (their options), less the RESERVED ones."""
    names: set[str] = set()
    for fn in functions:
        for p in inspect.signature(fn).parameters.values():
            if p.kind is inspect.Parameter.KEYWORD_ONLY and p.name not in RESERVED:
                names.add(p.name)
    return tuple(sorted(names))


_METHODS: dict[str, Method] = {}


def register(name: str, run: Callable[..., MethodResult], unit: str,
             forwards: tuple[Callable[..., Any], ...] = ()) -> Method:
    """Register `run` as method `name`; `forwards`: the functions it passes **options to."""
    if name in _METHODS:
        raise ValueError(f"method '{name}' is registered already")
    params = inspect.signature(run).parameters
    method = Method(name, run, unit, keyword_options(run, *forwards), "seed" in params)
    _METHODS[name] = method
    return method


def get(name: str) -> Method:
    """The method of this name, or an InputError listing them."""
    if name not in _METHODS:
        raise InputError(f"unknown method '{name}' (methods: {', '.join(_METHODS)})")
    return _METHODS[name]


def methods_with(option: str) -> tuple[str, ...]:
    """The methods that take `option`."""
    return tuple(m for m in names() if option in get(m).options)


def names() -> tuple[str, ...]:
    """The registered methods' names, in the order they were registered."""
    return tuple(_METHODS)


# ---------------------------------------------------------------- glue of some methods


def linear_search(problem: LineProblem, init: np.ndarray | None = None, *,
                  warm_start: str | tuple[str, ...] | None = ("curvature", "angles"),
                  levels: int | None = None, callback: ProgressCallback | None = None,
                  **options: Any) -> MethodResult:
    """The linear algorithm. For the time objective without a start line, by default: the
    curvature and the angle objectives first (with the resolution scheme), then time at full
    resolution from each of their lines, keeping the faster; per-vertex moves on time alone
    stall near the centre line (the thesis's 5.4.1 remark), while these lines are close to
    fast ones. The result is never slower than the centre line."""
    if problem.objective != "time" or init is not None or not warm_start:
        start = init if init is not None else problem.centre_offsets()
        return linear.run(problem, start, levels=levels, callback=callback, **options)
    names_ = (warm_start,) if isinstance(warm_start, str) else tuple(warm_start)
    for name in names_:
        if name not in ("curvature", "length", "angles"):
            raise InputError(f"unknown warm_start '{name}' (curvature, length, angles)")
    centre = problem.centre_offsets()
    best: MethodResult | None = None
    origin = ""
    evals = sweeps = 0
    for name in names_:
        pre = LineProblem(problem.track, problem.vehicle, name, problem.mode, problem.pins,
                          corridor=problem.corridor)
        first = linear.run(pre, centre, levels=levels, callback=callback, **options)
        res = linear.run(problem, first.offsets, levels=0 if levels is None else levels,
                         callback=callback, **options)
        evals += first.evaluations + res.evaluations
        sweeps += first.iterations + res.iterations
        if best is None or res.value < best.value:
            best, origin = res, f"the {name} line"
    assert best is not None
    if problem.evaluate(centre) < best.value:
        res = linear.run(problem, centre, levels=levels, callback=callback, **options)
        evals += res.evaluations
        sweeps += res.iterations
        if res.value < best.value:
            best, origin = res, "the centre line"
    return best.replace(evaluations=evals, iterations=sweeps,
                        message=f"from {origin} (warm starts: {', '.join(names_)}); "
                        f"{best.message}")


class _MintimeStages:
    """mintime's stage dicts as Progress events, with the fraction of its stages done."""

    def __init__(self, callback: ProgressCallback, prefix: str = "") -> None:
        self.callback = callback
        self.prefix = prefix
        self.done = 0

    def __call__(self, info: dict) -> None:
        self.done += 1
        total = info["stages"]
        self.callback(Progress("mintime", f"{self.prefix}level {info['levels'] - info['level']}/"
                               f"{info['levels']}, eps {info['eps']:g}, {info['n']} points",
                               info["value"], min(1.0, self.done / total)))


def mintime_search(problem: LineProblem, init: np.ndarray | None = None, *,
                   callback: ProgressCallback | None = None, **options: Any) -> MethodResult:
    """mintime.run, its stages reported as Progress events."""
    stages = None if callback is None else _MintimeStages(callback)
    return mintime.run(problem, init, callback=stages, **options)


def nlp_reference(problem: LineProblem, init: np.ndarray | None = None, *,
                  callback: ProgressCallback | None = None, **options: Any) -> MethodResult:
    """The NLP reference (optional extra racingline[nlp]) in a child process, by default
    started from mintime's line (IPOPT converges far more often from there than from the centre
    line); an IPOPT run that does not end better than its start line (say, at its iteration
    limit) returns the start line, and its message says so."""
    if init is None:
        stages = None if callback is None else _MintimeStages(callback, "start line: ")
        init = mintime.run(problem, callback=stages).offsets
    res = nlp.run_isolated(problem, init, callback=callback, **options)
    start = problem.clip(init)
    start_value = problem.evaluate(start)
    if start_value < res.value:
        res = res.replace(offsets=start, value=start_value,
                          message=f"{res.message}; fell back to the start line ({start_value:.6g}"
                          f" s, IPOPT's line {res.value:.6g} s)")
    return res


register("linear", linear_search, "sweep", forwards=(linear.run,))
register("ga", genetic.run, "gen")
register("mintime", mintime_search, "stage", forwards=(mintime.run,))
register("mincurv", curvature.run_mincurv, "step")
register("shortest", curvature.run_shortest, "step")
register("spring", spring.run, "step")
register("nlp", nlp_reference, "step", forwards=(nlp.run,))
