"""ncs-des's step rate against XCSF's, one core each, in alternating rounds: the speed targets' harness.

Usage: .venv/bin/python reproduce/bench/versus_xcsf.py [--checkout PATH] [--rounds 3] [--out FILE]
       (needs ``pip install -e '.[xcsf]'`` in this checkout; PATH needs its own .venv with ncs-des)

Each round measures, in an order that rotates from round to round:

  zcs       ncs-des bench, the ZCS-style NCS on Woods1 (``PATH/.venv/bin/ncs-des bench --trials N
            --population P --repeat 1``), a subprocess
  acc       the same bench with the accuracy-based NCS: ``--set`` for every [learner] and [params] key of
            scenarios/woods1-accuracy.toml (this checkout's file) but learner.population
  ternary   XCSF (PyPI ``xcsf``) on ncs-des's own Woods1 (``GridWorld``, as reproduce/xcsf/xcsf_woods1.py)
            with ternary conditions (1 bit per input, p_dontcare 0.33), integer actions, constant
            predictions and make_xcs's XCS settings, population P; in this process
  neural    XCSF with make_xcs's neural conditions (imported from reproduce/xcsf/xcsf_woods1.py)
  zcs-maze4, acc-maze4
            the two NCS benches on Maze4 (``--set world.map=reproduce/bench/maze4.txt``: ncs-des ships
            only the Woods1 map, so the map is this folder's file, Lanzi's Maze4 in ncs-des's format)
  startup-zcs, startup-acc
            ``bench --trials 1`` of each learner: the subprocess's CPU seconds outside the timed run
            (interpreter, imports, scenario checks, building the rule-base, any compilation)

Timing.  ncs-des: the steps and seconds the bench prints (wall time of the run itself), and the
subprocess's CPU time from resource.getrusage(RUSAGE_CHILDREN) before and after it; "CPU" rates divide
the steps by all of the subprocess's CPU, "net" rates the steps less startup-*'s by that CPU less
startup-*'s (medians over the rounds: startup and a first trial).  XCSF:
time.process_time and time.perf_counter around the trial loop (building XCSF, which fills its
population with random rules, is outside it).  Every process runs with one thread (OMP, OpenBLAS,
MKL, numba; XCSF's omp_num_threads = 1).  Wall rates suffer from whatever else the machine runs;
CPU rates less so.  Rounds alternate so that both sides see the same minutes.

Protocols differ, so the ratios compare a step's cost, not two equal experiments:
  * ncs-des bench: every trial a learning trial (no exploit phase), the GA on throughout; its steps
    are learning steps; starts from P random rules.
  * XCSF: its own multistep protocol (xcs_rl_exp in its C library, python/example_maze.py): an explore
    trial, then an exploit trial, in turn; all steps of both counted (as xcsf_woods1.py counts them).
    Explore trials pick a random action with probability p_explore = 0.5 and run the EA; exploit
    trials act greedily and still update the action sets' predictions, errors and fitnesses (XCSF's
    xcs_rl_update runs clset_update in both; only the EA waits for explore).  pop_init: XCSF also
    starts from P random rules.  Trials end at food or after 10,000 steps, as ncs-des's default.
  * XCSF's ternary condition reads each of the 16 inputs (0 or 1) as one bit.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ[_var] = "1"  # before numpy: one core each, for this process and its children

import argparse  # noqa: E402
import datetime  # noqa: E402
import json  # noqa: E402
import re  # noqa: E402
import resource  # noqa: E402
import shlex  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
import tomllib  # noqa: E402
from pathlib import Path  # noqa: E402

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
MAZE4 = HERE / "maze4.txt"
ACCURACY = REPO / "scenarios" / "woods1-accuracy.toml"
RUN_LINE = re.compile(r"run \d+: (\d+) steps in ([\d.]+) s = [\d,]+ steps/s(?:; after trial (\d+): ([\d,]+) steps/s)?")


# ---------------------------------------------------------------------------------------------- ncs-des


def accuracy_sets(scenario: Path = ACCURACY) -> list[str]:
    """``KEY=VALUE`` for every [learner] and [params] key of ``scenario`` but learner.population
    (the bench's --population gives it), values in TOML syntax."""
    data = tomllib.loads(scenario.read_text(encoding="utf-8"))
    out: list[str] = []

    def flat(prefix: str, value) -> None:
        if isinstance(value, dict):
            for k, v in value.items():
                flat(f"{prefix}.{k}", v)
        elif prefix != "learner.population":
            out.append(f"{prefix}={json.dumps(value)}")

    for section in ("learner", "params"):
        flat(section, data.get(section, {}))
    return out


def one_thread_env() -> dict:
    return {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
            "NUMBA_NUM_THREADS": "1"}  # fmt: skip


def ncs_executable(checkout: Path) -> Path:
    exe = Path(checkout) / ".venv" / "bin" / "ncs-des"
    if not exe.exists():
        raise SystemExit(f"{exe}: not found (make the checkout's venv: python3 -m venv .venv && "
                         ".venv/bin/pip install -e .)")  # fmt: skip
    return exe


def ncs_bench(checkout: Path, trials: int, population: int = 1000, seed: int = 1, sets=(), wait4: bool = False):
    """One ``ncs-des bench --repeat 1`` of ``checkout`` as a subprocess: a dict of steps, wall (the run's
    seconds as the bench prints them), steady (steps/s after the transient, or None), cpu (the
    subprocess's CPU seconds, all of it), elapsed (its wall seconds, all of it) and, with ``wait4``,
    maxrss (its peak resident set, bytes, from os.wait4's rusage of that child alone)."""
    cmd = [str(ncs_executable(checkout)), "bench", "--trials", str(trials), "--population", str(population),
           "--seed", str(seed), "--repeat", "1"]  # fmt: skip
    for item in sets:
        cmd += ["--set", item]
    with tempfile.TemporaryDirectory() as cwd, tempfile.TemporaryFile("w+") as errfile:
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        # cwd: an observer's files, if any, go there; stderr to a file, so reading stdout to its end cannot stall
        proc = subprocess.Popen(cmd, cwd=cwd, env=one_thread_env(), stdout=subprocess.PIPE, stderr=errfile,
                                text=True)  # fmt: skip
        out = proc.stdout.read()
        proc.stdout.close()
        maxrss = None
        if wait4:  # this child's own rusage (RUSAGE_CHILDREN's maxrss is the largest of all children)
            _, status, usage = os.wait4(proc.pid, 0)
            proc.returncode = os.waitstatus_to_exitcode(status)
            maxrss = usage.ru_maxrss * 1024  # KiB on Linux
        else:
            proc.wait()
        elapsed = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        errfile.seek(0)
        err = errfile.read()
    if proc.returncode != 0:
        raise RuntimeError(f"{shlex.join(cmd)}: status {proc.returncode}\n{err[-2000:]}")
    match = RUN_LINE.search(out)
    if match is None:
        raise RuntimeError(f"{shlex.join(cmd)}: no 'run 1: ... steps in ... s' line in\n{out[-2000:]}")
    cpu = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    steady = float(match.group(4).replace(",", "")) if match.group(4) else None
    return {"steps": int(match.group(1)), "wall": float(match.group(2)), "steady": steady, "cpu": cpu,
            "elapsed": elapsed, "maxrss": maxrss}  # fmt: skip


def checkout_commit(checkout: Path) -> str:
    def git(*args):
        return subprocess.run(["git", "-C", str(checkout), *args], capture_output=True, text=True).stdout.strip()

    commit = git("rev-parse", "--short", "HEAD") or "unknown commit"
    dirty = git("status", "--porcelain", "--untracked-files=no", "--", "ncs_des", "pyproject.toml")
    code = git("log", "-1", "--format=%h", "--", "ncs_des", "pyproject.toml")
    return commit + (f" (ncs_des/, pyproject.toml last changed at {code})" if code and code != commit else "") + (
        " with uncommitted changes to ncs_des/ or pyproject.toml" if dirty else "")


# ------------------------------------------------------------------------------------------------- XCSF


def _xcsf_woods1():
    sys.path.insert(0, str(REPO / "reproduce" / "xcsf"))
    import xcsf_woods1  # noqa: PLC0415 - a script's module, found by path

    return xcsf_woods1


def make_xcsf(kind: str, x_dim: int, n_actions: int, pop_size: int, seed: int):
    """XCSF with make_xcs's settings (reproduce/xcsf/xcsf_woods1.py: gamma 0.71, e0 1% of the reward, ...):
    ``neural`` its conditions as they are, ``ternary`` its conditions swapped for ternary ones (each input
    one bit, p_dontcare 0.33, as XCS in Woods1)."""
    xw = _xcsf_woods1()
    if kind == "neural":
        return xw.make_xcs(x_dim, n_actions, pop_size, 0.71, 10.0, seed)
    import xcsf

    params = xw.make_xcs(x_dim, n_actions, 1, 0.71, 10.0, seed).get_params()  # a population of 1: its settings
    params.pop("version", None)
    params["pop_size"] = pop_size
    params["condition"] = {"type": "ternary", "args": {"bits": 1, "p_dontcare": 0.33}}
    return xcsf.XCS(**params)


def xcsf_woods1(kind: str, trials: int, pop_size: int = 1000, seed: int = 1, world_map: str = "woods1",
                budget: int | None = None) -> dict:  # fmt: skip
    """XCSF's explore/exploit alternation on ncs-des's GridWorld for ``trials`` trials (explore first):
    a dict of steps (all, both kinds of trial), cpu and wall (process_time and perf_counter around the
    loop), exploit (mean steps of the last half of the exploit trials), macro and micro (population
    sizes at the end); ``budget``: stop after that many steps, even within a trial (a greedy exploit
    trial may circle until the 10,000-step limit), and return the trials begun as trials."""
    import numpy as np

    from ncs_des.worlds.grid import GridWorld
    from ncs_des.worlds.grid.maps import parse_map, read_map_text

    xw = _xcsf_woods1()
    max_steps = xw.MAX_STEPS
    text = read_map_text(world_map, None) if world_map == "woods1" else Path(world_map).read_text(encoding="utf-8")
    world = GridWorld(parse_map(text, world_map), 1000.0, rng=np.random.default_rng(seed))
    xcs = make_xcsf(kind, world.n_inputs, 8, pop_size, seed)
    steps, exploit, begun = 0, [], 0
    budget = budget if budget is not None else trials * max_steps
    c0, w0 = time.process_time(), time.perf_counter()
    for t in range(trials):
        if steps >= budget:
            break
        begun += 1
        explore = t % 2 == 0
        n, done = xw.xcsf_trial(xcs, world, explore, min(max_steps, budget - steps))
        steps += n
        if not explore and done:
            exploit.append(n)
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    late = exploit[len(exploit) // 2 :]
    return {"steps": steps, "trials": begun, "cpu": cpu, "wall": wall,
            "exploit": float(np.mean(late)) if late else float("nan"),
            "macro": xcs.pset_size(), "micro": xcs.pset_num()}  # fmt: skip


# ---------------------------------------------------------------------------------------------- harness


def fmt_range(values, digits: int = 0) -> str:
    """``median (min-max)`` of ``values``, or ``-``."""
    values = [v for v in values if v is not None]
    if not values:
        return "-"
    f = f"{{:,.{digits}f}}"
    med = f.format(statistics.median(values))
    if len(values) == 1:
        return med
    return f"{med} ({f.format(min(values))}-{f.format(max(values))})"


def rates(m: dict, startup: tuple[float, float] | None) -> dict:
    """Steps per second of measurement ``m``: wall, cpu, net (steps and cpu less ``startup``'s
    (steps, cpu); None: as cpu), steady."""
    out = {"wall": m["steps"] / m["wall"], "cpu": m["steps"] / m["cpu"], "steady": m.get("steady")}
    if startup is None:
        out["net"] = out["cpu"]
    else:
        net = m["cpu"] - startup[1]
        out["net"] = (m["steps"] - startup[0]) / net if net > 0 else None
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--checkout", type=Path, default=REPO,
                    help="the ncs-des checkout whose .venv/bin/ncs-des is timed (default: this one)")
    ap.add_argument("--rounds", type=int, default=3, help="alternating rounds (default 3)")
    ap.add_argument("--trials", type=int, default=4000, help="ncs-des bench trials on Woods1 (default 4000)")
    ap.add_argument("--ternary-trials", type=int, default=6000,
                    help="XCSF ternary's trials on Woods1, explore and exploit in turn (default 6000)")
    ap.add_argument("--neural-trials", type=int, default=2000,
                    help="XCSF neural's trials on Woods1, explore and exploit in turn (default 2000)")
    ap.add_argument("--xcsf-max-steps", type=int, default=60_000,
                    help="stop an XCSF run after this many steps, even within a trial (default 60000)")  # fmt: skip
    ap.add_argument("--maze-trials", type=int, default=1500, help="ncs-des bench trials on Maze4 (default 1500)")
    ap.add_argument("--population", type=int, default=1000, help="rules, both systems (default 1000)")
    ap.add_argument("--seed", type=int, default=1, help="seed of round 1; round r uses seed + r - 1 (default 1)")
    ap.add_argument("--only", default="zcs,acc,ternary,neural,zcs-maze4,acc-maze4",
                    help="comma-separated measures (default all: zcs,acc,ternary,neural,zcs-maze4,acc-maze4)")
    ap.add_argument("--out", type=Path, help="write the table here too (with the command and date on top)")
    args = ap.parse_args(argv)
    if args.rounds < 1:
        ap.error("--rounds: at least 1")
    known = ("zcs", "acc", "ternary", "neural", "zcs-maze4", "acc-maze4")
    only = [m.strip() for m in args.only.split(",") if m.strip()]
    if unknown := [m for m in only if m not in known]:
        ap.error(f"--only: unknown {unknown}; choose from {', '.join(known)}")
    checkout = args.checkout.resolve()
    ncs_executable(checkout)
    acc = accuracy_sets()
    maze = [f"world.map={MAZE4}"]
    p = args.population
    jobs = {
        "zcs": lambda s: ncs_bench(checkout, args.trials, p, s),
        "acc": lambda s: ncs_bench(checkout, args.trials, p, s, acc),
        "ternary": lambda s: xcsf_woods1("ternary", args.ternary_trials, p, s, budget=args.xcsf_max_steps),
        "neural": lambda s: xcsf_woods1("neural", args.neural_trials, p, s, budget=args.xcsf_max_steps),
        "zcs-maze4": lambda s: ncs_bench(checkout, args.maze_trials, p, s, maze),
        "acc-maze4": lambda s: ncs_bench(checkout, args.maze_trials, p, s, [*acc, *maze]),
        "startup-zcs": lambda s: ncs_bench(checkout, 1, p, s),
        "startup-acc": lambda s: ncs_bench(checkout, 1, p, s, acc),
    }
    order = list(only)
    if any(m in order for m in ("zcs", "zcs-maze4")):
        order.append("startup-zcs")
    if any(m in order for m in ("acc", "acc-maze4")):
        order.append("startup-acc")
    load0 = os.getloadavg()
    started = datetime.datetime.now(datetime.UTC)
    results: list[dict] = []
    for r in range(args.rounds):
        seed = args.seed + r
        shift = r % len(order)
        row = {}
        for name in order[shift:] + order[:shift]:
            t = time.perf_counter()
            row[name] = jobs[name](seed)
            print(f"round {r + 1}, {name}: {row[name]['steps']:,} steps, {time.perf_counter() - t:.1f} s",
                  file=sys.stderr, flush=True)  # fmt: skip
        results.append(row)
    load1 = os.getloadavg()
    text = report(args, checkout, results, only, started, load0, load1)
    print(text, end="")
    if args.out:
        args.out.write_text(text, encoding="utf-8")


def report(args, checkout: Path, results: list[dict], only: list[str], started, load0, load1) -> str:
    from importlib import metadata

    def startup(name):  # the median over rounds: one `bench --trials 1` is as noisy as the runs
        key = "startup-acc" if name.startswith("acc") else "startup-zcs"
        if key not in results[0]:
            return None
        return tuple(statistics.median(row[key][k] for row in results) for k in ("steps", "cpu"))

    per = {name: [rates(row[name], startup(name) if name not in ("ternary", "neural") else None)
                  for row in results] for name in only}  # fmt: skip
    argv = shlex.join(sys.argv[1:])
    lines = [
        f"# .venv/bin/python reproduce/bench/versus_xcsf.py {argv}".rstrip(),
        f"# {started:%Y-%m-%d %H:%M} UTC; ncs-des checkout {checkout} at {checkout_commit(checkout)}; harness at "
        f"{checkout_commit(REPO)}; xcsf {metadata.version('xcsf')} (get_params: "
        f"{make_xcsf('ternary', 16, 8, 1, 1).get_params().get('version', '?')}); {os.cpu_count()} cores, load "
        f"average {load0[0]:.1f} before, {load1[0]:.1f} after",
        f"# {args.rounds} rounds, P = {args.population}; ncs-des bench --trials {args.trials} (Woods1), "
        f"--trials {args.maze_trials} (Maze4), --repeat 1; XCSF {args.ternary_trials} (ternary) and "
        f"{args.neural_trials} (neural) trials, explore and exploit in turn, at most {args.xcsf_max_steps:,} steps",
        "# steps/s: median (min-max) over rounds. wall: ncs-des as its bench prints it (the run alone), XCSF the",
        "# loop's perf_counter; CPU: ncs-des the subprocess's whole CPU time (getrusage RUSAGE_CHILDREN), XCSF the",
        "# loop's process_time; net: ncs-des steps and CPU less the median steps and CPU of `bench --trials 1`",
        "# (startup and a trial; rough when the startup is a large share of the run: it varies by tenths of a",
        "# second), XCSF as CPU.",
        "",
    ]
    names = {"zcs": "ncs-des ZCS-style NCS, Woods1 (bench)", "acc": "ncs-des accuracy-based NCS, Woods1 (bench --set)",
             "ternary": "XCSF ternary, Woods1", "neural": "XCSF neural, Woods1",
             "zcs-maze4": "ncs-des ZCS-style NCS, Maze4", "acc-maze4": "ncs-des accuracy-based NCS, Maze4"}  # fmt: skip
    lines.append("| measure | steps per run | wall steps/s | CPU steps/s | net CPU steps/s | after the transient, "
                 "wall | XCSF: exploit steps (last half), macro/micro rules |")
    lines.append("|---|---|---|---|---|---|---|")
    for name in only:
        ms = [row[name] for row in results]
        extra = "-"
        if name in ("ternary", "neural"):
            extra = (f"{fmt_range([m['exploit'] for m in ms], 2)}; "
                     + ", ".join(f"{m['macro']}/{m['micro']}" for m in ms))  # fmt: skip
        lines.append(f"| {names[name]} | {fmt_range([m['steps'] for m in ms])} | "
                     f"{fmt_range([x['wall'] for x in per[name]])} | {fmt_range([x['cpu'] for x in per[name]])} | "
                     f"{fmt_range([x['net'] for x in per[name]])} | {fmt_range([x['steady'] for x in per[name]])} | "
                     f"{extra} |")  # fmt: skip
    for key in ("startup-zcs", "startup-acc"):
        if key in results[0]:
            lines.append(f"| (startup: `bench --trials 1`, {key[8:]}) | - | - | CPU "
                         f"{fmt_range([row[key]['cpu'] for row in results], 2)} s | - | - | - |")
    ratios = [("zcs", "ternary", "ZCS-style NCS / XCSF ternary, Woods1", ">= 5"),
              ("zcs", "neural", "ZCS-style NCS / XCSF neural, Woods1", ">= 10"),
              ("acc", "neural", "accuracy-based NCS / XCSF neural, Woods1", ">= 5"),
              ("acc-maze4", "zcs-maze4", "accuracy-based / ZCS-style NCS, per step, Maze4", ">= 0.5"),
              ("acc", "zcs", "accuracy-based / ZCS-style NCS, per step, Woods1", "-")]  # fmt: skip
    lines += ["", "Ratios of steps/s, paired round by round: median (min-max) over rounds.", "",
              "| ratio | wall | CPU | net CPU | target |", "|---|---|---|---|---|"]  # fmt: skip
    for a, b, label, target in ratios:
        if a in only and b in only:
            cols = []
            for kind in ("wall", "cpu", "net"):
                vals = [x[kind] / y[kind] if x[kind] and y[kind] else None for x, y in zip(per[a], per[b], strict=True)]
                cols.append(fmt_range(vals, 2))
            lines.append(f"| {label} | {' | '.join(cols)} | {target} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    main()
