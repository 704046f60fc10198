"""A tuning study's best settings against the shipped ones, on seeds the study never ran.

Usage: python reproduce/tune/fresh_seeds.py TUNE_DIR SCENARIO OUT_DIR [--seeds 101 102 ...] [--runs R] [--jobs J]
       [--trial N ...] [--set KEY=VALUE ...]

Takes the best complete trial of TUNE_DIR (``ncs-des summary TUNE_DIR``), or the trials
``--trial`` names (or, with ``--set``, those values: e.g. the tuned ones rounded), and runs
SCENARIO twice per seed with ``ncs-des run``: as shipped, and with only the
trial's searched keys set (the study's ``[set]``, e.g. a shorter run to tune
cheaply, is left out, so both run at the scenario's own length).  Then it pools
every run of each setting and compares them on the study's objective and the
other per-run figures with ``ncs_des.analysis.compare`` (medians, bootstrap 95%
intervals, two-sided Mann-Whitney U, Vargha-Delaney A against the shipped runs).
Histories go to OUT_DIR (``shipped-seedS.h5``, ``best-seedS.h5``); an existing one is kept.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

from ncs_des.analysis.compare import compare
from ncs_des.analysis.summary import per_run
from ncs_des.studies.tune import ALIASES
from ncs_des.studies.tune_table import ranked


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("tune_dir")
    p.add_argument("scenario")
    p.add_argument("out_dir")
    p.add_argument("--seeds", type=int, nargs="+", default=[101, 102, 103, 104, 105])
    p.add_argument("--runs", type=int, default=2, help="runs per seed (default 2)")
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--trial", type=int, nargs="+", help="these complete trials instead of the best (each its group)")
    p.add_argument("--set", dest="sets", action="append", metavar="KEY=VALUE",
                   help="instead of a trial, these settings (the group 'set'; repeatable)")
    args = p.parse_args()
    data, best = ranked(args.tune_dir)
    if not best:
        sys.exit(f"{args.tune_dir}: no complete trial")
    chosen = [best[0]] if not args.trial else [t for n in args.trial for t in best if t["trial"] == n]
    if len(chosen) != len(args.trial or [0]):
        sys.exit(f"--trial: not all of {args.trial} are complete trials of {args.tune_dir}")
    searched = list(data["search"])
    settings = {("best" if not args.trial else f"trial{t['trial']}"): [o for o in t["overrides"]
                                                                       if o.split("=", 1)[0] in searched]
                for t in chosen}  # fmt: skip
    if args.sets:
        chosen, settings = [{"trial": "-", "value": float("nan")}], {"set": list(args.sets)}
    out = Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ncs = [sys.executable, "-m", "ncs_des"]
    print(f"# {' '.join(sys.argv)}")
    for t, (name, sets) in zip(chosen, settings.items(), strict=True):
        print(f"# {name}: trial {t['trial']} of {args.tune_dir} (objective {t['value']:.6g}): {' '.join(sets)}")
    print(f"# seeds {args.seeds}, {args.runs} runs each, the scenario's own run length")
    groups: dict[str, list[dict]] = {"shipped": [], **{name: [] for name in settings}}
    for seed in args.seeds:
        for name, extra in [("shipped", []), *settings.items()]:
            history = out / f"{name}-seed{seed}.h5"
            if not history.is_file():
                cmd = [*ncs, "run", args.scenario, "-o", str(history), "--runs", str(args.runs), "--jobs",
                       str(args.jobs), "--no-progress", "--set", f"run.seed={seed}",
                       *(w for s in extra for w in ("--set", s))]
                subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
            groups[name] += per_run(history)
    metric = data["objective"]["metric"]
    figures = [ALIASES.get(metric, metric)] + [k for k in groups["shipped"][0] if k != ALIASES.get(metric, metric)]
    for figure in figures:
        rows = compare([(name, [r.get(figure, float("nan")) for r in runs]) for name, runs in groups.items()])
        print(f"\n{figure}" + (" (the objective)" if figure == ALIASES.get(metric, metric) else ""))
        for r in rows:
            values = " ".join(f"{v:.4g}" for v in r.values)
            print(f"  {r.group:8s} runs {len(r.values):2d}  median {r.median:.4g} [{r.low:.4g}, {r.high:.4g}]  "
                  f"U {r.u:.4g}  p {r.p:.3g}  A {r.a:.3f}  values {values}")
    print("\n" + json.dumps({name: {"trial": t["trial"], "set": sets}
                             for t, (name, sets) in zip(chosen, settings.items(), strict=True)}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
