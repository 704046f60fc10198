"""Any Gymnasium environment as a world: ``[world] kind = "gymnasium"``.

``id`` (and ``kwargs``) name a registered Gymnasium environment, made with
``gymnasium.make``.  One ``step`` is one action of one tick:

* actions: a ``Discrete`` action space (its ``n`` actions, from its ``start``);
* inputs: a ``Discrete`` observation one-hot encoded; ``MultiBinary`` as its
  bits; a ``Box`` flattened and scaled to [0, 1] by its bounds, or by
  ``box_range`` (required where a bound is infinite), then clipped to [0, 1];
* the environment's reward times ``reward_scale`` is the external reward
  (NCS's fitness-proportional roulette wants rewards >= 0);
* ``terminated`` ends the trial as the goal does (``Cause.GOAL``: the only
  terminal cause the kernel has, whatever the reward); ``truncated`` is the
  kernel's ``STEP_LIMIT`` (as ``run.max_steps_per_trial``, which also applies).

The run's world stream seeds the environment at its first reset; later
resets continue the environment's own generator, so a run is reproducible
and its trials differ.  ``optimal_steps``, when the scenario declares it,
is the history's yardstick (``ncs-des summary``).  Gymnasium is imported
only when such a world is made.
"""

from __future__ import annotations

from typing import Any, Literal, cast

import numpy as np
from pydantic import Field, field_validator

from ..errors import ScenarioError
from ..kernel.outcomes import step_outcome
from ..kernel.world import World, WorldConfig
from ..limits import MAX_STEPS_PER_TRIAL
from ..strict import invalid

#: one-line names of the spaces this world takes
SUPPORTED = "observations Discrete, MultiBinary or Box; actions Discrete"
#: the render modes a run may make an environment with (they draw only when asked to)
RENDER_MODES = ("rgb_array", "ansi")


class GymConfig(WorldConfig):
    """A registered Gymnasium environment."""

    kind: Literal["gymnasium"]
    id: str = Field(description="a registered Gymnasium environment id, e.g. FrozenLake-v1 "
                                "(module:id imports module first)")
    kwargs: dict[str, Any] = Field(default_factory=dict, description="keyword arguments of gymnasium.make")
    reward_scale: float = Field(1.0, gt=0, le=1e100,
                                description="the environment's reward times this is the external reward")
    box_range: tuple[float, float] | list[tuple[float, float]] | None = Field(
        None, description="a Box observation's [low, high] (one pair for all, or one per value) in place of its bounds"
    )
    optimal_steps: float | None = Field(None, gt=0, description="the optimum's steps per trial, if known (a yardstick)")
    spaces: dict[str, dict[str, Any]] | None = Field(
        None, description="the environment's observation and action spaces, embedded when the scenario is loaded "
        "(World.embed): a history's readers rebuild the world from them and never import or make the id",
    )  # fmt: skip

    @field_validator("kwargs")
    @classmethod
    def _make_kwargs(cls, kwargs: dict) -> dict:
        """The keys ``gymnasium.make`` itself takes, checked here (the environment's own are
        checked when it is made): a time limit of 1 to ``MAX_STEPS_PER_TRIAL`` steps, and no
        render mode that draws while the run steps (a window: ``"human"``)."""
        steps = kwargs.get("max_episode_steps")
        if steps is not None and (isinstance(steps, bool) or not isinstance(steps, int)
                                  or not 1 <= steps <= MAX_STEPS_PER_TRIAL):
            raise invalid(("max_episode_steps",), f"expected a whole number of steps from 1 to {MAX_STEPS_PER_TRIAL:,} "
                                                  f"(got {steps!r})")  # fmt: skip
        mode = kwargs.get("render_mode")
        if mode is not None and mode not in RENDER_MODES:
            raise invalid(("render_mode",),
                          f"a run draws nothing: expected none, or one of {', '.join(map(repr, RENDER_MODES))} "
                                            f"(got {mode!r})")  # fmt: skip
        return kwargs


def _gymnasium():
    try:
        import gymnasium  # lazy: only a gymnasium world imports Gymnasium
    except ImportError:
        raise ScenarioError('kind: "gymnasium" needs the gymnasium package (pip install gymnasium)') from None
    return gymnasium


def make_env(cfg: GymConfig):
    """``gymnasium.make(cfg.id, **cfg.kwargs)``, its failures as one-line :class:`ScenarioError` s."""
    gym = _gymnasium()
    try:
        return gym.make(cfg.id, **cfg.kwargs)
    except gym.error.DependencyNotInstalled as exc:
        raise ScenarioError(f"id: {cfg.id!r} needs a package that is not installed ({_line(exc)})") from None
    except ModuleNotFoundError as exc:
        raise ScenarioError(f"id: {cfg.id!r}: a module it needs is not installed ({_line(exc)})") from None
    except gym.error.Error as exc:  # NameNotFound, NamespaceNotFound, VersionNotFound, ...
        raise ScenarioError(f"id: {cfg.id!r} is not a registered Gymnasium environment ({_line(exc)})") from None
    except TypeError as exc:
        raise ScenarioError(f"kwargs: {cfg.id!r} does not take them ({_line(exc)})") from None
    except Exception as exc:  # noqa: BLE001 - the environment's own constructor refused its arguments (third-party code)
        raise ScenarioError(f"kwargs: {cfg.id!r} refused them ({type(exc).__name__}: {_line(exc)})") from None


def describe_space(space) -> dict[str, Any]:
    """A Discrete, MultiBinary or Box space as JSON-able values (Box bounds as exact
    ``repr`` text, so that infinite ones survive JSON); :func:`space_from` inverts it."""
    spaces = _gymnasium().spaces
    if isinstance(space, spaces.Discrete):
        return {"type": "Discrete", "n": int(space.n), "start": int(space.start)}
    if isinstance(space, spaces.MultiBinary):
        return {"type": "MultiBinary", "shape": [int(v) for v in space.shape]}
    if isinstance(space, spaces.Box):
        return {"type": "Box", "shape": [int(v) for v in space.shape], "dtype": space.dtype.name,
                "low": [repr(float(v)) for v in space.low.ravel()],
                "high": [repr(float(v)) for v in space.high.ravel()]}  # fmt: skip
    return {"type": type(space).__name__}  # refused by GymWorld as it is made


def space_from(spec: dict, key: str):
    """The space :func:`describe_space` described; a :class:`ScenarioError` on ``spaces.<key>`` if it is not one."""
    spaces = _gymnasium().spaces
    try:
        kind = spec["type"]
        if kind == "Discrete":
            return spaces.Discrete(int(spec["n"]), start=int(spec["start"]))
        if kind == "MultiBinary":
            return spaces.MultiBinary([int(v) for v in spec["shape"]])
        if kind == "Box":
            shape = tuple(int(v) for v in spec["shape"])
            low, high = (np.array([float(v) for v in spec[b]], dtype=np.float64).reshape(shape)
                         for b in ("low", "high"))
            return spaces.Box(low=low, high=high, shape=shape, dtype=np.dtype(spec["dtype"]))
    except (KeyError, TypeError, ValueError) as exc:
        raise ScenarioError(f"spaces.{key}: not a space description ({_line(exc)})") from None
    raise ScenarioError(f"spaces.{key}: a {spec.get('type')!r} space is not supported ({SUPPORTED})")


class EmbeddedSpaces:
    """What a reader makes of a gymnasium world: its spaces from the history, no environment
    (``reset`` and ``step`` are not there: a rebuilt world is not run)."""

    def __init__(self, spaces: dict):
        self.observation_space = space_from(spaces.get("observation", {}), "observation")
        self.action_space = space_from(spaces.get("action", {}), "action")


def _line(exc: BaseException) -> str:
    return " ".join(str(exc).split())[:300]


class Encoder:
    """An observation of ``space`` as a read-only 1-D float input of ``width`` values."""

    def __init__(self, space, box_range=None):
        spaces = _gymnasium().spaces
        self.space = space
        if isinstance(space, spaces.Discrete):
            self.width, self.kind = int(space.n), "discrete"
            self.distinct = self.width
        elif isinstance(space, spaces.MultiBinary):
            self.width, self.kind = int(np.prod(space.shape)), "bits"
            self.distinct = 2 ** min(self.width, 12)
        elif isinstance(space, spaces.Box):
            self.width, self.kind, self.distinct = int(np.prod(space.shape)), "box", 0
            low, high = space.low.astype(np.float64).ravel(), space.high.astype(np.float64).ravel()
            if box_range is not None:
                pairs = np.array([box_range] if isinstance(box_range, tuple) else box_range, dtype=np.float64)
                if len(pairs) not in (1, self.width):
                    raise ScenarioError(f"box_range: {len(pairs)} pairs for a Box of {self.width} "
                                        f"values (give 1 or {self.width})")
                low, high = np.broadcast_to(pairs[:, 0], (self.width,)), np.broadcast_to(pairs[:, 1], (self.width,))
            if not (np.isfinite(low).all() and np.isfinite(high).all()):
                raise ScenarioError(f"box_range: the observation space {space} has an infinite bound; declare "
                                    f"box_range = [low, high] (or one pair per value) to scale it")  # fmt: skip
            if not (high > low).all():
                raise ScenarioError("box_range: every high must exceed its low, got low "
                                    f"{low.tolist()}, high {high.tolist()}")
            self.low, self.span = low, high - low
        else:
            raise ScenarioError(f"id: observation space {space} is not supported ({SUPPORTED})")

    def __call__(self, obs) -> np.ndarray:
        if self.kind == "discrete":
            x = np.zeros(self.width)
            x[int(obs) - int(self.space.start)] = 1.0
        elif self.kind == "bits":
            x = np.asarray(obs, dtype=np.float64).ravel().copy()
        else:
            x = np.clip((np.asarray(obs, dtype=np.float64).ravel() - self.low) / self.span, 0.0, 1.0)
        x.setflags(write=False)
        return x


#: the bit generators an environment's saved generator may name
BIT_GENERATORS = ("PCG64", "PCG64DXSM", "MT19937", "Philox", "SFC64")


def _spaces_of(env) -> dict:
    return {"observation": describe_space(env.observation_space), "action": describe_space(env.action_space)}


def first_reset_seed(rng) -> int:
    """The seed of the environment's first reset, drawn from the run's world stream ``rng``."""
    return int(rng.integers(2**31 - 1))


class GymWorld(World[GymConfig]):
    """World ``gymnasium``.  Public state: ``env`` (the Gymnasium environment) and ``cfg``."""

    kind = "gymnasium"
    Config = GymConfig

    def __init__(self, env, cfg: GymConfig, rng):
        spaces = _gymnasium().spaces
        if not isinstance(env.action_space, spaces.Discrete):
            raise ScenarioError(f"id: {cfg.id!r} has the action space {env.action_space}, not Discrete ({SUPPORTED})")
        self.env = env
        self.cfg = cfg
        self.encode = Encoder(env.observation_space, cfg.box_range)
        self.n_inputs = self.encode.width
        self.n_actions = int(env.action_space.n)
        self._first_action = int(env.action_space.start)
        self.default_cache = self.encode.distinct  # few distinct inputs are worth caching
        self._seed = first_reset_seed(rng) if rng is not None else None
        self._x: Any = None  # the last input (an np.ndarray once reset)

    @classmethod
    def from_config(cls, cfg: GymConfig, base_dir=None, rng=None) -> GymWorld:
        """The environment ``cfg.id`` made, its spaces checked against those embedded."""
        env = make_env(cfg)
        if cfg.spaces is not None and cfg.spaces != _spaces_of(env):
            raise ScenarioError(f"spaces: {cfg.id!r} does not have the spaces the scenario holds "
                                f"({str(_spaces_of(env))[:200]})")
        return cls(env, cfg, rng)

    @classmethod
    def from_embedded(cls, cfg: GymConfig, rng=None) -> GymWorld:
        """A reader's world (rebuilding a history's run): the spaces ``cfg`` embeds, no environment
        (nothing is imported or made; it cannot be run); a :class:`ScenarioError` if it embeds none."""
        return cls(EmbeddedSpaces(cast(dict, cls.embed(cfg, None).spaces)), cfg, rng)  # (embed refuses None)

    @classmethod
    def embed(cls, cfg: GymConfig, base_dir) -> GymConfig:
        """``cfg`` with the environment's spaces (:func:`describe_space`) held in ``spaces``, made
        once to read them; ``base_dir`` None (a reader): never made, so a history without them is refused."""
        if cfg.spaces is not None:
            return cfg
        if base_dir is None:
            raise ScenarioError(
                f"world.spaces: the history does not hold the spaces of gymnasium world {cfg.id!r} (it is older "
                f"than histories that do), and a reader never imports or makes an environment a history names"
            )
        env = make_env(cfg)
        try:
            return cfg.model_copy(update={"spaces": _spaces_of(env)})
        finally:
            env.close()

    def save_state(self) -> dict:
        """``seed``: the first reset's seed, None once it has been used; and
        ``np_random``: the environment's generator's ``bit_generator.state``
        (None while ``seed`` is still to come).  That is all a Gymnasium
        environment carries from one episode to the next: ``reset`` starts an
        episode afresh from its generator."""
        generator = None if self._seed is not None else self.env.unwrapped.np_random.bit_generator.state
        return {"seed": self._seed, "np_random": generator}

    def load_state(self, state: dict) -> None:
        seed, generator = state["seed"], state["np_random"]
        if (seed is None) == (generator is None) or not (seed is None or type(seed) is int and 0 <= seed < 2**31):
            raise ValueError("seed, np_random: expected a seed below 2**31 and no generator, or no "
                             "seed and a generator's state")
        if generator is not None:
            kind = generator.get("bit_generator") if isinstance(generator, dict) else None
            if kind not in BIT_GENERATORS:
                raise ValueError(f"np_random: expected the state of one of numpy's {', '.join(BIT_GENERATORS)}")
            restored = np.random.Generator(getattr(np.random, kind)())
            restored.bit_generator.state = generator
            self.env.unwrapped.np_random = restored
        self._seed = seed

    def reset(self) -> np.ndarray:
        obs, _ = self.env.reset(seed=self._seed)
        self._seed = None  # seeded once: later trials continue the environment's generator
        self._x = self.encode(obs)
        return self._x

    def observe(self) -> np.ndarray:
        return self._x

    def perform(self, env, action: int):
        obs, reward, terminated, truncated, _ = self.env.step(int(action) + self._first_action)
        self._x = self.encode(obs)
        reward = float(reward) * self.cfg.reward_scale
        return env.timeout(1, step_outcome(reward, terminated, truncated))

    def optimum(self) -> dict[str, float]:
        return {} if self.cfg.optimal_steps is None else {"optimal_steps": float(self.cfg.optimal_steps)}
