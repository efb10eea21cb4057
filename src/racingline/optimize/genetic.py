"""The thesis's genetic algorithm (5.4.2, chapter 4) with JGAP's default configuration.

One real gene per vertex, bounded by (5.3); fitness = the objective (lower is better). One
generation, as JGAP's DefaultConfiguration breeds it:

1. crossover: round(0.35 N) times, two parents drawn uniformly (with replacement) from the
   population, one random cut point, two children;
2. mutation: every gene of every member mutates with probability 1/12; a member with at least
   one mutated gene gives one mutated copy. A mutation is JGAP's DoubleGene one: the gene moves
   by (upper - lower) * u, u uniform in [-1, 1), and is redrawn uniformly inside its bounds if
   that leaves them;
3. selection (BestChromosomesSelector, rate 0.90): of the population and its children, the best
   round(0.9 N) are kept and the rest of the N places are filled with clones of the best, in
   order; the best member always survives (elitism), so the best never worsens.

Written here rather than on a GA library: pygad and DEAP fix their own pipelines (parent
selection before breeding, children replacing parents), and JGAP's pool-of-parents-and-children
selection with clone filling and its redraw-on-overflow mutation would mean overriding every
stage of them. Fitness is evaluated in parallel (numba prange); every random draw comes from one
seeded numpy Generator, so a seed fixes the result.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from ..errors import InputError
from ..objectives import objective_kernel
from .result import MethodResult, Progress, ProgressCallback

MUTATION_RATE = 1.0 / 12.0
CROSSOVER_RATE = 0.35
ORIGINAL_RATE = 0.90


@njit(cache=True, parallel=True)
def evaluate_population(r, nrm, genes, obj, mu, kdf, kd, pm, mode, env, road):
    """Objective of each row of genes (pop, n) as offsets on the track (r, nrm)."""
    pop, n = genes.shape
    out = np.empty(pop)
    for c in prange(pop):
        p = np.empty((n, 2))
        for i in range(n):
            p[i, 0] = r[i, 0] + genes[c, i] * nrm[i, 0]
            p[i, 1] = r[i, 1] + genes[c, i] * nrm[i, 1]
        out[c] = objective_kernel(p, obj, mu, kdf, kd, pm, mode, env, road)
    return out


def breed(pop: np.ndarray, lo: np.ndarray, hi: np.ndarray, rng: np.random.Generator
          ) -> np.ndarray:
    """The children of one generation: crossover pairs, then mutated copies (JGAP order)."""
    size, n = pop.shape
    children = []
    for _ in range(int(round(CROSSOVER_RATE * size))):
        a, b = pop[rng.integers(size)], pop[rng.integers(size)]
        cut = int(rng.integers(n))
        children.append(np.concatenate([a[:cut], b[cut:]]))
        children.append(np.concatenate([b[:cut], a[cut:]]))
    mask = rng.random(pop.shape) < MUTATION_RATE
    for c in np.flatnonzero(mask.any(axis=1)):
        child = pop[c].copy()
        genes = np.flatnonzero(mask[c])
        u = rng.random(len(genes)) * 2.0 - 1.0
        value = child[genes] + (hi[genes] - lo[genes]) * u
        out = (value < lo[genes]) | (value > hi[genes])
        redraw = lo[genes] + rng.random(len(genes)) * (hi[genes] - lo[genes])
        child[genes] = np.where(out, redraw, value)
        children.append(child)
    return np.array(children).reshape(-1, n)


def select(pool: np.ndarray, fitness: np.ndarray, size: int) -> tuple[np.ndarray, np.ndarray]:
    """JGAP's BestChromosomesSelector: the best round(0.9 size), then clones of the best."""
    order = np.argsort(fitness, kind="stable")
    keep = max(1, int(round(min(size, len(pool)) * ORIGINAL_RATE)))
    chosen = order[:keep]
    fill = chosen[np.arange(size - keep) % keep]
    idx = np.concatenate([chosen, fill])
    return pool[idx].copy(), fitness[idx].copy()


def run(problem, init: np.ndarray | None = None, *, population: int = 50,
        generations: int = 100, seed: int = 0,
        callback: ProgressCallback | None = None) -> MethodResult:
    """Evolve `population` lines for `generations`; the first generation is `init` (offsets;
    None: the centre line) and random lines within the bounds, so that elitism keeps the
    result never worse than that line (a first generation of random lines alone ended 5x
    slower than the centre line on Spa). `callback` gets a Progress after each generation.
    Returns the best line, its value, history (the best value of each generation, the first
    included), evaluations and iterations (= generations)."""
    ints = (int, np.integer)
    if not (isinstance(population, ints) and population >= 2 and isinstance(generations, ints)
            and generations >= 0):
        raise InputError(f"ga: population must be an integer >= 2 and generations >= 0, "
                         f"got {population} and {generations}")
    rng = np.random.default_rng(seed)
    lo, hi = problem.bounds
    n = problem.n
    pop = lo + rng.random((population, n)) * (hi - lo)
    if init is None:
        init = problem.centre_offsets()
    pop[0] = problem.clip(init)
    r = problem.track.xy
    nrm = np.ascontiguousarray(problem.track.normals)
    ka = problem.kernel_args
    obj, mu, kdf, kd, pm, mode, env = ka.obj, ka.mu, ka.kdf, ka.kd, ka.pm, ka.mode, ka.env
    road = ka.road

    def fitness_of(genes: np.ndarray) -> np.ndarray:
        return evaluate_population(r, nrm, np.ascontiguousarray(genes), obj, mu, kdf, kd, pm,
                                   mode, env, road)

    fit = fitness_of(pop)
    history = [float(fit.min())]
    evaluations = population
    for gen in range(generations):
        children = breed(pop, lo, hi, rng)
        child_fit = fitness_of(children) if len(children) else np.empty(0)
        evaluations += len(children)
        pop, fit = select(np.vstack([pop, children]), np.concatenate([fit, child_fit]),
                          population)
        history.append(float(fit[0]))
        if callback is not None:
            callback(Progress("ga", f"generation {gen + 1}/{generations}", history[-1],
                              (gen + 1) / generations))
    best = int(np.argmin(fit))
    return MethodResult(pop[best].copy(), float(fit[best]), evaluations, int(generations),
                        message=f"{generations} generations of {population}",
                        history=tuple(history))
