"""The learner: a rule-base plus the stage hooks that act on it.

The learner holds no algorithm of its own.  Every decision goes through the
stages chosen in the scenario (``[learner.plugins]``), each called once per step
on whole arrays.  What it does own is the bookkeeping every stage relies on:
the population, the per-input match cache, the previous action set [A]-1 (set
from what the reinforcement stage returns, cleaned of overwritten rules,
cleared between trials), the step counter and the event counters the history
records.

The stages are ``self.stages`` (:class:`~ncs_des.plugins.calling.Stages`),
each called one way, typed by its hookspec.  What a third-party stage returns
is checked before anything uses it by its checked call, chosen when the
stages are built (:mod:`ncs_des.plugins.checked`); the built-ins' are called
as they are.  The learner checks each new input's finiteness as the match
cache first sees it: a breach is :class:`~ncs_des.errors.ContractBroken`
(naming the plugin, its package and its hook, for a stage's).
"""

from __future__ import annotations

import numpy as np

from ..compiled import step as compiled_step
from ..compiled.step import needs_cover
from ..compiled.stream import stream_of
from ..compiled.summary import rule_summary
from ..errors import ContractBroken, NcsError
from ..kernel import guard
from ..kernel.outcomes import StepContext
from ..plugins.calling import Hooks, Stages
from ..rulebase import RESERVED, TRAIT_INDEX, Population, RuleBatch
from .births import OPERATOR_BYTES, BirthLog
from .fused import fused_continuation, fused_settings
from .matchcache import MatchCache
from .moves import CompiledMoves, compiled_mover

EMPTY = np.empty(0, dtype=np.int64)
ndarray = np.ndarray


def declared_traits(pm, params) -> dict[str, float]:
    """The per-rule traits the run's plugins declare (``ncs_rule_traits``):
    name -> a fresh rule's value; an :class:`~ncs_des.errors.NcsError` naming
    the plugin for a name that is taken, not an identifier, or a value that is
    not a finite number.  ``pm``: the run's plugin manager (or its :class:`Hooks`)."""
    hooks = pm if isinstance(pm, Hooks) else Hooks(pm)
    found: dict[str, tuple[float, str]] = {}
    for call in hooks.each("ncs_rule_traits"):  # in registration order
        declared = call(params=params)
        who = f"plugin {call.name!r}: ncs_rule_traits"
        if not isinstance(declared, dict):
            raise NcsError(f"{who} returned {type(declared).__name__}, expected a dict of trait name -> initial value")
        for name, value in declared.items():
            if not isinstance(name, str) or not name.isidentifier() or name in RESERVED:
                raise NcsError(f"{who}: {name!r} cannot name a trait (an identifier other than {', '.join(RESERVED)})")
            if name in found:
                raise NcsError(f"{who}: trait {name!r} is already declared by plugin "
                               f"{found[name][1]!r} (one owner per trait)")
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
                raise NcsError(f"{who}: trait {name!r} starts at {value!r}, expected a finite number")
            found[name] = (float(value), call.name)
    return {name: value for name, (value, _) in found.items()}


class Learner:
    """A rule-base of ``params.population`` rules for ``n_inputs`` -> ``n_actions``.

    ``params``: the scenario's ``[learner]`` table; ``pm``: the run's plugin
    manager; ``cache_capacity``: distinct inputs to cache (0 for continuous
    inputs); ``births``: keep the birth log ``births`` (:mod:`.births`; the
    history writer drains it).  Plugins see it as a
    :class:`~ncs_des.plugins.view.LearnerView`: they read ``pop``, ``rng``,
    ``params``, ``n_actions`` and ``prev_action_set`` (only the learner
    writes them) and call stages through ``stages``.
    """

    def __init__(self, params, n_inputs: int, n_actions: int, pm, rng, cache_capacity: int = 0, births: bool = False):
        self.params = params
        self.n_inputs = n_inputs
        self.n_actions = n_actions
        self.rng = rng
        self.pm = pm
        self.hooks = hooks = Hooks(pm)
        self.stages = stages = Stages(hooks)
        self._observe_step = hooks.observer("ncs_step")

        self.n_outputs = stages.n_outputs(params=params, n_actions=n_actions)
        specs = stages.gene_specs(params=params, n_inputs=n_inputs, n_outputs=self.n_outputs)
        self.pop = Population(params.population, specs, params.hidden_max, declared_traits(hooks, params))
        self.cache = MatchCache(self._advocacy_of_new, params.population, n_inputs, cache_capacity)
        self.prev_action_set = EMPTY
        self._gone = np.zeros(params.population, dtype=bool)  # scratch membership mask
        self.step_count = 0
        self.covers = 0
        self.ga_events = 0
        self.trial = 0  # the trial of the last decision: the birth log's trial
        self.births = BirthLog(births)
        #: the run's random stream as compiled stages draw from it (:mod:`ncs_des.compiled.stream`)
        self.stream = stream_of(rng)
        #: the fused step's settings when every stage it covers is built in (:mod:`.fused`), else None
        self.fused = fused_settings(pm, params, len(self.pop.index), self.pop.layout.size)
        self._mover = compiled_mover(self)
        #: T-NCS's continuation as one compiled call where its stages are built in (:mod:`.fused`), else None
        self.compiled_continuation = fused_continuation(self)
        self.seed_population()

    @property
    def has_step_observers(self) -> bool:
        """Whether a plugin observes each step (``ncs_step``)."""
        return self._observe_step is not None

    def mover(self) -> CompiledMoves | None:
        """The learner's compiled moves in a world of one-tick moves (:mod:`.moves`), or None where
        a stage, a step observer or the lack of a match cache asks for each decision in turn."""
        return self._mover

    # ------------------------------------------------------------ the match cache
    def _advocacy_of_new(self, rows, inputs) -> np.ndarray:
        """The match cache's ``compute``: :meth:`advocacy`; ``rows`` None is an
        input the cache has not seen (or has dropped), whose values are checked
        finite first (an input seen before is byte for byte one checked)."""
        if rows is None:
            if not np.isfinite(inputs).all():
                raise ContractBroken(f"the world's observation: {guard.observation_problem(inputs[0], self.n_inputs)}")
            return self.advocacy_of(self.pop.genes, self.pop.hidden, inputs)
        return self.advocacy_of(self.pop.genes_of(rows), self.pop.hidden[rows], inputs)

    # ------------------------------------------------------------ rule-base
    def new_rules(self, n: int) -> RuleBatch:
        """``n`` freshly seeded rules (as at initialisation or covering)."""
        p, rng = self.params, self.rng
        genome = self.pop.layout.random(n, rng)
        traits = np.stack(
            [
                np.full(n, float(p.f0)),
                rng.uniform(p.mu_init[0], p.mu_init[1], n),
                rng.uniform(p.psi_init[0], p.psi_init[1], n),
                rng.uniform(p.omega_init[0], p.omega_init[1], n),
                *(np.full(n, value) for value in self.pop.declared.values()),
            ]
        )
        return RuleBatch(self.pop.layout, genome, traits, np.full(n, p.hidden, dtype=np.int64), index=self.pop.index)

    def seed_population(self) -> None:
        """The initial rule-base: ``population`` random rules with fitness f0."""
        n = self.params.population
        self._write(np.arange(n), self.new_rules(n), "init")
        self.cache.clear()

    def start_from(self, rules: dict) -> None:
        """Start from ``rules`` in place of the seeded rule-base: per-rule
        arrays by snapshot name (``fitness``, ``mu``, ``psi``, ``omega``,
        ``hidden``, ``genes/<name>``, ``traits/<name>`` of every declared
        trait), ``k <= population`` rules of this learner's layout (the caller
        has checked them).  They take rows ``0 .. k-1``; the rows after keep
        the rules :meth:`seed_population` drew (so the random stream is where
        it is without ``init_from``).  Every rule is a founder: fresh ids from
        0, no parents, birth step 0, logged as ``init``.  Call it before the
        first decision."""
        pop = self.pop
        k = len(rules["fitness"])
        genome, traits, hidden = pop.genome.copy(), pop.traits.copy(), pop.hidden.copy()
        for name, cols in pop.layout.slices.items():
            genome[:k, cols] = np.asarray(rules[f"genes/{name}"], dtype=np.float64).reshape(k, -1)
        for name, row in pop.index.items():
            traits[row, :k] = rules[name if name in TRAIT_INDEX else f"traits/{name}"]
        hidden[:k] = rules["hidden"]
        self.births.clear()
        pop.ids[:] = -1
        pop.next_id = 0
        self._write(np.arange(pop.size), RuleBatch(pop.layout, genome, traits, hidden, index=pop.index), "init")
        self.cache.clear()

    def _write(self, rows, batch: RuleBatch, operator: str) -> None:
        """Put ``batch`` at ``rows`` and log the births."""
        pop, log = self.pop, self.births
        if not log.enabled:
            pop.put(rows, batch, self.step_count)
            return
        rows = np.array(rows, dtype=np.int64)  # the log keeps it: a copy the plugin cannot change
        first, replaced = pop.next_id, (pop.ids[rows], pop.fitness[rows])  # fancy indexing: copies
        pop.put(rows, batch, self.step_count)
        log.add(rows, batch, operator, self.trial, self.step_count, first, replaced)

    def replace(self, batch: RuleBatch, operator: str = "unnamed") -> np.ndarray:
        """Each rule of ``batch`` in turn overwrites a rule chosen by the
        deletion stage (so a later victim is drawn with the earlier newcomers
        already in place).  ``operator``: what made them, for the birth log
        (``cover``, ``ga``; a plugin passes its own name, at most
        :data:`~.births.OPERATOR_BYTES` bytes of UTF-8, else a ValueError).  Returns the rows written."""
        if len(operator.encode("utf-8")) > OPERATOR_BYTES:
            raise ValueError(f"learner.replace: operator name {operator[:40]!r} is longer than {OPERATOR_BYTES} bytes "
                             f"of UTF-8 (the birth log's operator field)")  # fmt: skip
        rows = self.stages.select_deletion(learner=self, n=len(batch), incoming=batch)
        self._write(rows, batch, operator)  # a repeated row ends with its last newcomer
        # the old rules are gone: their cached answers are recomputed, and they
        # leave the previous action set (not paid for what their predecessors did)
        self.cache.refresh(rows)
        if len(self.prev_action_set):
            gone = self._gone
            gone[rows] = True
            self.prev_action_set = self.prev_action_set[~gone[self.prev_action_set]]
            gone[rows] = False
        return rows

    def adjust(self, rows, changes: dict) -> None:
        """Add ``changes`` (gene name -> array shaped as ``pop.genes_of(rows)[name]``)
        to the genes of the distinct rules ``rows`` in place, each changed gene
        then clipped to its bounds: a local-learning step.  The rules keep their
        ids (it is not a birth); their cached match answers are recomputed."""
        pop = self.pop
        for name, change in changes.items():
            spec = pop.layout.specs[name]
            values = pop.genes[name][rows] + change
            if spec.bounds is not None:
                values = np.clip(values, *spec.bounds)
            pop.genes[name][rows] = values
        self.cache.refresh(np.asarray(rows, dtype=np.int64))

    def advocacy(self, rows, inputs) -> np.ndarray:
        """Advocated action (-1: no match) of rules ``rows`` (None: all) for
        each of ``inputs``: shape ``(len(inputs), n_rules)``."""
        pop = self.pop
        if rows is None:
            genes, hidden = pop.genes, pop.hidden
        else:
            genes = pop.genes_of(rows)
            hidden = pop.hidden[rows]
        return self.advocacy_of(genes, hidden, inputs)

    def advocacy_of(self, genes: dict, hidden, inputs) -> np.ndarray:
        """As :meth:`advocacy`, for rules given by their genes (e.g. a batch):
        the representation's forward pass, then the match stage."""
        stages = self.stages
        return stages.match(learner=self, outputs=stages.forward(learner=self, genes=genes, hidden=hidden,
                                                                 inputs=inputs))

    def outputs(self, rows, inputs) -> np.ndarray:
        """The networks' raw outputs of rules ``rows`` for each of ``inputs``:
        shape ``(len(inputs), len(rows), n_outputs)`` (the representation's forward pass)."""
        return self.stages.forward(learner=self, genes=self.pop.genes_of(rows), hidden=self.pop.hidden[rows],
                                   inputs=inputs)

    # ------------------------------------------------------ the kernel's call
    def continue_action(self, ctx: StepContext, x) -> bool:
        """The continuation stage on a sensor sample of the running action
        (what the kernel asks of an :class:`~ncs_des.kernel.agent.Agent`)."""
        if self.compiled_continuation is not None:
            return self.compiled_continuation(ctx, x)
        return self.stages.continue_(learner=self, ctx=ctx, x=x)

    # ------------------------------------------------------ the former shortcuts
    # A plugin calls a stage through ``learner.stages``; these three were the
    # way before it (docs/plugins.md), kept for plugins written against them.
    def select_parents(self, n: int) -> np.ndarray:
        """``stages.select_parents(learner=self, n=n)``."""
        return self.stages.select_parents(learner=self, n=n)

    def mutate(self, batch: RuleBatch) -> None:
        """``stages.mutate(learner=self, batch=batch)``."""
        self.stages.mutate(learner=self, batch=batch)

    def construct(self, batch: RuleBatch) -> None:
        """``stages.construct(learner=self, batch=batch)``."""
        self.stages.construct(learner=self, batch=batch)

    # ------------------------------------------------------------ one step
    def decide(self, x, explore: bool = True, trial: int = 0, trial_time: int = 0) -> StepContext:
        """Form [M] (covering if needed), choose an action, form [A]."""
        ctx = StepContext(x, explore, self.step_count, trial, trial_time)
        self.trial = trial
        ctx.match, ctx.match_actions = self.cache.lookup(x)
        fused, stages = self.fused, self.stages
        if fused is None or needs_cover(self.pop.fitness, ctx.match, self.params.phi):
            ctx.match_fitness = self.pop.fitness[ctx.match]
            covered = stages.cover(learner=self, ctx=ctx)
            if covered is not None and len(covered):
                self.covers += 1
                ctx.covered = len(covered)
                ctx.match, ctx.match_actions = self.cache.lookup(x)
                ctx.match_fitness = self.pop.fitness[ctx.match]
        if fused is not None:
            ctx.action, ctx.match_fitness, ctx.in_action_set, ctx.action_set = compiled_step.decide(
                self.pop.fitness, ctx.match, ctx.match_actions, self.n_actions, explore, self.stream)
            return ctx
        action = stages.select_action(learner=self, ctx=ctx)
        ctx.action = action
        ctx.in_action_set = ctx.match_actions == action
        ctx.action_set = ctx.match[ctx.in_action_set]
        return ctx

    def learn(self, ctx: StepContext, outcome) -> None:
        """Reinforce the decision with the world's ``outcome``, then discovery
        (in the learning phase only)."""
        ctx.outcome = outcome
        if self.fused is not None:
            self._learn_fused(ctx, outcome, self.fused)
        else:
            stages = self.stages
            carried = stages.reinforce(learner=self, ctx=ctx)
            self.prev_action_set = EMPTY if carried is None else carried
            if ctx.explore:
                self.ga_events += stages.discover(learner=self, ctx=ctx) or 0
        self.step_count += 1
        if self._observe_step is not None:
            self._observe_step(learner=self, ctx=ctx)

    def _learn_fused(self, ctx: StepContext, outcome, fused) -> None:
        """:meth:`learn`'s reinforcement and discovery as one compiled call
        (:func:`ncs_des.compiled.step.learn`), then the GA event's bookkeeping."""
        pop, layout = self.pop, self.pop.layout
        carried, events, written = compiled_step.learn(
            pop.traits, pop.genome, pop.hidden, pop.parents, pop.birth, pop.ids, pop.next_id, self.step_count,
            ctx.action_set, self.prev_action_set, ctx.match, ctx.in_action_set, fused.zcs, float(outcome.reward),
            bool(outcome.terminated), bool(ctx.explore), fused.ga, layout.connected, layout.hidden_max, layout.low,
            layout.high, layout.node, layout.init_low, layout.init_high, self.stream, fused.born)
        self.prev_action_set = carried
        if events:
            self.ga_events += 1
            first = pop.next_id
            pop.next_id += len(written)
            if self.births.enabled:
                genome, traits, hidden, parents, old_ids, old_fitness = (a.copy() for a in fused.born)
                batch = RuleBatch(layout, genome, traits, hidden, parents, pop.index)
                self.births.add(written, batch, "ga", self.trial, self.step_count, first, (old_ids, old_fitness))
            self.cache.refresh(written)

    def end_trial(self, ctx: StepContext) -> None:
        """Close a trial: discovery's trial-end call (learning phase), and no
        bucket carried over into the next trial (it starts from an unrelated
        state)."""
        if ctx is not None and ctx.explore and self.fused is None:  # (the fused step's GA does nothing then)
            ctx.trial_end = True
            self.ga_events += self.stages.discover(learner=self, ctx=ctx) or 0
        self.prev_action_set = EMPTY

    # ------------------------------------------------------ save and load
    def checkpoint(self) -> tuple[dict, dict]:
        """The learner's whole state between trials: ``(arrays, values)`` --
        the rule-base, the match cache, [A]-1; the counters and the random
        generator's state.  :meth:`restore` takes them back exactly."""
        arrays = {f"pop/{k}": np.array(v) for k, v in self.pop.state().items()}
        arrays.update({f"cache/{k}": v for k, v in self.cache.state().items()})
        arrays["prev_action_set"] = np.array(self.prev_action_set, dtype=np.int64)
        values = {
            "next_id": int(self.pop.next_id),
            "step_count": self.step_count,
            "covers": self.covers,
            "ga_events": self.ga_events,
            "rng": self.rng.bit_generator.state,
        }
        return arrays, values

    def restore(self, arrays: dict, values: dict) -> None:
        """Take back a :meth:`checkpoint` of a learner built from the same scenario."""
        self.pop.load({k.removeprefix("pop/"): v for k, v in arrays.items() if k.startswith("pop/")})
        self.pop.next_id = values["next_id"]
        self.cache.load({k.removeprefix("cache/"): v for k, v in arrays.items() if k.startswith("cache/")})
        self.prev_action_set = arrays["prev_action_set"]
        self.step_count = values["step_count"]
        self.covers = values["covers"]
        self.ga_events = values["ga_events"]
        self.rng.bit_generator.state = values["rng"]
        self.births.clear()  # this learner's own seeding, now overwritten

    def trial_fields(self) -> dict:
        """The rule-base's part of a trial record as it is now: ``mean_fitness``,
        ``mean_mu``, ``mean_psi``, ``mean_omega``, ``mean_hidden`` and
        ``hidden_counts`` (rules with 0 .. hidden_max connected hidden nodes)."""
        pop = self.pop
        means, hidden_counts, mean_hidden = rule_summary(pop.traits, 4, pop.hidden, pop.hidden_max)
        fitness, mu, psi, omega = means.tolist()
        return {"mean_mu": mu, "mean_fitness": fitness, "mean_hidden": mean_hidden, "hidden_counts": hidden_counts,
                "mean_psi": psi, "mean_omega": omega}
