"""Scenario files: TOML, validated in full before anything runs.

A scenario names the world, the learner's parameters and plugins, the run
length and exploit phase, the seed, what to record, and the non-stationary
changes keyed by trial.  Every key is declared below with its default and its
meaning; unknown keys are errors (a typo must not be silently ignored).

Errors are :class:`~ncs_des.errors.ScenarioError` with one line naming the
file, the dotted key and what was expected, e.g.::

    scenarios/x.toml: learner.beta: Input should be less than or equal to 1 (got 1.5)
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path
from typing import Annotated, Literal, Union

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from .errors import ScenarioError
from .plugins.builtin import DEFAULTS


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


Range = Annotated[tuple[float, float], Field(description="[low, high]")]


def _ordered(v, what="range"):
    if v is not None and v[0] > v[1]:
        raise ValueError(f"{what} [low, high] needs low <= high, got {list(v)}")
    return v


# ------------------------------------------------------------------ world
class GridWorldConfig(Strict):
    """A maze read from a text map (``.`` blank, ``T``/``O`` tree, ``F`` food)."""

    kind: Literal["grid"]
    map: str = Field(description="map file relative to the scenario file, or a built-in map name (woods1)")
    reward: float = Field(1000.0, description="reward for stepping onto food (paper: 1000)")
    toroidal: bool = Field(True, description="edges wrap around (Woods1 is toroidal)")


Point = tuple[float, float]


class ArenaConfig(Strict):
    """The robot arena of paper sections 7-9 on pymunk (metres, seconds, radians
    in code; degrees in files).  Light 0 is at the west end (x = 0), light 1 at
    the east end (x = width); each sits inside a curved bumper facing the arena.
    Values the paper gives are marked (paper); the rest are ours (docs/parameters.md)."""

    kind: Literal["arena"]
    width: float = Field(2.2, gt=0, description="arena size x, metres (paper: 2.2)")
    height: float = Field(1.7, gt=0, description="arena size y, metres (paper: 1.7)")
    box: bool = Field(False, description="the 0.4 m x 0.5 m box in the centre (paper: the obstacle task)")
    box_size: Point = Field((0.4, 0.5), description="box extent x, y in metres (paper: 0.4 x 0.5)")
    box_centre: Point | None = Field(None, description="box centre, metres; default the arena's centre")
    ir: bool = Field(False, description="the three IR readings are inputs too (6 inputs; paper: the obstacle task)")
    first_lit: Literal[0, 1] = Field(1, description="which light is on in trial 0 (0 west, 1 east)")
    bumper_radius: float = Field(0.2, gt=0, description="radius of the curved bumper around each light, metres")
    robot_radius: float = Field(0.12, gt=0, description="the robot's body is a disc of this radius, metres")
    wheel_base: float = Field(
        0.1, gt=0, description="distance between the driven wheels, metres (a turn's radius is 1.5 wheel bases)"
    )
    speed: float = Field(
        0.122, gt=0, description="wheel speed going forward, m/s (the paper's ~12 s optimum); a turn halves one wheel"
    )
    light_sensor_angles: tuple[float, float, float] = Field(
        (45.0, 0.0, -45.0), description="left, centre, right light sensor directions, degrees from heading"
    )
    light_range: float = Field(5.0, gt=0, description="light sensors read 0 beyond this distance, metres (paper: ~5 m)")
    ir_angles: tuple[float, float, float] = Field(
        (30.0, 0.0, -30.0), description="left, centre, right IR ray directions, degrees from heading"
    )
    ir_range: Point = Field((0.03, 3.0), description="IR effective range, metres (paper: 3 cm to 3 m)")
    ir_response: Literal["linear", "log"] = Field(
        "linear",
        description="IR reading between the range ends: linear in the distance, or in log(distance) (finer when near)",
    )
    physics_dt_ms: int = Field(10, ge=1, description="fixed physics step, milliseconds (one kernel tick is 1 ms)")
    sample_period_ms: int = Field(100, ge=1, description="sensors are sampled this often while an action runs")
    max_action_ms: int = Field(5000, ge=1, description="an action running this long times out")
    bump_reverse: float = Field(0.10, ge=0, description="after a bump the robot reverses this far, metres (paper: 10 cm)")
    max_trial_seconds: float = Field(300.0, gt=0, description="a trial not at the goal after this long ends unrewarded")
    reward: float = Field(1000.0, description="external reward at the lit bumper")
    start_pose: tuple[float, float, float] | None = Field(
        None, description="trial 0 pose [x, y, heading degrees]; default: in front of the unlit light, facing the lit one"
    )

    @model_validator(mode="after")
    def _periods(self):
        if self.sample_period_ms % self.physics_dt_ms or self.max_action_ms % self.physics_dt_ms:
            raise ValueError(
                f"sample_period_ms ({self.sample_period_ms}) and max_action_ms ({self.max_action_ms}) "
                f"must be multiples of physics_dt_ms ({self.physics_dt_ms})"
            )
        if not 0 < self.ir_range[0] < self.ir_range[1]:
            raise ValueError(f"ir_range needs 0 < min < max, got {list(self.ir_range)}")
        return self


WorldConfig = Annotated[Union[GridWorldConfig, ArenaConfig], Field(discriminator="kind")]


# ----------------------------------------------------------------- learner
class PluginChoice(Strict):
    """Which registered plugin serves each stage (``ncs-des plugins`` lists them)."""

    representation: str = DEFAULTS["representation"]
    match: str = DEFAULTS["match"]
    cover: str = DEFAULTS["cover"]
    select_action: str = DEFAULTS["select_action"]
    continuation: str = DEFAULTS["continuation"]
    reinforce: str = DEFAULTS["reinforce"]
    discover: str = DEFAULTS["discover"]
    select_parents: str = DEFAULTS["select_parents"]
    mutate: str = DEFAULTS["mutate"]
    constructivism: str = DEFAULTS["constructivism"]
    delete: str = DEFAULTS["delete"]


class LearnerConfig(Strict):
    """NCS parameters.  Defaults are the paper's (section 2) where it gives
    them; the rest are the documented choices of docs/parameters.md."""

    population: int = Field(1000, ge=2, description="P, rules in the rule-base")
    f0: float = Field(20.0, gt=0, description="initial fitness")
    beta: float = Field(0.9, gt=0, le=1, description="learning rate")
    gamma: float = Field(0.3, ge=0, le=1, description="discount factor")
    phi: float = Field(0.5, ge=0, description="covering trigger: [M] fitness < phi * mean fitness")
    tau: float = Field(0.1, ge=0, lt=1, description="tax on [M] - [A] (ZCS; not given in the paper)")
    ga_rate: float = Field(0.25, ge=0, le=1, description="p, GA invocation probability per step")
    hidden: int = Field(4, ge=1, description="connected hidden nodes of seeded and covering rules")
    hidden_max: int = Field(4, ge=1, description="H_max, hidden nodes a rule can have")
    weight_init: Range = Field((-1.0, 1.0), description="uniform seeding range of weights")
    weight_bounds: Range = Field(
        (-1.0, 1.0), description="weights clipped to this after mutation ('maximum allowed range'); [-inf, inf]: unbounded"
    )
    mutation_step: float = Field(1.0, gt=0, description="s.d. of the Gaussian step added to a mutated gene")
    mu_init: Range = Field((0.0, 1.0), description="mutation rate: uniform seeding range, or one value")
    psi_init: Range = Field((0.0, 1.0), description="constructivism rate: uniform seeding range, or one value")
    omega_init: Range = Field((0.0, 1.0), description="node-addition rate: uniform seeding range, or one value")
    rbf_centre_init: Range = Field((0.0, 1.0), description="RBF centres: uniform seeding range (paper: [0, 1])")
    rbf_spread_init: Range = Field((0.0, 1.0), description="RBF spreads: uniform seeding range (paper: [0, 1])")
    rbf_spread_min: float = Field(0.01, gt=0, description="RBF spreads are kept at or above this after mutation")
    rate_max: float = Field(1.0, gt=0, description="self-adapted rates are capped here (the seeding range's top)")
    cover_batch: int = Field(16, ge=1, description="random candidates drawn at once when covering")
    cover_max_tries: int = Field(10000, ge=1, description="give up covering after this many candidates")
    match_cache: int | None = Field(
        None, ge=0, description="distinct inputs cached; default: the world's own choice (0 disables)"
    )
    bias: bool = Field(True, description="hidden and output nodes have a bias weight")
    reward_discount: float = Field(
        0.01, ge=0, description="T-NCS phi: external reward paid as exp(-phi * t_total), per second (Table 1 lost)"
    )
    internal_discount: float = Field(
        0.05, ge=0, description="T-NCS eta: internal payment discounted by exp(-eta * t_i), per second (Table 1 lost)"
    )
    bump_ends_chain: bool = Field(
        False, description="T-NCS: an action ended by a bump is not paid by the next action set (the bump's signal)"
    )
    ga_per_trial: int = Field(2, ge=0, description="T-NCS: GA invocations at the end of each trial (paper: twice)")
    match_threshold: float = Field(
        0.0, ge=0, description="a rule matches only if its advocated output exceeds this (0: the paper's rule)"
    )
    plugins: PluginChoice = PluginChoice()

    @field_validator("mu_init", "psi_init", "omega_init", mode="before")
    @classmethod
    def _one_value(cls, v):
        """A single number seeds every rule at that value ("around a value": give a narrow range)."""
        return [v, v] if isinstance(v, (int, float)) and not isinstance(v, bool) else v

    @field_validator("weight_init", "weight_bounds", "mu_init", "psi_init", "omega_init", "rbf_centre_init", "rbf_spread_init")
    @classmethod
    def _range(cls, v):
        return _ordered(v)

    @field_validator("mu_init", "psi_init", "omega_init")
    @classmethod
    def _rate_range(cls, v):
        if v[0] < 0:
            raise ValueError(f"rates are probabilities: low must be >= 0, got {v[0]}")
        return v

    @model_validator(mode="after")
    def _hidden(self):
        if self.hidden > self.hidden_max:
            raise ValueError(f"hidden ({self.hidden}) must not exceed hidden_max ({self.hidden_max})")
        return self


# --------------------------------------------------------------------- run
class RunConfig(Strict):
    trials: int = Field(30000, ge=1, description="trials per run")
    exploit_trials: int = Field(2000, ge=0, description="the last trials run with GA off and deterministic selection")
    runs: int = Field(10, ge=1, description="independent replicates (the paper averages 10)")
    seed: int = Field(0, ge=0, description="root seed; run i uses SeedSequence(seed).spawn(runs)[i]")
    max_steps_per_trial: int = Field(
        10000, ge=1, description="a trial that has not reached food after this many steps ends unrewarded"
    )

    @model_validator(mode="after")
    def _exploit(self):
        if self.exploit_trials > self.trials:
            raise ValueError(f"exploit_trials ({self.exploit_trials}) must not exceed trials ({self.trials})")
        return self


class RecordConfig(Strict):
    snapshot_every: int = Field(
        5000, ge=0, description="population snapshot every N trials (0: none but the final one)"
    )
    snapshot_final: bool = Field(True, description="snapshot the population after the last trial")
    flush_every: int = Field(500, ge=1, description="trials buffered before each write to the file")
    trajectory_every: int = Field(
        0, ge=0, description="robot arena: log the robot's poses of every Nth trial and the last (0: none)"
    )


# ----------------------------------------------------------------- changes
class ChangeBase(Strict):
    at_trial: int = Field(ge=0, description="applied before this 0-based trial, i.e. after at_trial trials")


class MoveFood(ChangeBase):
    """Move the food to cell ``to`` = [row, column] (0-based, top-left origin)."""

    kind: Literal["move_food"]
    to: tuple[int, int]
    vacated: Literal["swap", "blank"] = Field(
        "swap", description="swap: the destination's old content fills the food's old cell; blank: it becomes blank"
    )


class SetCell(ChangeBase):
    """Set one cell [row, column] to blank, tree or food."""

    kind: Literal["set_cell"]
    cell: tuple[int, int]
    to: Literal["blank", "tree", "food"]


class SwapInputs(ChangeBase):
    """Swap two inputs of the learner (arena: the paper's left/right light swap is [0, 2])."""

    kind: Literal["swap_inputs"]
    inputs: tuple[int, int] = Field(description="0-based input indices; arena: 0-2 light L/C/R, 3-5 IR L/C/R")


class SetBox(ChangeBase):
    """Put the arena's box in, take it out, or move it."""

    kind: Literal["set_box"]
    present: bool = True
    centre: Point | None = Field(None, description="new centre, metres; default: where it was (or the centre)")


class SetLit(ChangeBase):
    """Switch which light is on at the start of this trial (0 west, 1 east)."""

    kind: Literal["set_lit"]
    light: Literal[0, 1]


CHANGE_MODELS = (MoveFood, SetCell, SwapInputs, SetBox, SetLit)
Change = Annotated[Union[CHANGE_MODELS], Field(discriminator="kind")]
CHANGE_KINDS = {m.model_fields["kind"].annotation.__args__[0] for m in CHANGE_MODELS}
#: which world kinds accept which change kinds
CHANGES_FOR_WORLD = {"grid": {"move_food", "set_cell"}, "arena": {"swap_inputs", "set_box", "set_lit"}}


class Scenario(Strict):
    title: str = ""
    description: str = ""
    world: WorldConfig
    learner: LearnerConfig = LearnerConfig()
    run: RunConfig = RunConfig()
    record: RecordConfig = RecordConfig()
    changes: list[Change] = []

    @model_validator(mode="after")
    def _changes(self):
        for i, c in enumerate(self.changes):
            if c.kind not in CHANGES_FOR_WORLD[self.world.kind]:
                allowed = ", ".join(sorted(CHANGES_FOR_WORLD[self.world.kind]))
                raise ValueError(f"changes.{i}.kind: {c.kind!r} does not apply to {self.world.kind} worlds (expected one of: {allowed})")
            if c.at_trial >= self.run.trials:
                raise ValueError(
                    f"changes.{i}.at_trial: {c.at_trial} is not before the end of the run ({self.run.trials} trials)"
                )
        return self


# ------------------------------------------------------------------ loading
class Loaded:
    """A validated scenario with where it came from.

    ``text``: the file as written; ``overrides``: the ``--set`` pairs applied;
    ``base_dir``: where relative paths (maps) are resolved.
    """

    def __init__(self, config: Scenario, path: Path, text: str, overrides: list, raw_overrides=()):
        self.config = config
        self.path = path
        self.text = text
        self.overrides = overrides
        self.raw_overrides = list(raw_overrides)
        self.base_dir = path.parent

    def resolved_json(self) -> str:
        return json.dumps(self.config.model_dump(mode="json"), indent=1, sort_keys=True)


def _where(loc) -> str:
    return ".".join(str(p) for p in loc)


def format_validation(err: ValidationError, source: str) -> str:
    """First error of ``err`` as one line: ``source: key: message (got value)``."""
    e = err.errors()[0]
    loc = list(e["loc"])
    # discriminated unions put the tag name in loc: drop it for a readable path
    if len(loc) >= 3 and loc[0] == "changes" and loc[2] in CHANGE_KINDS:
        del loc[2]
    if len(loc) >= 2 and loc[0] == "world" and loc[1] in CHANGES_FOR_WORLD:
        del loc[1]
    msg = e["msg"]
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, ") :]
    got = ""
    if e["type"] not in ("missing", "extra_forbidden") and "input" in e and not isinstance(e["input"], dict):
        got = f" (got {e['input']!r})"
    if e["type"] == "extra_forbidden":
        msg = "unknown key"
    more = len(err.errors()) - 1
    tail = f" [and {more} more error{'s' if more > 1 else ''}]" if more else ""
    key = _where(loc)
    return f"{source}: {key + ': ' if key else ''}{msg}{got}{tail}"


def parse_value(text: str):
    """A ``--set`` value: TOML syntax if it parses (``3000``, ``true``,
    ``[0, 0.01]``, ``"x"``), else the plain string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def apply_override(data: dict, key: str, value) -> None:
    """Set dotted ``key`` in nested ``data``; list items by index (``changes.0.at_trial``)."""
    parts = key.split(".")
    node = data
    for i, part in enumerate(parts[:-1]):
        nxt = parts[i + 1]
        if isinstance(node, list):
            node = node[int(part)]
            continue
        if part not in node or not isinstance(node[part], (dict, list)):
            node[part] = [] if nxt.isdigit() else {}
        node = node[part]
    last = parts[-1]
    if isinstance(node, list):
        node[int(last)] = value
    else:
        node[last] = value


def load(path, overrides=()) -> Loaded:
    """Read, override and validate a scenario file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read scenario: {exc.strerror or exc}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML: {exc}") from None
    pairs = []
    for item in overrides:
        key, sep, raw = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ScenarioError(f"--set {item!r}: expected KEY=VALUE, e.g. --set run.trials=3000")
        value = parse_value(raw.strip())
        try:
            apply_override(data, key, value)
        except (IndexError, ValueError, TypeError):
            raise ScenarioError(f"--set {key}: no such list item in {path}") from None
        pairs.append((key, value))
    source = str(path) + (" (with --set " + ", ".join(k for k, _ in pairs) + ")" if pairs else "")
    try:
        config = Scenario.model_validate(data)
    except ValidationError as exc:
        raise ScenarioError(format_validation(exc, source)) from None
    return Loaded(config, path, text, pairs, overrides)
