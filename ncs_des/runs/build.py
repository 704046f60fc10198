"""One replicate: its seeds, world, plugins and learner; and running it.

Run ``i`` of a scenario with root seed ``s`` draws all its randomness from
``SeedSequence(s).spawn(runs)[i]`` (spawned again into a learner stream and a
world stream), so a run's history depends only on the scenario and ``i`` --
not on how many jobs ran it, or in which order.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from ..kernel.simulation import Observers, Start, simulate
from ..learner.learner import Learner
from ..plugins.calling import Hooks
from ..plugins.context import RunContext
from ..plugins.manager import build_manager
from ..plugins.registry import select
from ..worlds.registry import make_world
from .initial import start_from_file


def run_seed(seed: int, index: int) -> np.random.SeedSequence:
    """The seed sequence of replicate ``index`` (``SeedSequence(seed).spawn(n)[index]``)."""
    return np.random.SeedSequence(seed, spawn_key=(index,))


def run_streams(seed: int, index: int) -> tuple[np.random.SeedSequence, np.random.SeedSequence]:
    """``(learner, world)``: the two seed sequences replicate ``index`` draws from."""
    learner_seq, world_seq = run_seed(seed, index).spawn(2)
    return learner_seq, world_seq


class Replicate(NamedTuple):
    """One replicate, built (:func:`build_run`): its world, plugin manager and learner."""

    world: Any
    pm: Any
    learner: Learner


def build_run(loaded, index: int, observers=(), births: bool = False, world=None) -> Replicate:
    """``(world, pm, learner)`` of replicate ``index``, seeded; ``observers``:
    extra observer instances (the recorder, a progress bar); ``births``: the
    learner keeps a birth log (for a history writer to drain); ``world``: one
    already made, in place of the scenario's (a reader's, rebuilt from a history).
    With ``[learner] init_from`` the learner starts from that file's rules
    (:mod:`.initial`), its random stream where it would be without."""
    cfg = loaded.config
    learner_seq, world_seq = run_streams(cfg.run.seed, index)
    if world is None:
        world = make_world(cfg.world, loaded.base_dir, np.random.default_rng(world_seq))
    pm = build_manager(select(cfg), observers)
    cache = cfg.learner.match_cache if cfg.learner.match_cache is not None else world.default_cache
    rng = np.random.default_rng(learner_seq)
    learner = Learner(cfg.learner, world.n_inputs, world.n_actions, pm, rng, cache, births=births)
    start_from_file(loaded, learner)  # [learner] init_from: its rules in place of the seeded ones
    return Replicate(world, pm, learner)


def run_replicate(loaded, index: int, replicate: Replicate, start: Start = Start(), stop=None, env=None,
                  log_actions: bool = False, started=None, context: RunContext | None = None):
    """Run replicate ``index`` of ``loaded``, built (:func:`build_run`), from
    ``start`` to the end of its plan or until ``stop()`` says so after a trial
    (:func:`~ncs_des.kernel.simulation.simulate`); return the SimPy
    environment.  The one driver of a replicate: the plugins' ``ncs_run_start``
    first, then ``started()`` (a resumed run restores its plugins' state
    there), the trial loop with the observers' ``ncs_trial_end`` and
    ``ncs_change``, and ``ncs_run_end`` however the loop ends.  ``env``: an
    environment to run in (its clock at ``start.now``); ``log_actions``: the
    records carry their action logs; ``context``: what the plugins' ``ncs_run_start``
    is told of the run (by default only its replicate, :class:`~ncs_des.plugins.context.RunContext`)."""
    world, pm, learner = replicate
    hooks = Hooks(pm)
    context = context if context is not None else RunContext(index)
    hooks.notify("ncs_run_start", learner=learner, world=world, run_index=index, context=context)
    if started is not None:
        started()
    try:
        watch = Observers(trial_end=hooks.observer("ncs_trial_end"), change=hooks.observer("ncs_change"))
        return simulate(world, learner, loaded.config.run, loaded.config.changes, watch, start, stop, env, log_actions)
    finally:
        hooks.notify("ncs_run_end", learner=learner, world=world, run_index=index)


def execute(loaded, index: int, observers=()):
    """Run replicate ``index`` to the end; ``(world, learner, env)``."""
    replicate = build_run(loaded, index, observers)
    env = run_replicate(loaded, index, replicate)
    return replicate.world, replicate.learner, env
