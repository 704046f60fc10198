"""``check_world``: does a world keep the contract of :mod:`ncs_des.kernel.world`?

Library code any world author can run (like Gymnasium's ``check_env``)::

    from ncs_des.worlds import check_world
    check_world(MyWorld.from_config(cfg, ".", rng), twin=MyWorld.from_config(cfg, ".", rng_again))

It checks the declared surface (kind, Config, change models, tick, sizes),
then drives random actions through the world's own ``reset`` / ``observe`` /
``perform`` (or, for a world whose actions last, ``act`` and ``reflex``) on a
private SimPy clock, checking every input
and every :class:`~ncs_des.kernel.outcomes.Outcome`.  Given a ``twin`` built
the same way (same config, same seed), it also checks that the same actions
give the same inputs and outcomes, bit for bit.  The first breach raises
:class:`WorldCheckError` with a message naming the method and what was
expected.

The checks of each input and each outcome are the very functions a run
applies to every answer (:mod:`ncs_des.kernel.guard`): what ``check_world``
refuses, a run refuses, and the reverse.  :func:`check_third_party` is the
short seeded check ``ncs-des validate`` (and so every run) gives a world
kind that is not a built-in.
"""

from __future__ import annotations

import math
import time
import typing

import numpy as np
import simpy
from pydantic import BaseModel

from ..entrypoints import OWN_DIST
from ..errors import ScenarioError
from ..kernel.changes import ChangeBase
from ..kernel.guard import (
    MOVE_CAUSES,
    contact_problem,
    extras_problem,
    observation_problem,
    outcome_problem,
    reflex_problem,
)
from ..kernel.outcomes import Cause, Outcome
from ..kernel.world import TimedWorld, World, WorldConfig
from .registry import world_class, world_kinds

__all__ = ["MOVE_CAUSES", "WorldCheckError", "check_third_party", "check_world"]


class WorldCheckError(AssertionError):
    """A world does not keep the contract; the message says where and how."""


def _require(ok: bool | np.bool_, message: str) -> None:
    if not ok:
        raise WorldCheckError(f"check_world: {message}")


def _literal_kind(model) -> tuple:
    """The values a model's ``kind`` field admits (``()`` if it is not a Literal)."""
    field = model.model_fields.get("kind")
    if field is None or typing.get_origin(field.annotation) is not typing.Literal:
        return ()
    return typing.get_args(field.annotation)


def _check_surface(world) -> str:
    _require(isinstance(world, World), f"{world!r} is not an ncs_des.worlds.World (subclass World or TimedWorld)")
    name = type(world).__name__
    kind = getattr(world, "kind", None)
    _require(isinstance(kind, str) and kind != "", f"{name}.kind must be a non-empty string, got {kind!r}")
    config = getattr(world, "Config", None)
    _require(
        isinstance(config, type) and issubclass(config, WorldConfig),
        f"{name}.Config must be a subclass of ncs_des.worlds.WorldConfig, got {config!r}",
    )
    _require(_literal_kind(config) == (kind,), f"{name}.Config.kind must be Literal[{kind!r}]")
    changes = getattr(world, "changes", None)
    _require(isinstance(changes, tuple), f"{name}.changes must be a tuple of change models, got {changes!r}")
    seen = set()
    for model in typing.cast(tuple, changes):  # (a tuple: required above)
        _require(
            isinstance(model, type) and issubclass(model, ChangeBase),
            f"{name}.changes: {model!r} is not a subclass of ncs_des.worlds.ChangeBase",
        )
        kinds = _literal_kind(model)
        _require(len(kinds) == 1, f"{name}.changes: {model.__name__}.kind must be a Literal of one change kind")
        _require(kinds[0] not in seen, f"{name}.changes: change kind {kinds[0]!r} is declared twice")
        seen.add(kinds[0])
    tick = getattr(world, "tick_seconds", None)
    _require(
        isinstance(tick, (int, float)) and math.isfinite(tick) and tick > 0,
        f"{name}.tick_seconds must be a positive number of seconds, got {tick!r}",
    )
    for attr, low in (("n_inputs", 1), ("n_actions", 1), ("default_cache", 0)):
        value = getattr(world, attr, None)
        _require(
            isinstance(value, (int, np.integer)) and not isinstance(value, bool) and value >= low,
            f"{name}.{attr} must be an integer >= {low}, got {value!r}",
        )
    if isinstance(world, TimedWorld):
        for attr in ("sample_ticks", "max_action_ticks", "max_trial_ticks", "step_ticks"):
            value = getattr(world, attr, None)
            _require(
                isinstance(value, (int, np.integer)) and not isinstance(value, bool) and value >= 1,
                f"{name}.{attr} must be a whole number of ticks >= 1, got {value!r}",
            )
    return name


def _check_input(name: str, method: str, x, n_inputs: int) -> np.ndarray:
    problem = observation_problem(x, n_inputs)
    _require(problem is None, f"{name}.{method}() returned a bad observation: {problem}")
    return x


def _check_outcome(name: str, method: str, event, env, start, allowed):
    _require(isinstance(event, simpy.Event), f"{name}.{method}() must return a SimPy event, got {type(event).__name__}")
    env.run(until=event)
    out = event.value
    problem = outcome_problem(out, allowed, env.now - start)
    _require(problem is None, f"{name}.{method}() answered a bad outcome: {problem}")
    return out


def _act_stretch(name: str, world, env, action: int, controls: dict) -> Outcome:
    """One stretch of a sample period through ``act`` (and ``reflex`` after a
    contact), as the kernel waits on it; the stretch's outcome (the reflex's
    ticks in the action added to a contact's duration)."""
    step = world.step_ticks
    ticks = max(step, world.sample_ticks - world.sample_ticks % step)
    start = env.now
    event = world.act(env, action, ticks, **controls)
    _require(event is None or isinstance(event, simpy.Event),
             f"{name}.act() must return a SimPy event or None, got {type(event).__name__}")
    timer = env.timeout(ticks)
    env.run(until=timer if event is None else env.any_of((event, timer)))
    if event is None or not event.processed:
        return Outcome(0.0, False, ticks, Cause.SENSOR_SAMPLE)
    out = event.value
    problem = contact_problem(out, env.now - start)
    _require(problem is None, f"{name}.act() answered a bad event: {problem}")
    reflex = world.reflex(env, out)
    _require(isinstance(reflex, simpy.Event), f"{name}.reflex() must return a SimPy event, got {type(reflex).__name__}")
    start = env.now
    env.run(until=reflex)
    problem = reflex_problem(reflex.value, env.now - start)
    _require(problem is None, f"{name}.reflex() answered a bad event: {problem}")
    return out._replace(duration=out.duration + reflex.value)


def _rollout(world, steps: int, seed: int, deadline: float = math.inf) -> list:
    """Drive random actions; check each answer; return what happened: the
    first input, then per step (action, outcome, next input).  Stops early at
    ``deadline`` (a ``time.monotonic()`` value)."""
    name = type(world).__name__
    rng = np.random.default_rng(seed)
    env = simpy.Environment()
    timed = isinstance(world, TimedWorld)
    x = _check_input(name, "reset", world.reset(), world.n_inputs)
    trace: list = [x.tobytes()]  # the first input, then (action, outcome, input) per step
    again = _check_input(name, "observe", world.observe(), world.n_inputs)
    _require(np.array_equal(x, again), f"{name}.observe() right after reset() differs from what reset() returned")
    for _ in range(steps):
        if time.monotonic() > deadline:
            break
        previous, kept = x, x.copy()
        action = int(rng.integers(world.n_actions))
        start = env.now
        if timed:
            n = world.controls
            _require(isinstance(n, int) and n >= 0, f"{name}.controls must be a whole number >= 0, got {n!r}")
            controls = {"controls": tuple(rng.uniform(0.0, 1.0, n).tolist())} if n else {}  # as the kernel passes them
            out = _act_stretch(name, world, env, action, controls)
        else:
            out = _check_outcome(name, "perform", world.perform(env, action), env, start, MOVE_CAUSES)
        if out.terminated:
            problem = extras_problem(world.trial_extras())
            _require(problem is None, f"{name}.trial_extras() returned a bad value: {problem}")
            x = _check_input(name, "reset", world.reset(), world.n_inputs)
        else:
            x = _check_input(name, "observe", world.observe(), world.n_inputs)
        _require(
            np.array_equal(previous, kept),
            f"{name}: an input array changed after it was returned (return a fresh or a read-only array)",
        )
        trace.append((action, tuple(out), x.tobytes()))
    return trace


def check_world(world, twin=None, steps: int = 200, seed: int = 0, seconds: float | None = None) -> None:
    """Raise :class:`WorldCheckError` unless ``world`` keeps the world contract.

    ``twin``: a second instance built exactly like ``world`` (same config,
    same seed); the same random actions must then give the same inputs and
    outcomes.  ``steps``: actions (or stretches of actions) to drive;
    ``seconds``: stop driving each instance after this much wall time
    (None: no limit), the twin then compared over the steps both made.
    """
    name = _check_surface(world)
    optimum = world.optimum()
    _require(
        isinstance(optimum, dict)
        and all(isinstance(k, str) and isinstance(v, (int, float)) for k, v in optimum.items()),
        f"{name}.optimum() must return a dict of names to numbers, got {optimum!r}",
    )
    _require(isinstance(world.Config, type) and issubclass(world.Config, BaseModel),
             f"{name}.Config is not a pydantic model")
    trace = _rollout(world, steps, seed, math.inf if seconds is None else time.monotonic() + seconds)
    if twin is not None:
        _check_surface(twin)
        other = _rollout(twin, len(trace) - 1, seed)
        _require(trace[0] == other[0], f"{name}: not deterministic: the twin's first input differs")
        for k, (a, b) in enumerate(zip(trace[1:], other[1:], strict=False)):
            _require(a[:2] == b[:2],
                     f"{name}: not deterministic: the twin's outcome differs at step {k} ({a[1]} vs {b[1]})")
            _require(a[2] == b[2], f"{name}: not deterministic: the twin's input differs after step {k}")


#: the automatic check of a third-party world kind at ``validate``: actions driven, and the wall time allowed per
#: instance
THIRD_PARTY_STEPS = 100
THIRD_PARTY_SECONDS = 0.4


def check_third_party(cfg, base_dir) -> None:
    """The short seeded :func:`check_world` (world and twin from the world
    stream ``default_rng(0)``, :data:`THIRD_PARTY_STEPS` actions, at most
    :data:`THIRD_PARTY_SECONDS` of wall time each) of a world kind that a
    package provides; nothing for a built-in kind.  A breach, or an exception
    from the world's code, is a :class:`~ncs_des.errors.ScenarioError`
    naming the kind, its class and its package."""
    cls = world_class(cfg.kind)
    dists = {k.dist for k in world_kinds(kind=cfg.kind).get(cfg.kind, ()) if k.cls is cls}
    if OWN_DIST in dists:
        return
    who = f"world kind {cfg.kind!r} ({cls.__module__}.{cls.__qualname__}, package {', '.join(sorted(dists)) or '?'})"
    try:
        world = cls.from_config(cfg, base_dir, np.random.default_rng(0))
        twin = cls.from_config(cfg, base_dir, np.random.default_rng(0))
        check_world(world, twin, steps=THIRD_PARTY_STEPS, seed=0, seconds=THIRD_PARTY_SECONDS)
    except WorldCheckError as exc:
        raise ScenarioError(f"world: {who} fails its check: {str(exc).removeprefix('check_world: ')}") from None
    except ScenarioError:
        raise
    except Exception as exc:  # noqa: BLE001 - a package's code: its failure is one line naming it
        text = " ".join(str(exc).split())[:200]
        raise ScenarioError(f"world: {who} fails its check: {type(exc).__name__}: {text}") from None
