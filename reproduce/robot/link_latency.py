"""The robot link itself, on loopback: message round trips and the simulated LinuxBot's CPU.

Starts ``ncs-des robot serve SCENARIO --address tcp://127.0.0.1:0`` and speaks protocol 1 to it
with ncs_des.link (no learner: the numbers are the link's and the server's alone):

* round trip: ``trial_start`` out, its ``sensors`` answer back, ``--round-trips`` times at --speed 1
  (the first 20 left out as warm-up); p50, p99 and the largest, in milliseconds;
* CPU: for each ``--speeds`` value, ``--seconds`` of wall time of a robot driven by a seeded random
  controller (a new action at every sensors message, 1 in 5 times), bumps and goals included; the
  server process's CPU seconds (from /proc, Linux) per simulated second, and this client's.

Usage: .venv/bin/python reproduce/robot/link_latency.py [--scenario scenarios/phototaxis.toml]
       [--round-trips 2000] [--seconds 10] [--speeds 1 10]
"""

from __future__ import annotations

import argparse
import os
import random
import subprocess
import sys
import time


def start(scenario: str, speed: float) -> tuple[subprocess.Popen, str]:
    command = [sys.executable, "-m", "ncs_des", "robot", "serve", scenario, "--address", "tcp://127.0.0.1:0",
               "--speed", str(speed)]  # fmt: skip
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, text=True)
    assert proc.stdout is not None
    first = proc.stdout.readline().strip()
    if not first.startswith("listening on "):
        proc.kill()
        raise SystemExit(f"link_latency.py: the server said {first!r}")
    return proc, first.split()[-1]


def cpu_seconds(pid: int) -> float:
    """utime + stime of process ``pid`` (Linux /proc)."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def stop(proc: subprocess.Popen) -> None:
    proc.terminate()
    proc.communicate(timeout=30)


def round_trips(scenario: str, n: int) -> list[float]:
    from ncs_des.link import Hello, Sensors, TrialStart, connect  # lazy: --help answers without ncs_des

    proc, address = start(scenario, 1.0)
    times = []
    try:
        with connect(address, timeout=10.0) as link:
            link.send(Hello("link_latency.py", "round trips"))
            link.recv(10.0)
            for k in range(n + 20):
                sent = time.perf_counter()
                link.send(TrialStart(k))
                while not isinstance(link.recv(10.0), Sensors):  # (the answer: the grid restarts at each trial_start)
                    pass
                times.append((time.perf_counter() - sent) * 1000.0)
    finally:
        stop(proc)
    return times[20:]


def driven(scenario: str, speed: float, seconds: float, seed: int = 1) -> tuple[float, float, float, int, int]:
    """(robot seconds, server CPU s, client CPU s, bumps, goals) of ``seconds`` of wall time at ``speed``."""
    from ncs_des.link import Bump, Goal, Hello, Motor, Ready, Sensors, TrialStart, connect  # lazy: as above

    rng = random.Random(seed)
    proc, address = start(scenario, speed)
    try:
        with connect(address, timeout=10.0) as link:
            link.send(Hello("link_latency.py", "cpu"))
            link.recv(10.0)
            cpu0, client0, wall0 = cpu_seconds(proc.pid), time.process_time(), time.monotonic()
            link.send(TrialStart(0))
            last_t, bumps, goals, trial = 0.0, 0, 0, 0
            while time.monotonic() - wall0 < seconds:
                msg = link.recv(5.0)
                if msg is None:
                    continue
                last_t = getattr(msg, "t", None) or last_t
                if isinstance(msg, Sensors) and rng.random() < 0.2:
                    link.send(Motor.of(rng.randrange(3)))
                elif isinstance(msg, Bump | Goal):
                    bumps, goals = bumps + isinstance(msg, Bump), goals + isinstance(msg, Goal)
                elif isinstance(msg, Ready):
                    trial += 1
                    link.send(TrialStart(trial))
                    link.send(Motor.of(0))
            cpu, client = cpu_seconds(proc.pid) - cpu0, time.process_time() - client0
    finally:
        stop(proc)
    return last_t / 1000.0, cpu, client, bumps, goals


def percentile(values: list[float], p: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(round(p / 100 * (len(ordered) - 1))))]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", default="scenarios/phototaxis.toml", help="the arena to serve")
    parser.add_argument("--round-trips", type=int, default=2000, help="trial_start/sensors round trips timed")
    parser.add_argument("--seconds", type=float, default=10.0, help="wall seconds driven at each speed")
    parser.add_argument("--speeds", type=float, nargs="+", default=[1.0, 10.0], help="the robot's --speed values")
    args = parser.parse_args(argv)
    print(f"# .venv/bin/python reproduce/robot/link_latency.py --scenario {args.scenario} --round-trips "
          f"{args.round_trips} --seconds {args.seconds:g} --speeds {' '.join(f'{s:g}' for s in args.speeds)}")
    load = " ".join(f"{x:.1f}" for x in os.getloadavg())
    print(f"# loopback, ncs-des robot serve against an ncs_des.link client; {os.cpu_count()} CPUs, load average "
          f"{load} at the start (other work shares the machine: a busy one lengthens the tail)")
    rtt = round_trips(args.scenario, args.round_trips)
    print(f"round trip trial_start -> sensors (ms, {len(rtt)} of them, speed 1): p50 {percentile(rtt, 50):.3f}, "
          f"p99 {percentile(rtt, 99):.3f}, max {max(rtt):.3f}")
    print(f"{'speed':>6} {'robot s':>8} {'server CPU s':>12} {'per robot s':>12} {'client CPU s':>12} "
          f"{'per robot s':>12} {'bumps':>6} {'goals':>6}")
    for speed in args.speeds:
        robot_s, cpu, client, bumps, goals = driven(args.scenario, speed, args.seconds)
        print(f"{speed:>6g} {robot_s:>8.1f} {cpu:>12.3f} {cpu / robot_s:>12.4f} {client:>12.3f} "
              f"{client / robot_s:>12.4f} {bumps:>6} {goals:>6}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
