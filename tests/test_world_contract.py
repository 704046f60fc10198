"""The world interface: every built-in world passes ``check_world``; broken ones
fail it with a message naming the method and what was expected."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ncs_des.config.loading import load
from ncs_des.kernel.outcomes import Cause, Outcome
from ncs_des.worlds import TimedWorld, World, WorldCheckError, check_world, make_world, world_kinds
from ncs_des.worlds.arena import ArenaConfig, EventWorld, PhototaxisWorld, SteppedWorld
from ncs_des.worlds.grid import GridConfig, GridWorld
from ncs_des.worlds.gymenv import GymWorld
from ncs_des.worlds.robot import RobotWorld

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def twins(cfg, seed=0):
    return (
        make_world(cfg, SCENARIOS, np.random.default_rng(seed)),
        make_world(cfg, SCENARIOS, np.random.default_rng(seed)),
    )


# (a robot scenario's world needs its robot: tests/test_robot_world.py drives it against a fake one)
@pytest.mark.parametrize("name", sorted(p.name for p in SCENARIOS.glob("*.toml") if "robot" not in p.stem))
def test_every_shipped_world_passes(name):
    cfg = load(SCENARIOS / name).config.world
    world, twin = twins(cfg)
    check_world(world, twin=twin, steps=120)


def test_the_builtin_kinds_are_registered():
    kinds = world_kinds(installed=False)
    assert {k: [w.cls for w in v] for k, v in kinds.items()} == {"grid": [GridWorld], "arena": [PhototaxisWorld],
                                                                 "gymnasium": [GymWorld],
                                                                 "robot": [RobotWorld]}  # fmt: skip
    assert issubclass(PhototaxisWorld, TimedWorld) and not issubclass(GridWorld, TimedWorld)


def woods1(seed=0):
    return make_world(GridConfig(kind="grid", map="woods1"), ".", np.random.default_rng(seed))


class Shortsighted(GridWorld):
    def observe(self):
        return super().observe()[:-2]


class Clockless(GridWorld):
    def perform(self, env, action):
        return env.timeout(0, Outcome(0.0, False, 0, Cause.ACTION_END))


class Rewriting(GridWorld):
    """Hands out one buffer and overwrites it: a learner's cached input would change under it."""

    def __init__(self, *a, **kw):
        super().__init__(*a, **kw)
        self.buffer = np.zeros(self.n_inputs)

    def observe(self):
        self.buffer[:] = super().observe()
        return self.buffer

    def reset(self):
        super().reset()
        return self.observe()


class DoneWithoutGoal(GridWorld):
    def perform(self, env, action):
        return env.timeout(1, Outcome(1.0, True, 1, Cause.ACTION_END))


class Sampling(GridWorld):
    def perform(self, env, action):
        return env.timeout(1, Outcome(0.0, False, 1, Cause.SENSOR_SAMPLE))


class Unseeded(GridWorld):
    """Starts trials from its own, unseeded randomness."""

    def reset(self):
        self.rng = np.random.default_rng()
        return super().reset()


class NoKind(World):
    kind = ""


def grid(cls, seed=0):
    return cls.from_config(GridConfig(kind="grid", map="woods1"), ".", np.random.default_rng(seed))


@pytest.mark.parametrize(
    "world, twin, message",
    [
        (grid(Shortsighted), None,
         r"Shortsighted\.observe\(\) returned a bad observation: "
         r"expected shape \(16,\) \(n_inputs\), got shape \(14,\)"),
        (grid(Clockless), None,
         r"Clockless\.perform\(\) answered a bad outcome: "
         r"expected Outcome\.duration a whole number of ticks >= 1, got 0"),
        (grid(Rewriting), None, r"Rewriting: an input array changed after it was returned"),
        (grid(DoneWithoutGoal), None,
         r"DoneWithoutGoal\.perform\(\) answered a bad outcome: "
         r"expected terminated True exactly when the cause is goal"),
        (grid(Sampling), None, r"Sampling\.perform\(\) answered a bad outcome: expected Outcome\.cause one of"),
        (grid(Unseeded), grid(Unseeded), r"Unseeded: not deterministic: the twin.s"),
        (NoKind(), None, r"NoKind\.kind must be a non-empty string, got ''"),
        (object(), None, r"is not an ncs_des\.worlds\.World"),
    ],
)  # fmt: skip
def test_a_broken_world_fails_with_a_clear_message(world, twin, message):
    with pytest.raises(WorldCheckError, match=message):
        check_world(world, twin=twin)


@pytest.mark.parametrize("base, physics", [(EventWorld, "events"), (SteppedWorld, "stepped")])
def test_a_timed_world_with_a_bad_clock_fails(base, physics):
    class Slack(base):
        def __init__(self, cfg):
            super().__init__(cfg)
            self.sample_ticks = 0

    with pytest.raises(WorldCheckError, match=r"Slack\.sample_ticks must be a whole number of ticks >= 1, got 0"):
        check_world(Slack(ArenaConfig(kind="arena", physics=physics)))


@pytest.mark.parametrize("name", ["phototaxis.toml", "phototaxis-obstacle.toml", "phototaxis-continuous.toml"])
def test_the_stepped_arena_passes_too(name):
    """The shipped arena scenarios run the event arena (the default); the stepped reference passes as well."""
    cfg = load(SCENARIOS / name, ["world.physics=stepped"]).config.world
    world, twin = twins(cfg)
    assert isinstance(world, SteppedWorld)
    check_world(world, twin=twin, steps=120)


def test_an_arena_world_is_built_in_its_physics():
    assert type(PhototaxisWorld(ArenaConfig(kind="arena"))) is EventWorld
    assert type(PhototaxisWorld(ArenaConfig(kind="arena", physics="stepped"))) is SteppedWorld
    assert (EventWorld.tick_seconds, SteppedWorld.tick_seconds) == (1e-6, 1e-3)


def test_a_wrong_config_kind_fails():
    class Renamed(GridWorld):
        kind = "maze"

    with pytest.raises(WorldCheckError, match=r"Renamed\.Config\.kind must be Literal\['maze'\]"):
        check_world(grid(Renamed))
