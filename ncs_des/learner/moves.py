"""A learner's trial moves in one compiled call (:mod:`ncs_des.compiled.moves`).

Where a world gives its moves as a table (:meth:`~ncs_des.kernel.world.World.move_table`,
the grid) and the learner's stages are built in -- those of the fused step, or
the accuracy-based NCS's four (:mod:`.fused`) -- with the MLP representation
and ``extra_node`` matching, a match cache and no per-step observer,
:class:`CompiledMoves` is the learner's
:class:`~ncs_des.kernel.agent.Mover`: the kernel hands it the trial, and it
runs moves in compiled code until the trial ends or a decision it leaves to
the ordinary path (an input not yet cached, covering), then brings the
learner's counters, the trial's counts, the birth log and the match cache
up to date, as the decisions taken one by one would have left them.
"""

from __future__ import annotations

import numpy as np

from ..compiled import moves as compiled_moves
from ..compiled.moves import BIAS, ENDED, N_OUT, WH_START, WIDTH, WO_START, XCS, ZCS, H
from ..kernel.agent import Moved
from ..kernel.outcomes import Cause, StepContext
from ..plugins.builtin.matching import ExtraNodeMatch
from ..plugins.builtin.mlp import MLP
from .fused import AccuracySettings, accuracy_settings, serving

#: GA events the birth buffer holds before a call returns to empty it
EVENTS_PER_CALL = 4096
#: the rows a call can leave for recomputation: one step's, two GA events (the accuracy-based NCS's) of two
PENDING_ROOM = 4
#: moves a call may take (in effect, no limit but the trial's end and the buffer's)
LIMIT = 1 << 62
ACTION_END, GOAL, STEP_LIMIT = Cause.ACTION_END, Cause.GOAL, Cause.STEP_LIMIT


class CompiledMoves:
    """The :class:`~ncs_des.kernel.agent.Mover` of ``learner`` (see :func:`compiled_mover`)."""

    def __init__(self, learner, mlp: MLP, match: ExtraNodeMatch, accuracy: AccuracySettings | None = None):
        self.learner = learner
        pop = learner.pop
        specs, slices = pop.layout.specs, pop.layout.slices
        n_hidden, width = specs["w_hidden"].shape
        net = np.empty(6, dtype=np.int64)
        net[WH_START], net[WO_START] = slices["w_hidden"].start, slices["w_out"].start
        net[H], net[WIDTH] = n_hidden, width
        net[N_OUT], net[BIAS] = specs["w_out"].shape[0], int(mlp.params.bias)
        self.net = net
        self.threshold = float(match.params.threshold)
        self.counts = np.zeros(13, dtype=np.int64)
        self.reward = np.zeros(1)
        self.pending = np.empty(PENDING_ROOM, dtype=np.int64)
        n, t = EVENTS_PER_CALL, len(pop.index)
        self.log = (np.empty((n, 2), dtype=np.int64), np.empty((n, 2, 2), dtype=np.int64), np.empty((n, t, 2)),
                    np.empty((n, 2), dtype=np.int64), np.empty((n, 2), dtype=np.int64), np.empty((n, 2)),
                    np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64))
        self._slots: tuple = (None, -1, None)  # (table inputs, cache generation, their slots)
        layout, fused = pop.layout, learner.fused
        self.accuracy = accuracy
        #: the reward [A]-1 was paid (the accuracy-based NCS's; its plugin's ``last_reward`` between calls)
        self.last_reward = np.zeros(1)
        if accuracy is None:  # the ZCS of the fused step
            credit, zcs, ga, born, xcs, at = ZCS, fused.zcs, fused.ga, fused.born, np.zeros(0), np.zeros(0, np.int64)
        else:
            credit, zcs, ga, born, xcs, at = XCS, np.zeros(3), np.zeros(5), accuracy.born, accuracy.xcs, accuracy.at
        #: the kernel's arguments that stay the same arrays and values for the learner's life
        self.static = (net, self.threshold, pop.traits, pop.genome, pop.hidden, pop.parents, pop.birth, pop.ids,
                       zcs, ga, float(learner.params.phi), learner.n_actions, layout.connected,
                       layout.hidden_max, layout.low, layout.high, layout.node, layout.init_low, layout.init_high,
                       learner.stream, born, self.log, credit, xcs, at, self.last_reward)

    def _slot_of(self, inputs) -> np.ndarray:
        """The match cache's row of each state's input (-1: not cached), kept until the cache's slots change."""
        cache = self.learner.cache
        held, generation, slots = self._slots
        if held is not inputs or generation != cache.generation:
            slots = cache.slots_of(inputs)
            self._slots = (inputs, cache.generation, slots)
        return slots

    def moves(self, table, state: int, trial) -> Moved:
        """Take ``trial``'s moves from ``state`` (:class:`~ncs_des.kernel.agent.Mover`)."""
        learner, counts, stats = self.learner, self.counts, trial.stats
        cache, pop = learner.cache, learner.pop
        waiting = cache.take_pending()
        if waiting:
            if len(waiting) > len(self.pending):  # (more than a call leaves: covering's, a restored cache's)
                self.pending = np.empty(len(waiting), dtype=np.int64)
            self.pending[:len(waiting)] = waiting
        counts[:] = (state, learner.step_count, pop.next_id, 0, stats.steps, 0, 0, 0, 0, 0, 0, 0, len(waiting))
        self.reward[0] = stats.reward
        if self.accuracy is not None:
            self.last_reward[0] = self.accuracy.reinforcement.last_reward
        cached_table, cached_inputs = cache.rows()
        why, carried, action = compiled_moves.moves(
            counts, self.reward, LIMIT, trial.max_steps or 0, self._slot_of(table.inputs), table.targets,
            table.goal_reward, cached_table, cached_inputs, self.pending, learner.prev_action_set, trial.explore,
            *self.static)
        (state, step_count, next_id, ga_events, steps, match_sum, action_sum, moved, goals, limits, reached, events,
         pending) = counts.tolist()
        taken = steps - stats.steps
        if self.accuracy is not None:
            self.accuracy.reinforcement.last_reward = float(self.last_reward[0])
        learner.trial = trial.number
        learner.prev_action_set = carried
        learner.step_count = step_count
        learner.ga_events += ga_events
        pop.next_id = next_id
        if waiting or events:  # (else no row was recomputed, and none is left pending)
            cache.changed(self.pending[:pending].tolist())
        if events and learner.births.enabled:
            self._log_births(trial.number, events)
        stats.steps = steps
        stats.elapsed += taken
        stats.reward = float(self.reward[0])
        stats.match_sum += match_sum
        stats.action_sum += action_sum
        causes = stats.causes
        causes[ACTION_END] += moved
        causes[GOAL] += goals
        causes[STEP_LIMIT] += limits
        if taken:
            stats.reached = bool(reached)
        if why != ENDED:
            return Moved(taken, state, None)
        ended = StepContext(table.inputs[state], trial.explore, step_count - 1, trial.number, stats.elapsed - 1)
        ended.action = action  # the trial's last decision, as the trial's end reads it
        return Moved(taken, state, ended)

    def _log_births(self, trial: int, n: int) -> None:
        """The ``n`` GA events of the last call into the birth log, in order."""
        births = self.learner.births
        operator = "ga" if self.accuracy is None else "xcs_ga"
        rows, parents, traits, hidden, old_ids, old_fitness, steps, firsts = (a[:n].copy() for a in self.log)
        for e in range(n):
            births.add_rows(rows[e], parents[e], traits[e], hidden[e], operator, trial, int(steps[e]),
                            int(firsts[e]), (old_ids[e], old_fitness[e]))


def compiled_mover(learner) -> CompiledMoves | None:
    """The learner's :class:`CompiledMoves` if it may take compiled moves:
    the fused step's stages or the accuracy-based NCS's
    (:func:`~.fused.accuracy_settings`), the built-in MLP and ``extra_node``
    match stages (each alone, unwrapped), a match cache and no ``ncs_step``
    observer; else None."""
    pm = learner.pm
    mlp, match = serving(pm, "ncs_forward"), serving(pm, "ncs_match")
    if learner.cache.capacity == 0 or learner.has_step_observers:
        return None
    if type(mlp) is not MLP or type(match) is not ExtraNodeMatch:
        return None
    if learner.fused is not None:
        return CompiledMoves(learner, mlp, match)
    accuracy = accuracy_settings(pm, learner.pop.index, learner.pop.layout.size)
    return None if accuracy is None else CompiledMoves(learner, mlp, match, accuracy)
