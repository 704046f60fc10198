"""What every name in a history means: its units and a one-line description.

:data:`NAMES` is the one table.  When a history is assembled (packed into
``OUT.h5``, or read from its partial folder) every dataset gets ``units`` and
``description`` attributes from it (:func:`describe`), and docs/history.md
is this table (``python -m ncs_des.history.names`` prints it; a test checks
that the two agree).  Keys are paths under a run's group (``trials/steps``)
or the root (``scenario``); ``<trial>`` and ``<name>`` stand for any member.

Units follow the CF conventions where one applies (``s``, ``m``, ``rad``;
``1`` for a count or a pure number); ``ticks`` are the kernel's time steps
(seconds = ticks x the root attribute ``tick_seconds``: 1 in a maze, 0.001 in
the arena).  A per-trial value that a third-party world or plugin adds and
this table does not know gets units ``unknown`` and a description that says so.
"""

from __future__ import annotations

import re

#: path -> (units, description); see the module docstring
NAMES: dict[str, tuple[str, str]] = {
    # the root
    "scenario": ("", "the scenario file's text, as given to ncs-des run (TOML)"),
    "scenario_resolved": ("", "the validated scenario after --set, with every default and plugin parameter (JSON)"),
    # one entry per trial
    "trials/trial": ("1", "the trial's index in the run, from 0 (explore and exploit trials alike)"),
    "trials/steps": ("1", "decisions made in the trial (grid: moves; arena: actions started)"),
    "trials/reward": ("1", "reward paid during the trial, in the world's units (Woods1: 1000 at the food)"),
    "trials/exploit": ("1", "1 for a trial of the exploit phase (GA off, deterministic selection), 0 for explore"),
    "trials/mean_match_size": ("1", "mean number of rules in the match set [M] over the trial's decisions"),
    "trials/mean_action_size": ("1",
                                "mean number of rules in the action set [A] over the trial's decisions, as chosen"),
    "trials/covers": ("1", "covering events in the trial"),
    "trials/ga_events": ("1", "GA invocations in the trial (each writes two offspring)"),
    "trials/start_time": ("ticks", "kernel time at the trial's start, counted from the run's start"),
    "trials/duration": ("ticks", "kernel time the trial's actions took (grid: one per move)"),
    "trials/mean_fitness": ("1", "mean rule fitness after the trial"),
    "trials/mean_mu": ("1", "mean self-adaptive mutation rate mu after the trial"),
    "trials/mean_psi": ("1", "mean self-adaptive constructivism rate psi after the trial"),
    "trials/mean_omega": ("1", "mean node-addition rate omega after the trial"),
    "trials/mean_hidden": ("1", "mean number of connected hidden nodes per rule after the trial"),
    "trials/time_to_goal": ("s", "simulated seconds the trial's actions took (arena)"),
    "trials/reached": ("1", "1 if the goal ended the trial, 0 if its time limit did (arena)"),
    "trials/bumps": ("1", "actions ended by a bump (arena)"),
    "trials/turn_sharpness": ("1", "time-weighted mean sharpness u in [0, 1] of the trial's left and right turns "
                              "(arena with turn = \"controlled\"; NaN: no turn)"),
    "trials/timeouts": ("1", "actions ended by their time-out (arena)"),
    "trials/drops": ("1", "actions dropped at a sensor sample by the continuation stage (arena)"),
    "trials/samples": ("1", "sensor samples at which the continuation stage was asked (arena)"),
    "trials/actions": ("1", "actions started in the trial (arena; the same as steps)"),
    "trials/overruns": ("1", "stretches of actions the learner drove more than a sample period behind the robot's "
                        "clock (robot)"),
    "trials/stale_samples": ("1", "sensor samples whose reading did not come within half a sample period: "
                             "readings lost or late on the link (robot)"),
    "trials/<name>": ("unknown", "a per-trial value added by a world or plugin that ncs-des has no description of"),
    "trial_arrays/trial": ("1", "the trial's index, a copy of trials/trial: the dimension scale of trial_arrays"),
    "trial_arrays/hidden": ("1",
                            "connected hidden nodes, 0 .. hidden_max (the dimension scale of hidden_counts' columns)"),
    "trial_arrays/hidden_counts": ("1",
                                   "rules with 0 .. hidden_max connected hidden nodes after the "
                                   "trial: (trials, hidden_max + 1)"),
    "trial_arrays/<name>": ("unknown",
                            "a per-trial array added by a world or plugin that ncs-des has no description of"),
    # the whole rule-base every record.snapshot_every trials and after the last: (snapshots, rules, ...)
    "snapshots/trial": ("1", "trials done when the snapshot was taken"),
    "snapshots/step": ("1", "decisions made in the run when the snapshot was taken"),
    "snapshots/fitness": ("1", "each rule's fitness: (snapshots, rules)"),
    "snapshots/mu": ("1", "each rule's mutation rate mu: (snapshots, rules)"),
    "snapshots/psi": ("1", "each rule's constructivism rate psi: (snapshots, rules)"),
    "snapshots/omega": ("1", "each rule's node-addition rate omega: (snapshots, rules)"),
    "snapshots/hidden": ("1", "each rule's connected hidden nodes: (snapshots, rules)"),
    "snapshots/ids": ("1", "each rule's id, unique within the run (the birth log's id): (snapshots, rules)"),
    "snapshots/parents": ("1", "the ids of the rules each rule was copied from, -1 for none: (snapshots, rules, 2)"),
    "snapshots/birth": ("1", "the decision (step) at which each rule was written: (snapshots, rules)"),
    "snapshots/genes/w_hidden": ("1",
                                 "MLP input-to-hidden weights, last column the bias: (snapshots, "
                                 "rules, hidden_max, inputs + 1)"),
    "snapshots/genes/w_out": ("1", "output weights, last column the bias: (snapshots, rules, outputs, hidden_max + 1)"),
    "snapshots/genes/centres": ("1", "RBF centres in input space: (snapshots, rules, hidden_max, inputs)"),
    "snapshots/genes/spreads": ("1", "RBF widths: (snapshots, rules, hidden_max)"),
    "snapshots/genes/<name>": ("unknown", "a gene array of a third-party representation: (snapshots, rules, ...)"),
    "snapshots/traits/prediction": ("1", "accuracy-based NCS: each rule's payoff prediction p: (snapshots, rules)"),
    "snapshots/traits/error": ("1", "accuracy-based NCS: each rule's prediction error e: (snapshots, rules)"),
    "snapshots/traits/accuracy": ("1",
                                  "accuracy-based NCS: each rule's accuracy k at its last update: (snapshots, rules)"),
    "snapshots/traits/experience": ("1", "accuracy-based NCS: updates each rule has had: (snapshots, rules)"),
    "snapshots/traits/as_size": ("1",
                                 "accuracy-based NCS: each rule's estimate of its action "
                                 "sets' size: (snapshots, rules)"),
    "snapshots/traits/time_stamp": ("1", "accuracy-based NCS: the step of each rule's last GA: (snapshots, rules)"),
    "snapshots/traits/<name>": ("unknown", "a per-rule value a plugin declared (ncs_rule_traits): (snapshots, rules)"),
    # logged trials (robot arena)
    "trajectories/<trial>": ("s, m, m, rad",
                             "the robot's pose at each event of that trial: (n, 4) rows of (seconds into "
                             "the trial, x, y, heading)"),
    "action_logs/<trial>": (
        "s, s, 1, 1, 1, 1, 1, 1",
        "one row per action of that trial: start, duration, action chosen, action at its end, "
        "cause (an index into kernel.outcomes.CAUSE_CODES), reward, |[M]| and |[A]| when chosen",
    ),
    # the birth log: one entry per rule ever written, in order
    "births/id": ("1", "the new rule's id"),
    "births/parents": ("1", "the ids of the rules it was copied from, -1 for none: (n, 2)"),
    "births/operator": ("", "what wrote it: init, cover, ga or a plugin's name (UTF-8, at most 32 bytes)"),
    "births/trial": ("1", "the trial during which it was written (0 for the initial rule-base)"),
    "births/step": ("1", "decisions made in the run when it was written"),
    "births/row": ("1", "the row of the rule-base it took"),
    "births/replaced_id": ("1", "the id of the rule it overwrote (that rule's death), -1 for none"),
    "births/replaced_fitness": ("1", "the fitness of the rule it overwrote when it died, NaN for none"),
    "births/fitness": ("1", "its fitness as it entered"),
    "births/hidden": ("1", "its connected hidden nodes as it entered"),
    "births/mu": ("1", "its mutation rate mu as it entered"),
    "births/psi": ("1", "its constructivism rate psi as it entered"),
    "births/omega": ("1", "its node-addition rate omega as it entered"),
    "changes_fired/index": ("1", "the scenario change applied, by its place in [[changes]] (from 0); one entry per "
                            "change the run applied, in the order it applied them"),
    "changes_fired/trial": ("1", "the trial it fired in: an at_trial change's at_trial, a timed change's trial "
                            "running (or about to start) when its time came"),
    "changes_fired/time": ("s", "when it was applied, in simulated seconds since the run began"),
}  # fmt: skip

_RUN = re.compile(r"^/?runs/\d+/")


def describe(path: str) -> tuple[str, str]:
    """``(units, description)`` of the dataset at ``path`` (in the file, ``/runs/0/trials/steps``,
    or under a run, ``trials/steps``); a member without its own entry takes its group's
    ``<trial>`` / ``<name>`` entry, and a name outside the layout ``("unknown", "")``."""
    key = _RUN.sub("", path).lstrip("/")
    if key in NAMES:
        return NAMES[key]
    group = key.rpartition("/")[0]
    for placeholder in ("<trial>", "<name>"):
        if f"{group}/{placeholder}" in NAMES:
            return NAMES[f"{group}/{placeholder}"]
    return "unknown", ""


def markdown() -> str:
    """:data:`NAMES` as the Markdown table of docs/history.md."""
    rows = ["| name | units | description |", "|---|---|---|"]
    rows += [f"| `{name}` | {units or '(text)'} | {text} |" for name, (units, text) in NAMES.items()]
    return "\n".join(rows) + "\n"


if __name__ == "__main__":
    print(markdown(), end="")
