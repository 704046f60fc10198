"""XCSF (the PyPI package ``xcsf``) with neural conditions on the same Woods1, beside the accuracy-based NCS.

Usage: .venv/bin/python reproduce/xcsf/xcsf_woods1.py [TRIALS] [EXPLOIT]      (needs ``pip install xcsf``)

XCSF runs on ncs-des's own Woods1 (``GridWorld``: the same 16-bit readings, moves, reward 1000 and
random starts) for TRIALS trials (default 30,000), the last EXPLOIT (default 2,000) with explore off,
with the accuracy-based NCS's population size (1,000) and XCS settings (beta 0.2, gamma 0.71,
epsilon0 1% of the reward, theta_GA 25, theta_del 20, delta 0.1) and neural conditions: one logistic
hidden layer of 4 nodes, as the NCS rules (XCSF's neural condition has a single output, which matches
when above 0.5; its action is an integer, its prediction a constant, as XCS's).  Then the accuracy-based
NCS's run 0 (``scenarios/woods1-accuracy.toml``) in the same minutes.  Prints for each: the mean steps
to food over the exploit trials, and environment steps per second of wall time over the whole run.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from ncs_des import analysis as an
from ncs_des.worlds.grid import FOOD, GridWorld
from ncs_des.worlds.grid.maps import parse_map, read_map_text

REPO = Path(__file__).resolve().parents[2]
MAX_STEPS = 10_000  # ncs-des's run.max_steps_per_trial default


def make_xcs(x_dim: int, n_actions: int, pop_size: int, gamma: float, e0: float, seed: int, max_steps: int = MAX_STEPS):
    """XCSF with the accuracy-based NCS's XCS settings (beta 0.2, theta_GA 25, theta_del 20, delta 0.1, no
    crossover or subsumption) and neural conditions of 4 logistic hidden nodes; integer actions, constant
    predictions; explores with probability 0.5 in an explore trial."""
    import xcsf

    layers = {
        "layer_0": {"type": "connected", "activation": "logistic", "n_init": 4, "evolve_weights": True},
        "layer_1": {"type": "connected", "activation": "logistic", "n_init": 1, "evolve_weights": True},
    }
    return xcsf.XCS(
        x_dim=x_dim, y_dim=1, n_actions=n_actions, omp_num_threads=1, random_state=seed, pop_size=pop_size,
        pop_init=True, beta=0.2, gamma=gamma, e0=e0, alpha=0.1, nu=5, theta_del=20, delta=0.1,
        init_fitness=0.01, init_error=0, p_explore=0.5, teletransportation=max_steps,
        ea={"select_type": "roulette", "theta_ea": 25, "lambda": 2, "p_crossover": 0.0, "err_reduc": 0.25,
            "fit_reduc": 0.1, "subsumption": False, "pred_reset": False},
        condition={"type": "neural", "args": layers}, action={"type": "integer"}, prediction={"type": "constant"},
    )  # fmt: skip


def xcsf_trial(xcs, world, explore: bool, limit: int = MAX_STEPS) -> tuple[int, bool]:
    """One trial of XCSF's reinforcement loop on ``world`` (a ``GridWorld``): ``(steps, reached the
    food)``, at most ``limit`` steps."""
    x = world.reset()
    xcs.init_trial()
    done = False
    for n in range(1, limit + 1):  # noqa: B007 - n, the trial's steps, is read after the loop
        xcs.init_step()
        action = xcs.decision(x.astype(np.float64), explore)
        target = world.target(world.pos, action)
        done = world.grid[target] == FOOD
        if not done:
            world.pos = target
        xcs.update(1000.0 if done else 0.0, bool(done))
        xcs.end_step()
        x = world.observe()
        if done:
            break
    xcs.end_trial()
    return n, bool(done)


def xcsf_run(trials: int, exploit: int, seed: int = 1) -> tuple[float, float]:
    world = GridWorld(parse_map(read_map_text("woods1", None), "woods1"), 1000.0, rng=np.random.default_rng(seed))
    xcs = make_xcs(world.n_inputs, 8, 1000, 0.71, 10.0, seed)
    steps_total, exploit_steps = 0, []
    start = time.perf_counter()
    for t in range(trials):
        explore = t < trials - exploit
        n, _ = xcsf_trial(xcs, world, explore)
        steps_total += n
        if not explore:
            exploit_steps.append(n)
    wall = time.perf_counter() - start
    return float(np.mean(exploit_steps)), steps_total / wall


def ncs_run(trials: int, exploit: int, out: Path) -> tuple[float, float]:
    import subprocess

    sets = ["--set", f"run.trials={trials}", "--set", f"run.exploit_trials={exploit}", "--runs", "1", "--force",
            "--no-progress"]
    subprocess.run([sys.executable, "-m", "ncs_des", "run", str(REPO / "scenarios" / "woods1-accuracy.toml"), "-o",
                    str(out), *sets],
                   check=True, capture_output=True)  # fmt: skip
    steps, exploit_flag = an.trials(out, "steps")[0], an.trials(out, "exploit")[0] > 0
    with an.opened(out) as f:
        wall = float(f["runs/0"].attrs["wall_seconds"])
    return float(steps[exploit_flag].mean()), float(steps.sum()) / wall


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("trials", nargs="?", type=int, default=30_000, metavar="TRIALS")
    ap.add_argument("exploit", nargs="?", type=int, default=2_000, metavar="EXPLOIT")
    args = ap.parse_args()
    trials, exploit = args.trials, args.exploit
    import tempfile

    for name, run in (("xcsf (neural conditions)", lambda: xcsf_run(trials, exploit)),
                      ("ncs-des accuracy-based NCS",
                       lambda: ncs_run(trials, exploit, Path(tempfile.mkdtemp()) / "a.h5"))):  # fmt: skip
        t = time.perf_counter()
        steps, rate = run()
        print(f"{name}: exploit steps {steps:.2f} (optimum 1.69), {rate:,.0f} steps/s, "
              f"{time.perf_counter() - t:.0f} s wall")
