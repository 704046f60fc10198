"""The event arena against the stepped one, in CPU seconds, interleaved in one process.

``ncs-des bench --arena`` divides simulated seconds by wall-clock seconds, which on a loaded
machine (a load of 6 on 2 cores while this was measured) mostly measures the scheduler.  This
script times the same runs by the process's own CPU time (``time.process_time``), alternating
``physics = "stepped"`` and ``"events"`` (the order swapped every other round), and prints per run:
simulated s per CPU s, and CPU microseconds per sensor sample and per action.  Then the scripted
controller (no learner: the physics, the sensors and the kernel alone) through the same trial
loop, 20 trials.  Each line is one run; the last lines give the medians of the per-round ratios.

Usage: .venv/bin/python reproduce/bench/arena_cpu.py [SCENARIO [TRIALS [ROUNDS]]]
"""

from __future__ import annotations

import argparse
import statistics
import time

from ncs_des.kernel.simulation import Observers, Plan, simulate
from ncs_des.runs.bench import execute, load
from ncs_des.runs.validation import check
from ncs_des.worlds.arena import ArenaConfig, PhototaxisWorld
from ncs_des.worlds.arena.scripted import ScriptedAgent


def learner_run(path: str, trials: int, physics: str) -> tuple[float, float, float]:
    """(simulated s per CPU s, CPU us per sample, CPU us per action) of one run of the scenario."""
    loaded = load(path, [f"run.trials={trials}", "run.runs=1", f"world.physics={physics}"])
    check(loaded)
    t0 = time.process_time()
    world, learner, env = execute(loaded, 0)
    cpu = time.process_time() - t0
    simulated = env.now * world.tick_seconds
    n_samples = simulated / (loaded.config.world.sample_period_ms / 1000.0)  # stretches of a sample period
    return simulated / cpu, cpu / n_samples * 1e6, cpu / learner.step_count * 1e6


def scripted_run(path: str, physics: str, trials: int = 20) -> float:
    """Simulated s per CPU s of the scripted controller in the scenario's arena (no learner)."""
    loaded = load(path, [f"world.physics={physics}"])
    cfg = loaded.config.world
    assert isinstance(cfg, ArenaConfig)
    world = PhototaxisWorld(cfg)
    t0 = time.process_time()
    env = simulate(world, ScriptedAgent(world.arena), Plan(trials=trials, max_steps_per_trial=2**62),
                   observers=Observers())
    return env.now * world.tick_seconds / (time.process_time() - t0)


def main(path: str = "scenarios/phototaxis.toml", trials: int = 60, rounds: int = 6) -> None:
    print(f"{path}: {trials} trials a learner run, {rounds} rounds, CPU time (time.process_time)")
    ratios, scripted = [], []
    for i in range(rounds):
        order = ("stepped", "events") if i % 2 == 0 else ("events", "stepped")
        got = {}
        for physics in order:
            got[physics] = learner_run(path, trials, physics)
            rate, per_sample, per_action = got[physics]
            print(f"round {i + 1} {physics:7s} learner: {rate:7.0f} simulated s per CPU s, "
                  f"{per_sample:6.1f} us per sample period, {per_action:7.1f} us per action")
        ratios.append(got["events"][0] / got["stepped"][0])
        s = {physics: scripted_run(path, physics) for physics in order}
        scripted.append(s["events"] / s["stepped"])
        print(f"round {i + 1} events/stepped: learner {ratios[-1]:.2f}; scripted controller {scripted[-1]:.2f} "
              f"({s['stepped']:.0f} and {s['events']:.0f} simulated s per CPU s)")
    print(f"median events/stepped, learner runs: {statistics.median(ratios):.2f} "
          f"(min {min(ratios):.2f}, max {max(ratios):.2f})")
    print(f"median events/stepped, scripted controller: {statistics.median(scripted):.2f} "
          f"(min {min(scripted):.2f}, max {max(scripted):.2f})")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="?", default="scenarios/phototaxis.toml", help="an arena scenario")
    ap.add_argument("trials", nargs="?", type=int, default=60, help="trials a learner run (default 60)")
    ap.add_argument("rounds", nargs="?", type=int, default=6, help="rounds, each both physics (default 6)")
    args = ap.parse_args()
    main(args.scenario, args.trials, args.rounds)
