"""How often each branch of section 8.1 happens in a real run (a probe for
issue 12, not part of the product): the sensor samples at which the
continuation stage was asked, those where a matching member of [A] now
advocates another action than the running one, those where the matching
members disagree among themselves, and how often the re-check of [C]'s
action switched the running action; and the size of [A] at the samples.

    .venv/bin/python reproduce/arena/continuation_cases.py scenarios/phototaxis-obstacle.toml 40
"""

import argparse
from pathlib import Path

import numpy as np

from ncs_des.config.loading import load
from ncs_des.plugins.builtin import tncs
from ncs_des.runs.build import execute


def count(scenario: Path, trials: int) -> dict:
    original = tncs.continue_or_drop
    found = {"samples": 0, "another_action_in_C": 0, "C_disagrees": 0, "switched": 0}
    sizes = []

    def counted(learner, ctx, x):
        before = ctx.action
        A = np.array(ctx.action_set)
        advocated = learner.advocacy(A, x[None, :])[0] if len(A) else A
        matching = advocated[advocated >= 0]
        found["samples"] += 1
        found["another_action_in_C"] += bool(len(matching) and (matching != before).any())
        found["C_disagrees"] += len(set(matching.tolist())) > 1
        sizes.append(len(A))
        going_on = original(learner, ctx, x)
        found["switched"] += going_on and ctx.action != before
        return going_on

    tncs.continue_or_drop = counted
    try:
        execute(load(scenario, [f"run.trials={trials}", "run.runs=1", "record.trajectory_every=0"]), 0)
    finally:
        tncs.continue_or_drop = original
    sizes = np.array(sizes)
    return found | {"median_A": float(np.median(sizes)), "share_A_of_one": round(float((sizes == 1).mean()), 3)}


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scenario", type=Path, metavar="SCENARIO.toml")
    ap.add_argument("trials", type=int, metavar="TRIALS")
    args = ap.parse_args()
    print(count(args.scenario, args.trials))
