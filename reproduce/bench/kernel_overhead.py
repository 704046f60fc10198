"""The trial loop's own cost per step: Woods1 with a no-op agent that picks random
moves, 4,000 trials, best of 5.  Runs on this checkout ("new") or on a checkout
from before the one trial loop ("old", kernel/process.py, before f5884ad: run
this file with that checkout's .venv, from its root).
Usage: python reproduce/bench/kernel_overhead.py new|old   (from the checkout's root)
"""
import argparse
import importlib.util
import sys
import time

import numpy as np

ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
ap.add_argument("which", choices=["new", "old"], help="new: this checkout's trial loop; old: kernel/process.py's")
new = ap.parse_args().which == "new"
if not new and importlib.util.find_spec("ncs_des.kernel.process") is None:
    sys.exit("kernel_overhead.py: old: this ncs_des has no kernel/process.py; "
             "run it with a checkout from before f5884ad (its .venv, from its root)")
if new:
    from ncs_des.kernel.outcomes import StepContext
    from ncs_des.kernel.simulation import Observers, simulate
    from ncs_des.worlds.grid import MAPS_DIR, GridWorld, parse_map
else:
    from ncs_des.kernel.events import StepContext
    from ncs_des.kernel.simulation import simulate
    from ncs_des.worlds.grid import MAPS_DIR, GridWorld, parse_map
grid = parse_map((MAPS_DIR / "woods1.txt").read_text())
E = np.empty(0, dtype=np.int64)
class Pop:
    traits = np.zeros((4, 10))
    size = 10
    hidden = np.ones(10, dtype=np.int64)
    hidden_max = 4
    hidden_levels = np.arange(5)
class Agent:
    covers = ga_events = 0
    ga_enabled = True
    pop = Pop()
    def __init__(self): self.rng = np.random.default_rng(0)
    def decide(self, x, explore, trial, t):
        c = StepContext(x, explore, 0, trial, t)
        c.match = c.action_set = E
        c.action = int(self.rng.integers(8))
        return c
    def learn(self, ctx, outcome): ctx.outcome = outcome
    def end_trial(self, ctx): pass
    def trial_fields(self): return {}
class Run:
    trials = 4000
    exploit_trials = 0
    max_steps_per_trial = 10000
class Hooks:
    def ncs_change(self, **kw): pass
    def __getattr__(self, n): raise AttributeError
rec = []
def te(learner, record): rec.append(record["steps"])
best = 1e9
for _rep in range(5):
    w = GridWorld(grid, rng=np.random.default_rng(1))
    a = Agent()
    rec.clear()
    t = time.perf_counter()
    if new:
        env = simulate(w, a, Run, (), Observers(trial_end=te))
    else:
        import ncs_des.kernel.process as P
        orig = P.observer_caller
        P.observer_caller = lambda hooks, name: te
        env = simulate(w, a, Run, [], Hooks())
    dt = time.perf_counter() - t
    best = min(best, dt / env.now * 1e6)
print(sys.argv[1], f"{best:.3f} us/step", env.now)
