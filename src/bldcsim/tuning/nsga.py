"""NSGA-II over the observer gains (pymoo, ask/tell): each generation is one parallel batch.

The variables are ``log10`` of (ω_o, ζ, Φ) within :data:`~bldcsim.tuning.gains.SEARCH_BOUNDS`,
the objectives those of :mod:`bldcsim.tuning.evaluation`, the constraints those of
:mod:`bldcsim.tuning.gains`. The scenario's own gains (the derived defaults unless it sets
them) are evaluated once first, as the reference the front is compared with.

Every evaluation is saved as it finishes (:class:`~bldcsim.tuning.store.RecordStore`, named by
generation and index). A resumed run repeats the algorithm with the same seed: it asks for the
same candidates, and those saved under their generation and index, with the same variables,
are read back instead of simulated. Read-back objectives are bit-identical (JSON keeps every
float exactly), so the later generations are the same too.
"""

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.core.evaluator import Evaluator
from pymoo.core.problem import Problem
from pymoo.problems.static import StaticProblem

from bldcsim.config import ConfigError, Settings
from bldcsim.progress import progress_bar
from bldcsim.tuning.evaluation import OBJECTIVE_NAMES, GainsTask, evaluate_gains
from bldcsim.tuning.execution import BatchExecutor
from bldcsim.tuning.gains import (
    CONSTRAINT_NAMES,
    LOG_LOWER,
    LOG_UPPER,
    ObserverGains,
    SlidingConditions,
    scenario_gains,
)
from bldcsim.tuning.store import RecordStore
from bldcsim.tuning.tune_outputs import write_evaluations

DEFAULT_NAME = "default"


@dataclass(frozen=True)
class TuneOptions:
    """What decides a search.

    Attributes
    ----------
    population : int
        Candidates per generation (NSGA-II population), ≥ 2.
    generations : int
        Generations, the first being the initial sample.
    seed : int
        Seed of the algorithm.
    current_noise : float
        Current noise of the runs behind the noise objective, A rms.
    """

    population: int
    generations: int
    seed: int
    current_noise: float


@dataclass(frozen=True)
class TuneResult:
    """The evaluations of a search.

    Attributes
    ----------
    default : dict
        Record of the scenario's own gains.
    evaluations : list of dict
        Record of every candidate, in generation and index order.
    simulated : int
        How many evaluations (the default's included) this process ran; the others were read
        back from the folder.
    """

    default: dict[str, Any]
    evaluations: list[dict[str, Any]]
    simulated: int


@dataclass(frozen=True)
class _Candidate:
    name: str
    role: str  # "default" or "search"
    generation: int | None
    index: int | None
    x: list[float]  # log10 of (ω_o, ζ, Φ)


def tune(settings: Settings, options: TuneOptions, store: RecordStore, executor: BatchExecutor,
         show_progress: bool = True) -> TuneResult:
    """Search the observer gains of ``settings`` (the evaluation scenario) by NSGA-II.

    ``evaluations.parquet`` in the store's folder is rebuilt after every generation.

    Raises
    ------
    ConfigError
        ``--resume`` if a saved evaluation has other variables than the candidate the search
        asks for under its name (the code or the installed pymoo changed since it was saved).
    """
    batch = _Batch(settings, options, store, executor, show_progress)
    reference = _Candidate(DEFAULT_NAME, "default", None, None, scenario_gains(settings).log())
    (default,) = batch.evaluate([reference], "scenario's gains")
    problem = Problem(n_var=len(LOG_LOWER), n_obj=len(OBJECTIVE_NAMES),
                      n_ieq_constr=len(CONSTRAINT_NAMES), xl=LOG_LOWER, xu=LOG_UPPER)
    algorithm = NSGA2(pop_size=options.population)
    algorithm.setup(problem, seed=options.seed, termination=("n_gen", options.generations))
    evaluations: list[dict[str, Any]] = []
    for generation in range(options.generations):
        population = algorithm.ask()
        candidates = [_Candidate(f"g{generation:04d}-i{k:04d}", "search", generation, k,
                                 [float(v) for v in x])
                      for k, x in enumerate(population.get("X"))]
        records = batch.evaluate(candidates,
                                 f"generation {generation + 1}/{options.generations}")
        static = StaticProblem(problem,
                               F=np.array([[r[n] for n in OBJECTIVE_NAMES] for r in records]),
                               G=np.array([[r[n] for n in CONSTRAINT_NAMES] for r in records]))
        Evaluator().eval(static, population)
        algorithm.tell(infills=population)
        evaluations += records
        write_evaluations(store.folder, [default, *evaluations])
    return TuneResult(default, evaluations, batch.simulated)


class _Batch:
    """Evaluates candidates in parallel, reading back the saved ones, saving the new ones."""

    def __init__(self, settings: Settings, options: TuneOptions, store: RecordStore,
                 executor: BatchExecutor, show_progress: bool) -> None:
        self.settings, self.options, self.store = settings, options, store
        self.executor, self.show_progress = executor, show_progress
        self.conditions = SlidingConditions.of(settings)
        self.saved = store.records()
        self.simulated = 0

    def evaluate(self, candidates: Sequence[_Candidate], label: str) -> list[dict[str, Any]]:
        """The records of ``candidates``, in their order."""
        by_name = {c.name: c for c in candidates}
        records = {name: self.saved[name] for name in by_name if name in self.saved}
        for name, record in records.items():
            if record["x"] != by_name[name].x:
                raise ConfigError(f"--resume: the saved evaluation {name} has other gains than "
                                  "the search now asks for (the code changed since it ran)")
        todo = [c for c in candidates if c.name not in records]
        tasks = [GainsTask(self.settings, ObserverGains.from_log(c.x), self.options.current_noise)
                 for c in todo]
        with progress_bar(total=len(candidates), initial=len(records), desc=label, unit="eval",
                  disable=not self.show_progress) as bar:
            for k, outcome in self.executor.run(evaluate_gains, tasks):
                record = self._record(todo[k], outcome)
                self.store.save(todo[k].name, record)
                records[todo[k].name] = record
                self.simulated += 1
                bar.update()
        return [records[c.name] for c in candidates]

    def _record(self, candidate: _Candidate, outcome: dict[str, Any]) -> dict[str, Any]:
        gains = ObserverGains.from_log(candidate.x)
        k1, k3 = self.conditions.gains(gains)
        constraints = self.conditions.constraints(gains)
        return {
            "role": candidate.role,
            "generation": candidate.generation,
            "index": candidate.index,
            "x": candidate.x,
            **vars(gains),
            "k1": k1,
            "k3": k3,
            **dict(zip(CONSTRAINT_NAMES, constraints, strict=True)),
            "feasible": all(value <= 0.0 for value in constraints),
            **outcome,
            "session": self.store.session,
        }
