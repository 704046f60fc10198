"""The simulated LinuxBot's CPU, stepped against event physics, serving the same learner.

Serves ``SCENARIO`` with ``ncs-des robot serve --speed SPEED`` on a free loopback port and runs
``ncs-des run SCENARIO --set world.address=...`` of this checkout over it (``--trials`` trials, one
run, ``--seed``), for each arm:

* ``before``: the server of another checkout (``--before DIR``, with its own ``DIR/.venv``), e.g.
  the commit before the event server: today's stepped server;
* ``stepped``: this checkout's server with ``--set world.physics=stepped``;
* ``events``: this checkout's server as it is (the default physics).

The arms run in turn, ``--rounds`` times, the order reversed every other round (the machine is
shared: interleaving spreads its load over the arms).  For each run: the server's CPU seconds
(utime + stime from /proc, from its "listening" line to the learner's end: the serving alone, its
start-up left out), its robot seconds (its connection's line), the learner's CPU seconds
(``os.wait4``) and simulated seconds (the history's ``sim_seconds``).  Then per round the ratio of
each arm's server CPU to the events arm's, and the medians.

Usage: .venv/bin/python reproduce/robot/serve_cpu.py [--scenario scenarios/phototaxis-robot.toml]
       [--before /work/before] [--speed 20] [--trials 20] [--rounds 4] [--seed 1] [--out /tmp/serve-cpu]
"""

from __future__ import annotations

import argparse
import os
import re
import select
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))


def serving(command: list[str], cwd: Path | None) -> tuple[subprocess.Popen, str]:
    """Start a server ``command`` (its address flag added); the process and its address."""
    proc = subprocess.Popen([*command, "--address", "tcp://127.0.0.1:0"], stdout=subprocess.PIPE, text=True,
                            cwd=cwd)  # fmt: skip
    first = line_of(proc, 60.0)
    if not first.startswith("listening on "):
        proc.kill()
        raise SystemExit(f"serve_cpu.py: the server said {first!r}")
    return proc, first.split()[-1]


def line_of(proc: subprocess.Popen, timeout: float) -> str:
    """The server's next stdout line, waited for ``timeout`` wall seconds at most ("" if none)."""
    assert proc.stdout is not None
    if not select.select([proc.stdout], [], [], timeout)[0]:
        return ""
    return proc.stdout.readline().strip()


def one(arm: str, server: list[str], cwd: Path | None, learner_cmd: list[str], h5: Path) -> dict:
    from link_cpu import learner, sim_seconds  # lazy: the sibling scripts, found through sys.path above
    from link_latency import cpu_seconds, stop

    proc, address = serving(server, cwd)
    try:
        cpu0 = cpu_seconds(proc.pid)
        wall0 = time.monotonic()
        learner_cpu = learner([*learner_cmd, "-o", str(h5), "--set", f"world.address={address}"])
        wall = time.monotonic() - wall0
        said = line_of(proc, 10.0)  # the connection's line, once the learner has closed
        server_cpu = cpu_seconds(proc.pid) - cpu0
    finally:
        stop(proc)
    found = re.search(r"; ([0-9.]+) s of robot time", said)
    robot_s = float(found[1]) if found else float("nan")
    return {"arm": arm, "server": server_cpu, "robot": robot_s, "learner": learner_cpu, "sim": sim_seconds(h5),
            "wall": wall}  # fmt: skip


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", default="scenarios/phototaxis-robot.toml", help="the scenario served and run")
    parser.add_argument("--before", type=Path, default=None,
                        help="a checkout with its own .venv whose server is the 'before' arm (default: no such arm)")
    parser.add_argument("--speed", type=float, default=20.0, help="the servers' --speed")
    parser.add_argument("--trials", type=int, default=20, help="trials of each learner run")
    parser.add_argument("--rounds", type=int, default=4, help="times each arm runs")
    parser.add_argument("--seed", type=int, default=1, help="the learner's run.seed")
    parser.add_argument("--out", type=Path, default=Path("/tmp/serve-cpu"), help="folder for the histories")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    scenario = str(Path(args.scenario).resolve())
    serve = ["robot", "serve", scenario, "--speed", f"{args.speed:g}"]
    arms: dict[str, tuple[list[str], Path | None]] = {}
    if args.before is not None:
        arms["before"] = ([str(args.before / ".venv" / "bin" / "python"), "-m", "ncs_des", *serve], args.before)
    here = [sys.executable, "-m", "ncs_des", *serve]
    arms["stepped"] = ([*here, "--set", "world.physics=stepped"], None)
    arms["events"] = (here, None)
    learner_cmd = [sys.executable, "-m", "ncs_des", "run", scenario, "--force", "--no-progress", "--set", "run.runs=1",
                   "--set", f"run.seed={args.seed}", "--set", f"run.trials={args.trials}"]  # fmt: skip
    load = " ".join(f"{x:.1f}" for x in os.getloadavg())
    print(f"# .venv/bin/python reproduce/robot/serve_cpu.py --scenario {args.scenario}"
          f"{'' if args.before is None else f' --before {args.before}'} --speed {args.speed:g} "
          f"--trials {args.trials} --rounds {args.rounds} --seed {args.seed}")  # fmt: skip
    print(f"# loopback, {os.cpu_count()} CPUs, load average {load} at the start (a shared machine); server CPU = "
          "user + system s from its listening line to the learner's end; learner CPU: its whole process")
    print(f"{'round':>5} {'arm':<8} {'robot s':>8} {'sim s':>8} {'wall s':>7} {'server CPU s':>12} "
          f"{'ms/robot s':>10} {'learner CPU s':>13} {'ms/sim s':>8}", flush=True)
    runs: list[dict] = []
    for r in range(args.rounds):
        order = list(arms) if r % 2 == 0 else list(reversed(arms))
        for arm in order:
            server, cwd = arms[arm]
            got = one(arm, server, cwd, learner_cmd, args.out / f"{arm}-{r}.h5")
            got["round"] = r
            runs.append(got)
            print(f"{r:>5} {arm:<8} {got['robot']:>8.1f} {got['sim']:>8.1f} {got['wall']:>7.1f} {got['server']:>12.2f} "
                  f"{1000 * got['server'] / got['robot']:>10.2f} {got['learner']:>13.2f} "
                  f"{1000 * got['learner'] / got['sim']:>8.2f}", flush=True)  # fmt: skip
    print("\nper round, each arm against events: server CPU s ratio, server CPU per robot s ratio, learner CPU s ratio")
    by = {(g["round"], g["arm"]): g for g in runs}
    for arm in arms:
        if arm == "events":
            continue
        ratios = []
        for r in range(args.rounds):
            a, e = by[(r, arm)], by[(r, "events")]
            ratios.append((a["server"] / e["server"], (a["server"] / a["robot"]) / (e["server"] / e["robot"]),
                           a["learner"] / e["learner"]))  # fmt: skip
        for k, name in enumerate(("server CPU", "server CPU per robot s", "learner CPU")):
            each = " ".join(f"{x[k]:.2f}" for x in ratios)
            print(f"{arm}/events {name:<24} {each}   median {statistics.median(x[k] for x in ratios):.2f}")
    print("\nmedians per arm")
    for arm in arms:
        mine = [g for g in runs if g["arm"] == arm]
        med = {k: statistics.median(g[k] for g in mine) for k in ("server", "robot", "learner", "sim")}
        per = statistics.median(1000 * g["server"] / g["robot"] for g in mine)
        print(f"{arm:<8} server CPU {med['server']:.2f} s ({per:.2f} ms per robot s), learner CPU "
              f"{med['learner']:.2f} s, robot {med['robot']:.0f} s, sim {med['sim']:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
