"""Worlds the learner acts in.  ``make_world`` builds one from a scenario.

A world offers ``reset()`` (start a trial, return the input), ``observe()``,
``perform(env, action)`` (a SimPy event whose value is an
:class:`~ncs_des.kernel.events.Outcome`), ``apply_change(change)``,
``n_inputs``, ``n_actions`` and ``default_cache`` (distinct inputs worth
caching: 0 for continuous inputs).

A world whose actions last (``continuous = True``, the robot arena) offers
``advance(env, action, ticks)`` instead of ``perform``: run the action up to
the next sensor sample, bump or goal, as one event; plus ``sample_ticks``,
``max_action_ticks``, ``max_trial_ticks``, ``tick_seconds`` and
``trial_extras()`` (per-trial values for the record, e.g. the trajectory).
"""

from .grid import GridWorld
from .phototaxis import PhototaxisWorld

KINDS = {"grid": GridWorld, "arena": PhototaxisWorld}


def make_world(cfg, base_dir, rng=None):
    return KINDS[cfg.kind].from_config(cfg, base_dir, rng)


__all__ = ["GridWorld", "PhototaxisWorld", "make_world", "KINDS"]
