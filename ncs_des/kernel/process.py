"""The agent process: trials of decisions, each action an event.

``trials`` is a SimPy process (a generator): per trial it applies the
scenario changes due, starts the world, and then repeats *decide -> perform
(yield the world's event) -> learn* until the goal or the step limit.  The
exploit phase (the last ``exploit_trials``) switches the GA off and selection
to deterministic.  Everything the history stores per trial is gathered here
and handed to the ``ncs_trial_end`` observers.
"""

from __future__ import annotations

import numpy as np

from ..plugins.manager import observer_caller
from .events import STEP_LIMIT


def trial_record(learner, trial, steps, reward, exploit, match_sum, action_sum, covers, ga, start, now):
    pop = learner.pop
    fitness, mu, psi, omega = (pop.traits.sum(axis=1) / pop.size).tolist()
    hidden_counts = np.bincount(pop.hidden, minlength=pop.hidden_max + 1)
    return {
        "trial": trial,
        "steps": steps,
        "reward": reward,
        "exploit": int(exploit),
        "mean_mu": mu,
        "mean_match_size": match_sum / steps if steps else 0.0,
        "mean_action_size": action_sum / steps if steps else 0.0,
        "covers": covers,
        "ga_events": ga,
        "mean_fitness": fitness,
        "mean_hidden": float(hidden_counts @ pop.hidden_levels) / pop.size,
        "hidden_counts": hidden_counts,
        "mean_psi": psi,
        "mean_omega": omega,
        "start_time": start,
        "duration": now - start,
    }


def apply_due_changes(pending: list, trial: int, world, learner, hooks) -> None:
    """Apply (and announce) the scenario changes due before ``trial``;
    ``pending`` is sorted by ``at_trial`` and consumed from the front."""
    while pending and pending[0].at_trial == trial:
        change = pending.pop(0)
        world.apply_change(change)
        hooks.ncs_change(learner=learner, world=world, change=change, trial=trial)


def start_trial(pending: list, trial: int, exploit_from: int, world, learner, hooks):
    """Apply the changes due, switch the GA off in the exploit phase, start the
    world: ``(explore, (covers, ga_events) so far, first input)``."""
    apply_due_changes(pending, trial, world, learner, hooks)
    explore = trial < exploit_from
    learner.ga_enabled = explore
    return explore, (learner.covers, learner.ga_events), world.reset()


def trials(env, world, learner, run, changes, hooks):
    """Run trials ``0 .. run.trials - 1``.

    ``changes``: scenario changes sorted by ``at_trial``; ``hooks``: the run's
    ``pm.hook`` (observers)."""
    pending = list(changes)
    exploit_from = run.trials - run.exploit_trials
    max_steps = run.max_steps_per_trial
    on_trial_end = observer_caller(hooks, "ncs_trial_end")
    for trial in range(run.trials):
        explore, (covers0, ga0), x = start_trial(pending, trial, exploit_from, world, learner, hooks)
        start = env.now
        steps = 0
        reward = 0.0
        match_sum = action_sum = 0
        ctx = None
        while True:
            ctx = learner.decide(x, explore, trial, env.now - start)
            outcome = yield world.perform(env, ctx.action)
            steps += 1
            if not outcome.done and steps >= max_steps:
                outcome.cause = STEP_LIMIT
            learner.learn(ctx, outcome)
            match_sum += len(ctx.match)
            action_sum += len(ctx.action_set)
            reward += outcome.reward
            if outcome.done or steps >= max_steps:
                break
            x = world.observe()
        learner.end_trial(ctx)
        if on_trial_end is not None:
            record = trial_record(
                learner,
                trial,
                steps,
                reward,
                not explore,
                match_sum,
                action_sum,
                learner.covers - covers0,
                learner.ga_events - ga0,
                start,
                env.now,
            )
            on_trial_end(learner=learner, record=record)
