"""A tuning study: Optuna's TPE sampler searching a scenario's settings; each trial a history; resumable.

::

    title = "The box task's late time to goal"
    scenario = "../scenarios/phototaxis-obstacle.toml"   # relative to this file
    replicates = 2                                       # run.runs of every trial
    trials = 40                                          # what --trials defaults to
    seed = 1                                             # the sampler's
    storage = "sqlite"                                   # or "journal"
    [set]                                                # applied to every trial
    "run.trials" = 200
    [search]
    "learner.beta" = { low = 0.2, high = 0.9 }           # a float range
    "learner.tau" = { low = 0.01, high = 0.5, log = true }
    "learner.hidden" = { low = 1, high = 8 }             # whole numbers: an int range
    "learner.plugins.cover" = { choices = ["random_matching", "neighbour"] }
    [objective]
    metric = "late_time_to_goal"                         # a per-run figure of the summary
    direction = "minimize"
    combine = "mean"                                     # over the replicates, or "median"
    [pruning]                                            # optional: Optuna's median pruner
    every = 20                                           # trials of a run between reports

A trial's settings are ``--set`` values after the study's ``[set]`` (then
``run.runs = replicates``), so its history ``DIR/trial-NNN.h5`` is the one
``ncs-des run SCENARIO --set ...`` writes with them, bit for bit.  Every trial
keeps the scenario's seed (common random numbers), as a sweep's points do.

The study lives in a real database in ``DIR``: ``optuna.db`` (SQLite through
Optuna's RDB storage: one file, readable by ``sqlite3`` and by Optuna's own
tools) or, with ``storage = "journal"``, ``optuna.journal`` (Optuna's journal
file, for a file system whose locks SQLite cannot trust, e.g. NFS).  Running
the same command again with a larger ``--trials`` continues the study; a
trial a signal stopped resumes from its checkpoints.  A study file whose
scenario, settings, search space, objective or pruning changed is refused.

Trials run in slots: up to ``--jobs`` trials at once, each trial's replicates
one after another (so that its intermediate values come in order), every slot
advancing one replicate per round.  A new trial is asked for at the start of a
round with a TPE sampler seeded from the study's seed and the trial's number:
the same study file, seed and ``--jobs`` give the same trials, resumed or not.
With ``[pruning]``, each run reports the mean of the objective's per-trial
series every ``every`` trials (:mod:`ncs_des.plugins.pruning`); a trial the
median pruner stops keeps its partial history and is marked pruned.  A
trial whose run fails is marked failed, and the study stops with its error
(the other trials in flight resume when it is run again).
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Callable
from contextlib import ExitStack
from decimal import Decimal
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import Field, field_validator, model_validator

from .. import limits
from ..config.loading import Loaded, load
from ..config.overrides import format_value
from ..errors import NcsError, OutputError, ScenarioError
from ..history.atomic import replacing
from ..plugins.context import StudyPoint, TrialReport
from ..plugins.pruning import JOURNAL, SQLITE, open_storage
from ..runs.lock import OutputLock
from ..runs.runner import Task, check_output, finish, prepare, run_tasks
from ..runs.signals import Aborted, Interrupted, at_once
from ..strict import Strict
from ..textfiles import read_text
from .study import Settings, read_study_file, shown
from .sweep import INDEX, RECORD, folder_record, replicates_done

STUDY_NAME = "ncs-des"
#: the database file of each storage
STORAGE_FILES = {"sqlite": "optuna.db", "journal": "optuna.journal"}
#: other names of per-run figures (:func:`ncs_des.analysis.summary.per_run`) an objective may use
ALIASES = {"late_time_to_goal": "time_last", "reach_rate": "reached_last"}
#: the per-run figures, and the per-trial series of the record a pruner reports (None: not prunable)
#: (``exploit_reached`` reports the mean reward: in a Gymnasium world, the share reaching the goal times its reward)
SERIES = {"exploit_steps": "steps", "learning_steps_ma50": "steps", "exploit_reached": "reward",
          "time_last": "time_to_goal", "reached_last": "reached", "final_mean_mu": None,
          "final_mean_hidden": None}  # fmt: skip

Value = bool | int | float | str


class Param(Strict):
    """One searched key: a range (``low``, ``high``; ints when both are whole
    numbers; ``log``, ``step``) or ``choices``."""

    low: int | float | None = Field(None, description="the range's lower end (with high)")
    high: int | float | None = Field(None, description="the range's upper end, included")
    log: bool = Field(False, description="sample the range on a log scale")
    step: int | float | None = Field(None, gt=0, description="the range's grid step (none: continuous)")
    choices: list[Value] | None = Field(None, min_length=1, description="the values to choose from, instead of a range")

    @model_validator(mode="after")
    def _one_kind(self):
        ranged = self.low is not None or self.high is not None
        if self.choices is not None:
            if ranged or self.log or self.step is not None:
                raise ValueError("either choices or a range (low, high), not both")
            return self
        if self.low is None or self.high is None:
            raise ValueError("a range needs low and high (or give choices)")
        if isinstance(self.low, bool) or isinstance(self.high, bool):
            raise ValueError("low and high are numbers")
        if not self.low < self.high:
            raise ValueError(f"low ({self.low}) must be below high ({self.high})")
        if self.log and self.low <= 0:
            raise ValueError("a log range needs low > 0")
        if self.log and self.step is not None:
            raise ValueError("a log range takes no step")
        if self.step is not None and (Decimal(str(self.high)) - Decimal(str(self.low))) % Decimal(str(self.step)):
            # (as Optuna checks it, in decimal: it would otherwise move high, with a warning)
            raise ValueError(f"high - low ({self.high} - {self.low}) is not a whole number of steps of {self.step}")
        return self

    @property
    def integer(self) -> bool:
        return isinstance(self.low, int) and isinstance(self.high, int) and not isinstance(self.step, float)

    def distribution(self) -> Any:
        """Its Optuna distribution."""
        from optuna import distributions as d  # lazy: an optional dependency, the `tune` extra

        if self.choices is not None:
            return d.CategoricalDistribution(self.choices)
        assert self.low is not None and self.high is not None  # (checked above)
        if self.integer:
            return d.IntDistribution(int(self.low), int(self.high), log=self.log, step=int(self.step or 1))
        return d.FloatDistribution(float(self.low), float(self.high), log=self.log,
                                   step=None if self.step is None else float(self.step))

    def ends(self) -> list[Value]:
        """The values :func:`load_tune` checks: a range's two ends, every choice."""
        return list(self.choices) if self.choices is not None else [self.low, self.high]  # type: ignore[list-item]


class Objective(Strict):
    """What a trial's value is: a per-run figure, combined over its replicates."""

    metric: str = Field(description="a per-run figure (exploit_steps, late_time_to_goal, reach_rate, ...)")
    direction: Literal["minimize", "maximize"] = Field(description="whether smaller or larger is better")
    combine: Literal["mean", "median"] = Field("mean", description="how the replicates' values combine")

    @field_validator("metric")
    @classmethod
    def _known(cls, metric: str) -> str:
        if ALIASES.get(metric, metric) not in SERIES:
            raise ValueError(f"{metric!r} is not a per-run figure (known: {', '.join([*SERIES, *ALIASES])})")
        return metric

    @property
    def figure(self) -> str:
        """The :func:`~ncs_des.analysis.summary.per_run` key it reads."""
        return ALIASES.get(self.metric, self.metric)


class Pruning(Strict):
    """Optuna's median pruner: a trial stops where its running value is worse than the other trials' median."""

    every: int = Field(ge=1, description="trials of a run between two intermediate values")
    startup_trials: int = Field(5, ge=0, description="trials finished before any is pruned")
    warmup_blocks: int = Field(1, ge=0, description="a trial's first intermediate values that never prune it")


class TuneConfig(Strict):
    """The keys of a tuning study file."""

    title: str = ""
    description: str = ""
    scenario: str = Field(description="the base scenario, relative to the study file")
    replicates: int = Field(ge=1, le=limits.MAX_RUNS, description="run.runs of every trial")
    trials: int = Field(20, ge=1, le=limits.MAX_POINTS, description="trials of the study (--trials overrides)")
    seed: int = Field(0, ge=0, description="the sampler's seed")
    storage: Literal["sqlite", "journal"] = Field("sqlite", description="the database in the folder")
    set: Settings = Field({}, description="dotted scenario keys set in every trial")
    search: dict[str, Param] = Field(min_length=1, description="dotted scenario keys and their ranges or choices")
    objective: Objective
    pruning: Pruning | None = None

    @field_validator("search")
    @classmethod
    def _no_runs(cls, search: dict) -> dict:
        if "run.runs" in search:
            raise ValueError("run.runs is the study's replicates; it cannot be searched")
        return search

    @model_validator(mode="after")
    def _prunable(self):
        if self.pruning is not None and SERIES[self.objective.figure] is None:
            raise ValueError(f"pruning: objective {self.objective.metric!r} has no per-trial series to report; "
                             "drop [pruning] or tune another metric")
        return self


class Tune:
    """A validated tuning study: its file, text, config, and the text of its base scenario."""

    def __init__(self, path: Path, text: str, config: TuneConfig, scenario_text: str,
                 validate_point: Callable[[Loaded], object] | None = None):
        self.path = path
        self.text = text
        self.config = config
        self.scenario = path.parent / config.scenario
        self.scenario_text = scenario_text
        self.validate_point = validate_point
        self.base: Loaded | None = None  # the scenario with [set] alone, once load_tune has checked it

    def overrides(self, params: dict[str, Any]) -> list[str]:
        """The ``--set`` values of a trial with ``params``."""
        tables = (self.config.set, params, {"run.runs": self.config.replicates})
        return [f"{k}={format_value(v)}" for table in tables for k, v in table.items()]

    def loaded(self, params: dict[str, Any]) -> Loaded:
        """The scenario of a trial with ``params``, loaded and checked."""
        loaded = load(self.scenario, self.overrides(params))
        if self.validate_point is not None:
            self.validate_point(loaded)
        return loaded

    def record(self) -> dict:
        """What the folder remembers of the study, to refuse another one later."""
        c = self.config
        return {
            "kind": "tune", "study": str(self.path), "scenario": str(self.scenario),
            "scenario_text": self.scenario_text, "replicates": c.replicates, "set": c.set, "seed": c.seed,
            "storage": c.storage, "search": {k: p.model_dump(exclude_none=True) for k, p in c.search.items()},
            "objective": c.objective.model_dump(), "pruning": None if c.pruning is None else c.pruning.model_dump(),
        }  # fmt: skip


def load_tune(path, validate_point: Callable[[Loaded], object] | None = None) -> Tune:
    """Read and validate a tuning study file: its keys, the base scenario with
    ``[set]``, and each searched key at both ends of its range (or at every
    choice).  A problem is a one-line :class:`ScenarioError` naming the file and the key."""
    path = Path(path)
    text, config = read_study_file(path, TuneConfig)
    tune = Tune(path, text, config, read_text(path.parent / config.scenario, "scenario"), validate_point)
    try:
        tune.base = tune.loaded({})
    except NcsError as exc:
        raise ScenarioError(f"{path}: the scenario with [set]: {exc}") from None
    for key, param in config.search.items():
        for value in param.ends():
            try:
                tune.loaded({key: value})
            except NcsError as exc:
                raise ScenarioError(f"{path}: search {key!r} at {format_value(value)}: {exc}") from None
    return tune


def storage_text(out_dir: Path, kind: str) -> str:
    """The storage of the study in ``out_dir`` (:func:`ncs_des.plugins.pruning.open_storage`)."""
    path = (out_dir / STORAGE_FILES[kind]).resolve()
    return f"{SQLITE}{path}" if kind == "sqlite" else f"{JOURNAL}{path}"


def trial_file(number: int) -> str:
    return f"trial-{number:03d}.h5"


def check_folder(out_dir: Path, tune: Tune) -> None:
    """Refuse a folder that is a file, has no parent, holds a sweep or another
    tuning study (naming the first difference)."""
    then = folder_record(out_dir, "a tuning study")
    if then is None:
        return
    if then.get("kind") != "tune":
        raise OutputError(f"{out_dir}: holds a sweep, not a tuning study; use another -o")
    now = tune.record()
    for key, what in (("scenario_text", "scenario"), ("replicates", "number of replicates"), ("set", "[set]"),
                      ("search", "search space"), ("objective", "objective"), ("pruning", "pruning"),
                      ("seed", "seed"), ("storage", "storage")):  # fmt: skip
        if then.get(key) != now[key]:
            raise OutputError(f"{out_dir}: holds a tuning study with another {what} ({json.dumps(then.get(key))}, "
                              f"this file: {json.dumps(now[key])}); use another -o")  # fmt: skip


class Slot:
    """A trial in flight: its number, settings, scenario, history and partial folder (None once complete)."""

    def __init__(self, number: int, params: dict[str, Any], loaded: Loaded, out: Path, partial: Path | None):
        self.number, self.params, self.loaded, self.out, self.partial = number, params, loaded, out, partial

    def task(self, tune: Tune, storage: str) -> Task | None:
        """The next replicate to run, None when all are complete."""
        if self.partial is None:
            return None
        index = replicates_done(self.out, tune.config.replicates)
        if index >= tune.config.replicates:
            return None
        report = None
        p = tune.config.pruning
        figure = tune.config.objective.figure
        if p is not None:
            report = TrialReport(storage, STUDY_NAME, self.number, p.every, str(SERIES[figure]),
                                 index * self.loaded.config.run.trials, p.startup_trials, p.warmup_blocks * p.every + 1)
        point = StudyPoint(self.number, f"trial {self.number}", tuple(shown(self.params).items()))
        return Task(self.loaded, self.partial, index, point, report)


def objective_value(tune: Tune, out: Path) -> float:
    """The trial's value: its replicates' figure (:func:`~ncs_des.analysis.summary.per_run`), combined; NaN if none."""
    from ..analysis.summary import per_run  # lazy: read only once a trial is complete

    values = np.array([r.get(tune.config.objective.figure, math.nan) for r in per_run(out)], dtype=np.float64)
    values = values[np.isfinite(values)]
    if not values.size:
        return math.nan
    return float(np.median(values) if tune.config.objective.combine == "median" else values.mean())


def _sampler(seed: int, number: int) -> Any:
    """Trial ``number``'s TPE sampler: seeded from the study's seed and the number alone."""
    import optuna  # lazy: an optional dependency, the `tune` extra

    entropy = int(np.random.SeedSequence([seed, number]).generate_state(1)[0])
    return optuna.samplers.TPESampler(seed=entropy)


def tune(t: Tune, out_dir, trials: int | None = None, jobs: int = 1, progress=None, dask: str | None = None) -> Path:
    """Run the tuning study ``t`` into ``out_dir`` until it has ``trials``
    finished trials (default: the file's), continuing what an earlier run of
    the same study left; return ``out_dir``.  Up to ``jobs`` trials run at
    once, in processes or (``dask`` not None) on Dask, as :func:`~.sweep.sweep`
    runs replicates.  A signal raises :class:`Interrupted` once every run in
    flight has checkpointed; the same command continues."""
    out_dir = Path(out_dir)
    check_folder(out_dir, t)
    target = trials if trials is not None else t.config.trials
    with at_once():
        try:
            with ExitStack() as stack:
                client = None
                if dask is not None:
                    from .on_dask import dask_client  # lazy: dask is an optional dependency

                    client = stack.enter_context(dask_client(dask or None, jobs))
                signum = _tune(t, out_dir, target, jobs, progress, stack, client)
        except Aborted as exc:
            signum = exc.signum
    if signum is not None and not (out_dir / RECORD).is_file():
        raise Interrupted("before the study started; nothing was written", signum, then="again")
    if signum is not None:
        raise Interrupted(f"the trials in flight checkpointed; kept in {out_dir}", signum)
    return out_dir


def _tune(t: Tune, out_dir: Path, target: int, jobs: int, progress, stack: ExitStack, client) -> int | None:
    import optuna  # lazy: an optional dependency, the `tune` extra

    out_dir.mkdir(exist_ok=True)
    storage_name = storage_text(out_dir, t.config.storage)
    storage = open_storage(storage_name)
    pruner = None
    if t.config.pruning is not None:
        p = t.config.pruning
        pruner = optuna.pruners.MedianPruner(n_startup_trials=p.startup_trials,
                                             n_warmup_steps=p.warmup_blocks * p.every + 1)
    study = optuna.create_study(study_name=STUDY_NAME, storage=storage, direction=t.config.objective.direction,
                                load_if_exists=True, pruner=pruner)
    write_record(out_dir, t, study)
    running = optuna.trial.TrialState.RUNNING
    resumable = [ft for ft in study.get_trials(deepcopy=False) if ft.state == running]
    slots: list[Slot] = []
    while True:
        ended = sum(ft.state != running for ft in study.get_trials(deepcopy=False))
        while len(slots) < max(1, jobs) and (resumable or ended + len(slots) < target):
            if resumable:
                ft = resumable.pop(0)
                number, params = ft.number, dict(ft.params)
            else:
                study.sampler = _sampler(t.config.seed, len(study.get_trials(deepcopy=False)))
                trial = study.ask({k: p.distribution() for k, p in t.config.search.items()})
                number, params = trial.number, dict(trial.params)
                trial.set_user_attr("history", trial_file(number))
            slots.append(_open(t, out_dir, number, params, stack))
        if not slots:
            break
        due = [(s, task) for s in slots if (task := s.task(t, storage_name)) is not None]
        tasks = [task for _, task in due]
        if tasks:
            try:
                if client is None:
                    signum = run_tasks(tasks, jobs, progress, named=True)
                else:
                    from .on_dask import run_on_dask  # lazy: dask is an optional dependency

                    signum = run_on_dask(client, tasks, progress)
            except Exception as exc:  # the trial whose run failed is marked failed; the others resume next time
                for s, task in due:
                    if task.raised(exc):
                        study.tell(s.number, state=optuna.trial.TrialState.FAIL)
                write_record(out_dir, t, study)
                raise
            if signum is not None:
                write_record(out_dir, t, study)
                return signum
        slots = _settle(t, study, slots, out_dir, storage_name)
        write_record(out_dir, t, study)
    return None


def _settle(t: Tune, study, slots: list[Slot], out_dir: Path, storage_name: str) -> list[Slot]:
    """After a round: tell Optuna the value of each trial whose replicates are all
    complete (its history packed first); the slots still in flight."""
    import optuna  # lazy: as above

    states = {ft.number: ft.state for ft in study.get_trials(deepcopy=False)}
    left = []
    for s in slots:
        if states[s.number] != optuna.trial.TrialState.RUNNING:  # pruned by its run's observer
            continue
        if s.task(t, storage_name) is not None:  # a replicate to run yet
            left.append(s)
            continue
        if s.partial is not None:
            finish(s.partial, s.out)
        value = objective_value(t, s.out)
        if math.isnan(value):
            study.tell(s.number, state=optuna.trial.TrialState.FAIL)
            write_record(out_dir, t, study)
            raise NcsError(f"{out_dir / trial_file(s.number)}: objective {t.config.objective.metric!r} is "
                           "not a figure of these runs (no finite value); tune another metric")
        study.tell(s.number, value)
    return left


def _open(t: Tune, out_dir: Path, number: int, params: dict[str, Any], stack: ExitStack) -> Slot:
    """A trial's slot: its scenario checked, its history locked and its partial folder made (or found)."""
    out = out_dir / trial_file(number)
    try:
        loaded = t.loaded(params)
    except NcsError as exc:
        raise ScenarioError(f"{t.path}: trial {number} ({', '.join(f'{k} = {v}' for k, v in shown(params).items())}):"
                            f" {exc}") from None
    check_output(out, force=False, resume=True, loaded=loaded)
    stack.enter_context(OutputLock(out))
    partial = prepare(out, loaded, force=False, resume=True)
    return Slot(number, params, loaded, out, partial)


def write_record(out_dir: Path, t: Tune, study) -> None:
    """``study.json`` (the study and one point per trial: file, settings, state,
    value of a complete trial, last intermediate value and its step) and
    ``index.csv`` (one row per trial), each written whole."""
    import optuna  # lazy: an optional dependency, the `tune` extra

    keys = list(t.config.search)
    points, rows = [], []
    for ft in study.get_trials(deepcopy=False):
        values = shown({k: ft.params[k] for k in keys if k in ft.params})
        state = ft.state.name.lower()
        value = ft.value if ft.state == optuna.trial.TrialState.COMPLETE else None
        last = ft.intermediate_values[max(ft.intermediate_values)] if ft.intermediate_values else None
        file = trial_file(ft.number)
        points.append({"file": file, "values": values, "overrides": t.overrides(dict(ft.params)), "state": state,
                       "value": value, "trial": ft.number, "last_step": max(ft.intermediate_values, default=None),
                       "last_reported": last})
        rows.append([ft.number, state, "" if value is None else repr(value), *values.values(), file,
                     replicates_done(out_dir / file, t.config.replicates),
                     "" if last is None else max(ft.intermediate_values), "" if last is None else repr(last)])
    with replacing(out_dir / RECORD) as tmp:
        tmp.write_text(json.dumps(t.record() | {"points": points}, indent=1), encoding="utf-8")
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(["trial", "state", "objective", *keys, "file", "replicates_done", "last_step", "last_reported"])
    writer.writerows(rows)
    with replacing(out_dir / INDEX) as tmp:
        tmp.write_text(text.getvalue(), encoding="utf-8")


def optuna_study(folder) -> Any:
    """The Optuna study of a folder ``ncs-des tune`` wrote, loaded from its database (to read or plot)."""
    import optuna  # lazy: an optional dependency, the `tune` extra

    folder = Path(folder)
    record = json.loads((folder / RECORD).read_text(encoding="utf-8"))
    kind = record.get("storage") if isinstance(record, dict) else None
    if kind not in STORAGE_FILES or not (folder / STORAGE_FILES[kind]).is_file():
        raise NcsError(f"{folder}: no Optuna database ({' or '.join(STORAGE_FILES.values())}) beside {RECORD}")
    return optuna.load_study(study_name=STUDY_NAME, storage=open_storage(storage_text(folder, kind)))


def is_tune_folder(path) -> bool:
    """Whether ``path`` is a folder ``ncs-des tune`` wrote (its ``study.json`` says ``kind = tune``)."""
    record = Path(path) / RECORD
    if not record.is_file():
        return False
    try:
        return json.loads(record.read_text(encoding="utf-8")).get("kind") == "tune"
    except (OSError, ValueError, AttributeError):
        return False

