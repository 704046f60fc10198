"""The largest value of every count a scenario or a study gives, checked when it
is validated (before anything is built, so a refusal takes well under a
second), and documented in docs/parameters.md.

Each bound is far above any run this project makes (the paper's longest is
10 runs of 30,000 trials) and far below where a count would overflow a 64-bit
integer, exhaust memory while the run is only being set up, or keep a sweep
busy for hours before its first message.  The sizes of the rule-base
(``learner.population``, ``hidden_max``, ``match_cache``) have as their
maximum the memory estimate (:mod:`ncs_des.runs.memory`), which names the key
and what it would need against what is available.
"""

from __future__ import annotations

#: run.runs, and a study's replicates: independent replicates of one scenario
MAX_RUNS = 10_000
#: run.trials (and so run.exploit_trials, and every ``record.*_every`` count of trials)
MAX_TRIALS = 1_000_000_000
#: run.max_steps_per_trial
MAX_STEPS_PER_TRIAL = 1_000_000_000
#: record.flush_every: trials buffered in memory before a write
MAX_FLUSH_EVERY = 1_000_000
#: record.checkpoint_seconds
MAX_CHECKPOINT_SECONDS = 1e9
#: the points of a study: listed points times every grid key's number of values
MAX_POINTS = 10_000
