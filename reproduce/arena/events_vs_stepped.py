"""The paper's robot figures in the event arena beside the stepped one: per-run numbers compared.

For each scenario it reads STEPPED_DIR/NAME.h5 and EVENTS_DIR/NAME.h5 (20 runs each, made by
events_vs_stepped.sh) and prints, per metric, each side's median over runs with its runs'
values, the two-sided Mann-Whitney p and Vargha-Delaney A (P(events run > stepped run)):
time_last (the mean time to goal of a run's last 20 trials), reached_last, the mean of each
run's trial block means (50-trial blocks), and per 50-trial block the median over runs of the runs'
block means; with the hidden layer's final size and mean mu.  For Fig. 11 also the block just after
the swap (trials 350-399).

Usage: .venv/bin/python reproduce/arena/events_vs_stepped.py STEPPED_DIR EVENTS_DIR
"""

from __future__ import annotations

import argparse

import numpy as np

from ncs_des import analysis as an
from ncs_des.analysis.compare import mann_whitney, vargha_delaney

SCENARIOS = (("Fig. 8", "phototaxis"), ("Fig. 9 (the box)", "phototaxis-obstacle"),
             ("Fig. 10", "phototaxis-random-construct"), ("Fig. 11", "phototaxis-swap"))
BLOCK = 50


def per_run(path: str, swapped: bool) -> dict[str, np.ndarray]:
    t = an.trials(path, "time_to_goal")
    reached = an.trials(path, "reached")
    n = t.shape[1]
    blocks = np.stack([np.nanmean(t[:, i:i + BLOCK], axis=1) for i in range(0, n, BLOCK)], axis=1)
    out = {"time_last": np.nanmean(t[:, -20:], axis=1), "reached_last": np.nanmean(reached[:, -20:], axis=1),
           "late_block_mean": np.nanmean(blocks[:, 2:], axis=1),  # the blocks after the first 100 trials
           "final_mean_hidden": an.trials(path, "mean_hidden")[:, -1],
           "final_mean_mu": an.trials(path, "mean_mu")[:, -1],
           "bumps_late": np.nanmean(an.trials(path, "bumps")[:, 100:], axis=1)}
    if swapped:  # Fig. 11: the block just after the swap
        out["after_swap_350_399"] = np.nanmean(t[:, 350:400], axis=1)
    out["_blocks"] = blocks
    return out


def main(stepped_dir: str, events_dir: str) -> None:
    for label, name in SCENARIOS:
        swapped = name == "phototaxis-swap"
        s, e = per_run(f"{stepped_dir}/{name}.h5", swapped), per_run(f"{events_dir}/{name}.h5", swapped)
        print(f"## {label}: {name}, {len(s['time_last'])} stepped runs, {len(e['time_last'])} event runs")
        for key in s:
            if key.startswith("_"):
                continue
            _, p = mann_whitney(e[key], s[key])
            a = vargha_delaney(e[key], s[key])
            print(f"{key:20s} stepped median {np.nanmedian(s[key]):9.4f}  events median {np.nanmedian(e[key]):9.4f}"
                  f"  p {p:.3f}  A {a:.2f}")
            print(f"{'':20s} stepped runs: {' '.join(f'{v:.4g}' for v in s[key])}")
            print(f"{'':20s} events runs:  {' '.join(f'{v:.4g}' for v in e[key])}")
        for side, d in (("stepped", s), ("events", e)):
            blocks = d["_blocks"]
            print(f"median over runs of the {BLOCK}-trial block means, {side}: "
                  + " ".join(f"{np.nanmedian(blocks[:, k]):.1f}" for k in range(blocks.shape[1])))
        print()


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("stepped_dir", metavar="STEPPED_DIR", help="the stepped histories, NAME.h5 each")
    ap.add_argument("events_dir", metavar="EVENTS_DIR", help="the event histories")
    args = ap.parse_args()
    main(args.stepped_dir, args.events_dir)
