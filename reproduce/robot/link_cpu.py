"""CPU per simulated second on each side of the robot link, in a learning run.

Starts ``ncs-des robot serve SCENARIO --speed SPEED`` on a free loopback port
(reproduce/robot/link_latency.py's ``start``), runs ``ncs-des run SCENARIO``
over it for ``--trials`` trials, and prints each side's user + system CPU
seconds per simulated second: the learner's from ``os.wait4`` of its
process, the simulated LinuxBot's from /proc before it is stopped; the
simulated seconds are the history's ``sim_seconds``. For scale, the same
trials of ``--arena`` (the same learner in pure simulation) are timed the same
way.

Usage: .venv/bin/python reproduce/robot/link_cpu.py [--scenario scenarios/phototaxis-robot.toml]
       [--arena scenarios/phototaxis.toml] [--speed 10] [--trials 30] [--seed 1] [--out /tmp/link-cpu]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))


def learner(command: list[str]) -> float:
    """Run ``command`` to its end; its CPU seconds (user + system)."""
    proc = subprocess.Popen(command, stdout=subprocess.DEVNULL)
    _, status, usage = os.wait4(proc.pid, 0)
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"link_cpu.py: {' '.join(command)} ended with status {os.waitstatus_to_exitcode(status)}")
    return usage.ru_utime + usage.ru_stime


def sim_seconds(path: Path) -> float:
    import h5py  # lazy: --help answers without h5py

    with h5py.File(path, "r") as f:
        return float(f["runs/0"].attrs["sim_seconds"])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", default="scenarios/phototaxis-robot.toml", help="the scenario over the link")
    parser.add_argument("--arena", default="scenarios/phototaxis.toml", help="the same learner in pure simulation")
    parser.add_argument("--speed", type=float, default=10.0, help="the simulated LinuxBot's --speed")
    parser.add_argument("--trials", type=int, default=30, help="trials of each run")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--out", type=Path, default=Path("/tmp/link-cpu"), help="folder for the two histories")
    args = parser.parse_args(argv)
    from link_latency import cpu_seconds, start, stop  # lazy: the sibling script, found through sys.path above

    args.out.mkdir(parents=True, exist_ok=True)
    ncs = [sys.executable, "-m", "ncs_des"]
    common = ["--force", "--no-progress", "--set", "run.runs=1", "--set", f"run.seed={args.seed}",
              "--set", f"run.trials={args.trials}"]  # fmt: skip
    proc, address = start(args.scenario, args.speed)
    try:
        link_h5 = args.out / "link.h5"
        over = ["--set", f"world.address={address}"]
        link_cpu = learner([*ncs, "run", args.scenario, "-o", str(link_h5), *common, *over])
        server_cpu = cpu_seconds(proc.pid)
    finally:
        stop(proc)
    arena_h5 = args.out / "arena.h5"
    arena_cpu = learner([*ncs, "run", args.arena, "-o", str(arena_h5), *common])
    link_s, arena_s = sim_seconds(link_h5), sim_seconds(arena_h5)
    load = " ".join(f"{x:.1f}" for x in os.getloadavg())
    print(f"# .venv/bin/python reproduce/robot/link_cpu.py --scenario {args.scenario} --arena {args.arena} "
          f"--speed {args.speed:g} --trials {args.trials} --seed {args.seed}")
    print(f"# loopback, {os.cpu_count()} CPUs, load average {load} at the end; CPU = user + system seconds of the "
          "process, start-up included")
    print(f"{'side':<34} {'sim s':>8} {'CPU s':>8} {'CPU ms per sim s':>17}")
    for side, cpu, sim in (("learner over the link", link_cpu, link_s),
                           (f"simulated LinuxBot (--speed {args.speed:g})", server_cpu, link_s),
                           ("learner in pure simulation (arena)", arena_cpu, arena_s)):  # fmt: skip
        print(f"{side:<34} {sim:>8.1f} {cpu:>8.2f} {1000 * cpu / sim:>17.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
