"""The scenario model: TOML tables composed from their owners' models, validated in full.

A scenario names the world (``[world]``, validated by the world kind's own
``Config``), the learner's core parameters and the plugin of each stage
(``[learner]``, ``[learner.plugins]``), each selected plugin's own parameters
(``[params.NAME]``, validated by that plugin's ``Params``), the run length and
exploit phase, the seed, what to record (``[record]``, with any observer
plugins) and the non-stationary changes (``[[changes]]``, validated by the
world's change models).  Every key is declared with its default and meaning;
unknown keys are errors, and so is a selected plugin that fails the hook
contract.  Errors become one line naming the file and the dotted key
(:mod:`.messages`), e.g.::

    scenarios/x.toml: learner.beta: Input should be less than or equal to 1 (got 1.5)

:func:`validate_scenario` validates a dict; :func:`ncs_des.config.loading.load`
reads a file and its ``--set`` overrides.
"""

from __future__ import annotations

import json
from typing import Annotated, Any

from pydantic import (
    BaseModel,
    BeforeValidator,
    Field,
    SerializeAsAny,
    TypeAdapter,
    ValidationInfo,
    create_model,
    field_validator,
    model_validator,
)

from .. import limits
from ..kernel.changes import ChangeBase
from ..kernel.world import WorldConfig
from ..plugins.registry import (
    BUILTIN_DIST,
    ChoiceError,
    Registry,
    by_name,
    choose_observers,
    choose_stages,
    find_plugins,
)
from ..plugins.stages import STAGES
from ..strict import Range, Strict, invalid, known_keys, unknown_key, unknown_keys
from ..worlds.registry import world_class
from .moved import MOVED


def notes_of(info: ValidationInfo | None) -> list:
    """Where one validation collects its notes (lines for the user that are not errors)."""
    context = info.context if info is not None else None
    return context.setdefault("notes", []) if isinstance(context, dict) else []


def registry_of(info: ValidationInfo | None) -> Registry:
    """The plugin registry shared by one validation (through its context), or a fresh one."""
    context = info.context if info is not None else None
    if isinstance(context, dict):
        if "registry" not in context:
            context["registry"] = find_plugins()
        return context["registry"]
    return find_plugins()


# ----------------------------------------------------------------- learner
class _Choice(Strict):
    """Which plugin serves each stage (``ncs-des plugins`` lists them).

    A stage the scenario does not name is served by its built-in default,
    even when an installed package provides a plugin of the same name: the
    default is then resolved as ``ncs-des:NAME`` (so the resolved scenario
    says which one ran) and a note names the package (the validation
    context's ``notes``).  A stage the scenario names by an ambiguous bare
    name is an error: it must say ``DIST:NAME``."""

    @model_validator(mode="before")
    @classmethod
    def _builtin_defaults(cls, data, info: ValidationInfo):
        if not isinstance(data, dict):
            return data
        registry, notes = registry_of(info), notes_of(info)
        data = dict(data)
        for stage in STAGES:
            if stage.name in data:
                continue
            others = [s for s in registry.named(stage.default) if s.dist != BUILTIN_DIST]
            if others:
                data[stage.name] = f"{BUILTIN_DIST}:{stage.default}"
                packages = " and ".join(f"{s.dist} {s.version}" for s in others)
                notes.append(f"learner.plugins.{stage.name} is not named, so the built-in {stage.default!r} serves it; "
                             f"{packages} also provide{'s' if len(others) == 1 else ''} a plugin {stage.default!r} "
                             f"(select it as {others[0].ref!r})")  # fmt: skip
        return data

    @model_validator(mode="after")
    def _resolve(self, info: ValidationInfo):
        try:
            choose_stages(self.model_dump(), registry_of(info))
        except ChoiceError as exc:
            raise invalid((exc.key,), str(exc), "plugin") from None
        return self


_choices: dict[str, Any] = {s.name: (str, Field(s.default, description=s.doc)) for s in STAGES}
PluginChoice = create_model("PluginChoice", __base__=_Choice, **_choices)


class LearnerConfig(Strict):
    """What every NCS has.  Defaults are the paper's (section 2) where it gives
    them; the rest are the documented choices of docs/parameters.md.  A
    scheme's own parameters are its plugin's (``[params.NAME]``)."""

    population: int = Field(1000, ge=2, description="P, rules in the rule-base")
    f0: float = Field(20.0, gt=0, le=1e100, description="initial fitness (at most 1e100: sums of fitness stay finite)")
    beta: float = Field(0.9, gt=0, le=1, description="learning rate")
    gamma: float = Field(0.3, ge=0, le=1, description="discount factor")
    phi: float = Field(0.5, ge=0, description="covering trigger: [M] fitness < phi * mean fitness")
    tau: float = Field(0.1, ge=0, lt=1, description="tax on [M] - [A] (ZCS; not given in the paper)")
    ga_rate: float = Field(0.25, ge=0, le=1, description="p, GA invocation probability per step")
    hidden: int = Field(4, ge=1, description="connected hidden nodes of seeded and covering rules")
    hidden_max: int = Field(4, ge=1, description="H_max, hidden nodes a rule can have")
    mu_init: Range = Field((0.0, 1.0), description="mutation rate: uniform seeding range, or one value")
    psi_init: Range = Field((0.0, 1.0), description="constructivism rate: uniform seeding range, or one value")
    omega_init: Range = Field((0.0, 1.0), description="node-addition rate: uniform seeding range, or one value")
    match_cache: int | None = Field(
        None, ge=0, description="distinct inputs cached; default: the world's own choice (0 disables)"
    )
    init_from: str | None = Field(
        None, min_length=1, max_length=4096,
        description="a rule-base file (ncs-des export) the run starts from in place of a seeded rule-base; "
                    "relative to the scenario's folder; default: none (seeded)",
    )  # fmt: skip
    plugins: PluginChoice

    @model_validator(mode="before")
    @classmethod
    def _moved(cls, data):
        if isinstance(data, dict):
            for key in data:
                if key in MOVED:
                    raise invalid((key,), f"moved to {MOVED[key]} (see docs/parameters.md)")
            data = {"plugins": {}, **data}  # validated as given, so errors carry their key
        return data

    @field_validator("mu_init", "psi_init", "omega_init", mode="before")
    @classmethod
    def _one_value(cls, v):
        """A single number seeds every rule at that value ("around a value": give a narrow range)."""
        return [v, v] if isinstance(v, (int, float)) and not isinstance(v, bool) else v

    @field_validator("mu_init", "psi_init", "omega_init")
    @classmethod
    def _rate_range(cls, v):
        if v[0] < 0 or v[1] > 1:
            raise ValueError("rates are probabilities: the range must lie in [0, 1]")
        return v

    @model_validator(mode="after")
    def _hidden(self):
        if self.hidden > self.hidden_max:
            raise ValueError(f"hidden ({self.hidden}) must not exceed hidden_max ({self.hidden_max})")
        return self


# --------------------------------------------------------------------- run
class RunConfig(Strict):
    trials: int = Field(30000, ge=1, le=limits.MAX_TRIALS, description="trials per run")
    exploit_trials: int = Field(2000, ge=0, le=limits.MAX_TRIALS,
                                description="the last trials run with GA off and deterministic selection")
    runs: int = Field(10, ge=1, le=limits.MAX_RUNS, description="independent replicates (the paper averages 10)")
    seed: int = Field(0, ge=0, description="root seed; run i uses SeedSequence(seed).spawn(runs)[i]")
    max_steps_per_trial: int = Field(
        10000, ge=1, le=limits.MAX_STEPS_PER_TRIAL,
        description="a trial that has not reached food after this many steps ends unrewarded"
    )

    @model_validator(mode="after")
    def _exploit(self):
        if self.exploit_trials > self.trials:
            raise ValueError(f"exploit_trials ({self.exploit_trials}) must not exceed trials ({self.trials})")
        return self


class RecordConfig(Strict):
    snapshot_every: int = Field(
        5000, ge=0, le=limits.MAX_TRIALS, description="population snapshot every N trials (0: none but the final one)"
    )
    snapshot_final: bool = Field(True, description="snapshot the population after the last trial")
    flush_every: int = Field(500, ge=1, le=limits.MAX_FLUSH_EVERY,
                             description="trials buffered before each write of their rows (a segment file)")
    checkpoint_every: int = Field(
        0, ge=0, le=limits.MAX_TRIALS,
        description="checkpoint a run every N trials; 0: by wall time instead (checkpoint_seconds)"
    )
    checkpoint_seconds: float = Field(
        30.0, gt=0, le=limits.MAX_CHECKPOINT_SECONDS,
        description="with checkpoint_every = 0: checkpoint at the first trial end this long after the last"
    )
    trajectory_every: int = Field(
        0, ge=0, le=limits.MAX_TRIALS,
        description="robot arena: log the robot's poses of every Nth trial and the last (0: none)"
    )
    actions_every: int = Field(
        0, ge=0, le=limits.MAX_TRIALS,
        description="log each action of every Nth trial and the last, and (robot arena) its trajectory (0: none)"
    )
    births: bool = Field(
        True, description="log every rule written into the rule-base, one row each, under runs/<i>/births (false: none)"
    )
    observers: tuple[str, ...] = Field(
        (), description="observer plugins to run beside the HDF5 recorder (parameters from [params.NAME])"
    )
    host: bool = Field(
        False, description="record the machine's name in the history's metadata (false: it is left out)"
    )


# ---------------------------------------------------------------- scenario
def _change_dispatch(models: dict, world_kind: str):
    """A validator of one ``[[changes]]`` entry by the world's model of its kind."""
    expected = ", ".join(sorted(models)) or "none"

    def validate(item):
        if isinstance(item, BaseModel):
            return item
        if not isinstance(item, dict):
            raise invalid((), f"expected a table with a kind and at_trial (or at_time), got {item!r}")
        kind = item.get("kind")
        if not isinstance(kind, (str, type(None))):
            raise invalid(("kind",), f"expected the name of a change kind (one of: {expected})")
        if kind not in models:
            what = "missing" if kind is None else f"{kind!r} does not apply to {world_kind} worlds"
            raise invalid(("kind",), f"{what} (expected one of: {expected})")
        return models[kind].model_validate(item)

    return validate


def _change_kind(model) -> str:
    return model.model_fields["kind"].annotation.__args__[0]


def world_config(v) -> WorldConfig:
    """``[world]`` validated by its kind's ``Config`` (a ``ValidationError`` if not)."""
    if isinstance(v, WorldConfig):
        return v
    if not isinstance(v, dict):
        raise invalid((), f"expected a table with a kind, got {v!r}")
    kind = v.get("kind")
    if kind is None:
        raise invalid(("kind",), "missing: name the world kind (grid, arena, ...)")
    if not isinstance(kind, str):
        raise invalid(("kind",), "expected the name of a world kind (grid, arena, ...)")
    try:
        world = world_class(kind)
    except LookupError as exc:
        raise invalid(("kind",), str(exc)) from None
    return world.Config.model_validate(v)


def change_list(v, world: WorldConfig) -> list:
    """``[[changes]]`` validated by the change models of ``world``'s kind."""
    models = {_change_kind(m): m for m in world_class(world.kind).changes}
    item = Annotated[Any, BeforeValidator(_change_dispatch(models, world.kind))]
    return TypeAdapter(list[item]).validate_python(v)


class Scenario(Strict):
    title: str = ""
    description: str = ""
    world: SerializeAsAny[WorldConfig]
    learner: LearnerConfig
    run: RunConfig = RunConfig()
    record: RecordConfig = RecordConfig()
    changes: list[SerializeAsAny[ChangeBase]] = []
    params: dict[str, SerializeAsAny[BaseModel]]

    @model_validator(mode="before")
    @classmethod
    def _tables(cls, data):
        """``[learner]`` and ``[params]`` are validated even when absent (their
        defaults and every selected plugin's parameters are resolved)."""
        return {"learner": {}, "params": {}, **data} if isinstance(data, dict) else data

    @field_validator("world", mode="before")
    @classmethod
    def _world(cls, v):
        return world_config(v)

    @field_validator("record")
    @classmethod
    def _observers(cls, record: RecordConfig, info: ValidationInfo):
        learner = info.data.get("learner")
        if learner is not None and record.observers:
            registry = registry_of(info)
            try:
                stages = choose_stages(learner.plugins.model_dump(), registry)
                choose_observers(record.observers, registry, stages)
            except ChoiceError as exc:
                raise invalid(("observers", exc.key), str(exc), "plugin") from None
        return record

    @field_validator("changes", mode="before")
    @classmethod
    def _changes(cls, v, info: ValidationInfo):
        world = info.data.get("world")
        if world is None or not isinstance(v, list):
            return v if world is not None else []
        return change_list(v, world)

    @field_validator("params", mode="before")
    @classmethod
    def _params(cls, v, info: ValidationInfo):
        learner, record = info.data.get("learner"), info.data.get("record")
        if learner is None or record is None:
            return {}
        if not isinstance(v, dict):
            raise invalid((), f"expected tables [params.NAME], got {v!r}")
        registry = registry_of(info)
        stages = choose_stages(learner.plugins.model_dump(), registry)
        observers = choose_observers(record.observers, registry, stages)
        keyed = [(f"learner.plugins.{s}", spec) for s, spec in stages.items()]
        keyed += [(f"record.observers.{i}", spec) for i, spec in enumerate(observers)]
        try:
            selected = by_name(keyed)
        except ChoiceError as exc:
            raise invalid((), f"{exc.key}: {exc}") from None
        for name, table in v.items():
            spec = selected.get(name)
            if spec is None:
                raise invalid((name,),
                              f"no selected plugin is named {name!r} (selected: {', '.join(sorted(selected))})")
            if spec.Params is None:
                raise invalid((name,), f"{spec.label} takes no parameters")
            if not isinstance(table, dict):
                raise invalid((name,), f"expected a table of {name}'s parameters, got {table!r}")
            extra = unknown_keys(spec.Params, table)  # whatever the model's own ``extra``: a typo is never dropped
            if extra:
                raise invalid((name, extra[0]), unknown_key(extra[0], known_keys(spec.Params)))
        models = {name: spec.Params for name, spec in selected.items() if spec.Params is not None}
        fields: dict[str, Any] = {f"p{i}": (model, Field(alias=name)) for i, (name, model) in enumerate(models.items())}
        validated = create_model("params", __base__=Strict, **fields).model_validate({n: v.get(n, {}) for n in models})
        return {name: getattr(validated, f"p{i}") for i, name in enumerate(models)}

    @model_validator(mode="after")
    def _change_times(self):
        """An ``at_trial`` before the run's end; an ``at_time`` only for a world
        that takes timed changes (whether it can come within the run is checked
        with the world built, :func:`ncs_des.runs.validation.check`)."""
        for i, c in enumerate(self.changes):
            if c.at_time is not None:
                if not takes_timed_changes(self.world):
                    physics = getattr(self.world, "physics", None)  # the arena's: only its event physics times them
                    stepped = physics == "stepped"
                    hint = " (use at_trial, or world.physics = \"events\")" if stepped else " (use at_trial)"
                    which = f" with physics = {json.dumps(physics)}" if stepped else ""
                    raise invalid(("changes", i, "at_time"),
                                  f"world kind {json.dumps(self.world.kind)}{which} applies changes between trials "
                                  f"only{hint}")  # fmt: skip
            elif c.at_trial is not None and c.at_trial >= self.run.trials:
                raise invalid(
                    ("changes", i, "at_trial"),
                    f"{c.at_trial} is not before the end of the run ({self.run.trials} trials)",
                )
        return self


def takes_timed_changes(world: WorldConfig) -> bool:
    """Whether the world of ``world`` takes changes at simulated times
    (``World.takes_timed_changes``); a world kind whose answer is not a bool,
    or raises, is refused in one line."""
    cls = world_class(world.kind)
    try:
        answer = cls.takes_timed_changes(world)
    except Exception as exc:  # noqa: BLE001 - a package's code: its failure is one line naming it
        raise invalid(("world", "kind"), f"{cls.__module__}.{cls.__qualname__}.takes_timed_changes() raised "
                                         f"{type(exc).__name__}: {' '.join(str(exc).split())[:200]}") from None
    if not isinstance(answer, bool):
        raise invalid(("world", "kind"), f"{cls.__module__}.{cls.__qualname__}.takes_timed_changes() returned "
                                         f"{answer!r}, expected True or False")
    return answer


def validate_scenario(data: dict, notes: list | None = None) -> Scenario:
    """Validate a scenario dict (one plugin discovery for the whole validation);
    notes for the user (a built-in default another package shadows) are
    appended to ``notes``."""
    context = {"notes": notes if notes is not None else []}
    return Scenario.model_validate(data, context=context)
