"""Steps per CPU-second against rule count, ncs-des against XCSF, and memory per rule; a log-log figure.

Usage: .venv/bin/python reproduce/bench/scaling.py [--checkout PATH] [--sizes 100,1000,10000,100000]
           [--out FILE] [-o docs/figures/bench-scaling.png]

At each size P, one after the other, each in its own subprocess (one thread):
  * ncs-des bench (the ZCS-style NCS on Woods1): ``PATH/.venv/bin/ncs-des bench --population P --trials T
    --repeat 1``, T from --ncs-trials (fewer at large P, so that a point takes at most a minute or two),
    and ``bench --trials 1`` at P, the startup (imports, checks, building P rules, and the first trial,
    the same trial as the long run's with the same seed): the net rate is the steps of trials 2..T over
    the CPU seconds of the difference;
  * XCSF ternary and XCSF neural on the same Woods1 (reproduce/bench/versus_xcsf.py's xcsf_woods1: its
    explore/exploit alternation, make_xcs's settings, pop_size P), CPU time of the trial loop, for a
    number of steps (--ternary-steps, --neural-steps: fewer at large P), the last trial cut short there.
The figure plots steps per CPU-second (ncs-des: net of its startup) against P, log-log, with a line of
slope -1 (a step's cost proportional to the rule count) through ncs-des's point at the second size.
The table also gives wall rates (ncs-des: the run as its bench prints it) and, where the bench prints
it (runs of more than 1,000 trials), the rate after its transient; ncs-des's whole-run rate at few
trials is the transient's rate, [M] still large (random MLP rules match 8 inputs in 9).

Memory per rule: ncs-des's rule-base arrays (the nbytes of the arrays a Population owns, divided by P;
and of every array the learner holds with a dimension of length P, e.g. the match cache) from the
checkout's own python; and, for both systems, differences of peak resident set size (ru_maxrss of
each subprocess, os.wait4) between sizes, divided by the difference in P.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ[_var] = "1"  # before numpy: one core each

import argparse  # noqa: E402
import datetime  # noqa: E402
import json  # noqa: E402
import shlex  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import versus_xcsf as vx  # noqa: E402

REPO = vx.REPO

#: run in the checkout's python: the bytes per rule of the rule-base's arrays, as JSON
NBYTES = r"""
import json, sys
import numpy as np
from ncs_des.runs.bench import woods1
from ncs_des.runs.build import build_run
P = int(sys.argv[1])
learner = build_run(woods1(1, P, 1), 0).learner
pop = learner.pop
own = {k: v.nbytes for k, v in vars(pop).items() if isinstance(v, np.ndarray) and v.base is None}
seen, per_rule = set(), {}
def walk(obj, name, depth):
    if id(obj) in seen or depth > 4:
        return
    seen.add(id(obj))
    if isinstance(obj, np.ndarray):
        if obj.base is None and P in obj.shape:
            per_rule[name] = obj.nbytes
        return
    items = vars(obj).items() if hasattr(obj, "__dict__") else (obj.items() if isinstance(obj, dict) else ())
    for k, v in items:
        walk(v, f"{name}.{k}", depth + 1)
walk(learner, "learner", 0)
print(json.dumps({"population": own, "learner": per_rule}))
"""


def xcsf_point(kind: str, pop_size: int, steps: int, seed: int) -> dict:
    """One XCSF point of ``steps`` steps in a subprocess of this script: its result and its own peak RSS (bytes)."""
    cmd = [sys.executable, str(Path(__file__).resolve()), "--xcsf-point", kind, str(pop_size), str(steps), str(seed)]
    proc = subprocess.Popen(cmd, env=vx.one_thread_env(), stdout=subprocess.PIPE, text=True)
    out = proc.stdout.read()
    proc.stdout.close()
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise RuntimeError(f"{shlex.join(cmd)}: status {proc.returncode}")
    return {**json.loads(out.strip().splitlines()[-1]), "maxrss": usage.ru_maxrss * 1024}


def ncs_nbytes(checkout: Path, pop_size: int) -> dict | None:
    proc = subprocess.run([str(checkout / ".venv" / "bin" / "python"), "-c", NBYTES, str(pop_size)],
                          capture_output=True, text=True, env=vx.one_thread_env())  # fmt: skip
    if proc.returncode != 0:
        print(f"rule-base bytes: the checkout's python failed:\n{proc.stderr[-1500:]}", file=sys.stderr)
        return None
    return json.loads(proc.stdout.strip().splitlines()[-1])


def ints(text: str) -> list[int]:
    return [int(x.replace("_", "")) for x in text.split(",") if x.strip()]


def per_rule_rss(sizes, points, key) -> list[str]:
    """RSS differences between successive sizes, bytes per rule."""
    out = []
    for (a, pa), (b, pb) in zip(zip(sizes, points, strict=True), list(zip(sizes, points, strict=True))[1:],
                                strict=False):  # fmt: skip
        ra, rb = pa[key]["maxrss"], pb[key]["maxrss"]
        out.append(f"{a:,}->{b:,}: {(rb - ra) / (b - a):,.0f}")
    return out


def plot(sizes, points, path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 5), dpi=130)
    series = [("zcs", "ncs-des bench, ZCS-style NCS (CPU, net of startup)", "o-", "C0"),
              ("ternary", "XCSF, ternary conditions (CPU)", "s-", "C1"),
              ("neural", "XCSF, neural conditions (CPU)", "^-", "C2")]  # fmt: skip
    for key, label, style, color in series:
        ys = [p[key]["rate_net"] for p in points]
        ax.plot(sizes, ys, style, color=color, label=label)
    ref_at = 1 if len(sizes) > 1 else 0
    anchor = points[ref_at]["zcs"]["rate_net"]
    xs = [sizes[0], sizes[-1]]
    ax.plot(xs, [anchor * sizes[ref_at] / x for x in xs], "--", color="grey",
            label="slope -1: a step's cost proportional to the rules")  # fmt: skip
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("rules (population size P)")
    ax.set_ylabel("environment steps per CPU-second (one core)")
    ax.set_title(title, fontsize=10)
    ax.grid(True, which="both", linestyle=":", linewidth=0.6)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--checkout", type=Path, default=REPO,
                    help="the ncs-des checkout whose .venv/bin/ncs-des is timed (default: this one)")  # fmt: skip
    ap.add_argument("--sizes", default="100,1000,10000,100000", help="rule counts (default 100,1000,10000,100000)")
    ap.add_argument("--ncs-trials", default="4000,4000,600,60",
                    help="ncs-des bench trials at each size (default 4000,4000,600,60)")  # fmt: skip
    ap.add_argument("--ternary-steps", default="50000,30000,5000,1500",
                    help="XCSF ternary's steps at each size (default 50000,30000,5000,1500)")  # fmt: skip
    ap.add_argument("--neural-steps", default="20000,10000,1000,400",
                    help="XCSF neural's steps at each size (default 20000,10000,1000,400)")  # fmt: skip
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", type=Path, help="write the table here too (with the command and date on top)")
    ap.add_argument("-o", "--figure", type=Path, help="the log-log figure (e.g. docs/figures/bench-scaling.png)")
    ap.add_argument("--xcsf-point", nargs=4, metavar=("KIND", "P", "STEPS", "SEED"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.xcsf_point:
        kind, p, steps, seed = args.xcsf_point
        print(json.dumps(vx.xcsf_woods1(kind, 10**9, int(p), int(seed), budget=int(steps))))
        return
    sizes = ints(args.sizes)
    option = {"ncs": "ncs_trials", "ternary": "ternary_steps", "neural": "neural_steps"}
    trials = {k: ints(getattr(args, opt)) for k, opt in option.items()}
    for k, v in trials.items():
        if len(v) != len(sizes):
            ap.error(f"--{option[k].replace('_', '-')}: {len(v)} values for {len(sizes)} sizes")
    checkout = args.checkout.resolve()
    vx.ncs_executable(checkout)
    started = datetime.datetime.now(datetime.UTC)
    load0 = os.getloadavg()
    points = []
    for i, p in enumerate(sizes):
        t = time.perf_counter()
        point = {}
        start = vx.ncs_bench(checkout, 1, p, args.seed, wait4=True)
        run = vx.ncs_bench(checkout, trials["ncs"][i], p, args.seed, wait4=True)
        # trials 2..T: the startup run (same seed and P) is the run's first trial, so the difference is exact
        net, net_steps = run["cpu"] - start["cpu"], run["steps"] - start["steps"]
        point["zcs"] = {**run, "trials": trials["ncs"][i], "startup": start["cpu"],
                        "rate_wall": run["steps"] / run["wall"], "rate_cpu": run["steps"] / run["cpu"],
                        "rate_net": net_steps / net if net > 0 else float("nan")}  # fmt: skip
        for kind in ("ternary", "neural"):
            r = xcsf_point(kind, p, trials[kind][i], args.seed)
            point[kind] = {**r, "rate_wall": r["steps"] / r["wall"],
                           "rate_cpu": r["steps"] / r["cpu"], "rate_net": r["steps"] / r["cpu"]}  # fmt: skip
        point["nbytes"] = ncs_nbytes(checkout, p)
        points.append(point)
        print(f"P={p:,}: {time.perf_counter() - t:.0f} s", file=sys.stderr, flush=True)
    load1 = os.getloadavg()
    text = report(args, checkout, sizes, points, started, load0, load1)
    print(text, end="")
    if args.out:
        args.out.write_text(text, encoding="utf-8")
    if args.figure:
        plot(sizes, points, args.figure,
             f"Woods1, one core, {started:%Y-%m-%d}: ncs-des bench against XCSF (PyPI xcsf)\n"
             f"ncs-des at {vx.checkout_commit(checkout)}")  # fmt: skip


def report(args, checkout, sizes, points, started, load0, load1) -> str:
    from importlib import metadata

    lines = [
        f"# .venv/bin/python reproduce/bench/scaling.py {shlex.join(sys.argv[1:])}".rstrip(),
        f"# {started:%Y-%m-%d %H:%M} UTC; ncs-des checkout {checkout} at {vx.checkout_commit(checkout)}; harness at "
        f"{vx.checkout_commit(REPO)}; xcsf {metadata.version('xcsf')}; {os.cpu_count()} cores, load average "
        f"{load0[0]:.1f} before, {load1[0]:.1f} after",
        "# steps/s on Woods1, one core. CPU: ncs-des the bench subprocess's CPU time; net: its steps and CPU less",
        "# those of `bench --trials 1` at the same P and seed (startup and trial 1); XCSF the trial loop's",
        "# process_time. wall: ncs-des the run as the bench prints it, XCSF the loop's perf_counter. One",
        "# measurement per point; XCSF trials: those begun (the last one cut short at the step budget).",
        f"# ncs-des bench --trials {args.ncs_trials}; XCSF ternary steps {args.ternary_steps}, "
        f"neural {args.neural_steps}",
        "",
        "| rules P | system | trials | steps | steps/trial | wall steps/s | CPU steps/s | net CPU steps/s | "
        "after the transient, wall | peak RSS, MB |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    names = {"zcs": "ncs-des ZCS-style NCS", "ternary": "XCSF ternary", "neural": "XCSF neural"}
    for p, point in zip(sizes, points, strict=True):
        for key, name in names.items():
            m = point[key]
            steady = f"{m['steady']:,.0f}" if m.get("steady") else "-"
            lines.append(f"| {p:,} | {name} | {m['trials']:,} | {m['steps']:,} | {m['steps'] / m['trials']:.1f} | "
                         f"{m['rate_wall']:,.0f} | {m['rate_cpu']:,.0f} | {m['rate_net']:,.0f} | {steady} | "
                         f"{m['maxrss'] / 1e6:,.0f} |")  # fmt: skip
    lines += ["", "Cost of a step relative to the smallest size (net CPU; 1 = flat, P/P0 = proportional to the rules):",
              ""]  # fmt: skip
    for key, name in names.items():
        base = points[0][key]["rate_net"]
        lines.append(f"- {name}: " + ", ".join(f"P={p:,}: {base / pt[key]['rate_net']:,.1f}x"
                                                for p, pt in zip(sizes, points, strict=True)))  # fmt: skip
    lines += ["", "Memory per rule, bytes:", ""]
    for p, point in zip(sizes, points, strict=True):
        nb = point["nbytes"]
        if nb is None:
            lines.append(f"- P={p:,}: ncs-des rule-base arrays: (the checkout's build_run failed)")
            continue
        pop_b, all_b = sum(nb["population"].values()), sum(nb["learner"].values())
        detail = ", ".join(f"{k.removeprefix('learner.')} {v / p:,.0f}" for k, v in nb["learner"].items())
        lines.append(f"- P={p:,}: ncs-des Population's own arrays {pop_b / p:,.0f}; every learner array with a "
                     f"dimension of P {all_b / p:,.0f} ({detail})")  # fmt: skip
    for key, name in names.items():
        lines.append(f"- {name}, peak RSS difference per added rule: " + "; ".join(per_rule_rss(sizes, points, key)))
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    main()
