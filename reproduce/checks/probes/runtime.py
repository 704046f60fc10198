"""A world's and a plugin's outputs checked as they run (issue 25 §3): third-party worlds and plugins that break their contract.

``cases(folder)`` writes a package, ``acme-probe`` 1.0, as an installed
distribution (a module and its ``.dist-info`` with entry points) into
``folder/site``, and runs it through ``ncs-des run`` with ``PYTHONPATH``
pointing there: world kinds that misbehave after 150 moves (past
``validate``'s short check: a NaN or infinite reward, a zero duration, a NaN,
int64, 14-wide or list observation, an event that is not a SimPy event), action selections
returning -1, ``n_actions``, 0.5 or None, parents and deletion rows out of
range or of the wrong size, a continuation stage returning a string; and
``validate`` of a world kind broken from its first move.  Each must be one
clean line (status 1 for a run, 2 for ``validate``).
"""  # noqa: E501 - the first line is the probe's category in bad_input_probe.py's table

from __future__ import annotations

import textwrap
from pathlib import Path

MODULE = textwrap.dedent(
    '''
    import math
    from typing import Literal

    import numpy as np

    from ncs_des.kernel.events import Cause, Outcome
    from ncs_des.plugins import hookimpl
    from ncs_des.worlds.grid import GridWorld
    from ncs_des.worlds.grid.config import GridConfig

    AFTER = 150


    def _world(name, spoil_perform=None, spoil_observe=None):
        class Config(GridConfig):
            kind: Literal[name]

        class Probe(GridWorld):
            moves = 0

            def perform(self, env, action):
                self.moves += 1
                if spoil_perform is not None and self.moves >= AFTER:
                    return spoil_perform(env)
                return super().perform(env, action)

            def observe(self):
                x = super().observe()
                return spoil_observe(x) if spoil_observe is not None and self.moves >= AFTER else x

        Probe.kind, Probe.Config = name, Config
        Probe.__name__ = Probe.__qualname__ = name  # the module attribute it is bound to: it pickles
        return Probe


    nan_reward = _world("nan_reward", lambda env: env.timeout(1, value=Outcome(math.nan, False, 1, Cause.ACTION_END)))
    inf_reward = _world("inf_reward", lambda env: env.timeout(1, value=Outcome(math.inf, False, 1, Cause.ACTION_END)))
    zero_duration = _world("zero_duration", lambda env: env.timeout(0, value=Outcome(0.0, False, 0, Cause.ACTION_END)))
    not_an_event = _world("not_an_event", lambda env: Outcome(0.0, False, 1, Cause.ACTION_END))
    nan_observation = _world("nan_observation", spoil_observe=lambda x: x * np.nan)
    int_observation = _world("int_observation", spoil_observe=lambda x: x.astype(np.int64))
    short_observation = _world("short_observation", spoil_observe=lambda x: x[:14])
    list_observation = _world("list_observation", spoil_observe=lambda x: list(x))
    broken_at_once = _world("broken_at_once",
                            lambda env: env.timeout(1, value=Outcome(math.nan, False, 1, Cause.ACTION_END)))
    broken_at_once.perform = lambda self, env, action: env.timeout(
        1, value=Outcome(math.nan, False, 1, Cause.ACTION_END))


    def _selection(name, value):
        class Select:
            @hookimpl
            def ncs_select_action(self, learner, ctx):
                return value

        Select.name = name
        return Select


    minus_one = _selection("minus_one", -1)
    n_actions = _selection("n_actions", 8)
    half = _selection("half", 0.5)
    nothing = _selection("nothing", None)


    class strays:
        name = "strays"

        @hookimpl
        def ncs_select_parents(self, learner, n):
            return np.arange(n) + learner.pop.size


    class negative_parents:
        name = "negative_parents"

        @hookimpl
        def ncs_select_parents(self, learner, n):
            return -np.ones(n, dtype=np.int64)


    class short_deletion:
        name = "short_deletion"

        @hookimpl
        def ncs_select_deletion(self, learner, n, incoming):
            return np.zeros(n - 1, dtype=np.int64)


    class float_deletion:
        name = "float_deletion"

        @hookimpl
        def ncs_select_deletion(self, learner, n, incoming):
            return np.zeros(n)


    class wordy_continue:
        name = "wordy_continue"

        @hookimpl
        def ncs_continue(self, learner, ctx, x):
            return "yes"
    '''
)

WORLDS = ["nan_reward", "inf_reward", "zero_duration", "not_an_event", "nan_observation", "int_observation",
          "short_observation", "list_observation", "broken_at_once"]  # fmt: skip
PLUGINS = {"minus_one": "select_action", "n_actions": "select_action", "half": "select_action",
           "nothing": "select_action", "strays": "select_parents", "negative_parents": "select_parents",
           "short_deletion": "delete", "float_deletion": "delete", "wordy_continue": "continuation"}  # fmt: skip

GRID = """\
[world]
kind = "{kind}"
map = "woods1"
[learner]
population = 200
[learner.plugins]
{plugins}
[run]
trials = 40
exploit_trials = 0
runs = 1
seed = 3
max_steps_per_trial = 100
"""

ARENA = Path(__file__).resolve().parents[3] / "scenarios" / "phototaxis.toml"


def _install(site: Path) -> None:
    site.mkdir(parents=True, exist_ok=True)
    (site / "acme_probe.py").write_text(MODULE, encoding="utf-8")
    info = site / "acme_probe-1.0.dist-info"
    info.mkdir(exist_ok=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: acme-probe\nVersion: 1.0\n", encoding="utf-8")
    lines = ["[ncs_des.worlds]", *(f"{k} = acme_probe:{k}" for k in WORLDS), "", "[ncs_des.plugins]",
             *(f"{k} = acme_probe:{k}" for k in PLUGINS), ""]  # fmt: skip
    (info / "entry_points.txt").write_text("\n".join(lines), encoding="utf-8")


def cases(folder) -> list:
    folder = Path(folder)
    site = folder / "site"
    _install(site)
    env = {"PYTHONPATH": str(site)}
    found = []
    for kind in WORLDS:
        path = folder / f"{kind}.toml"
        path.write_text(GRID.format(kind=kind, plugins=""), encoding="utf-8")
        command = "validate" if kind == "broken_at_once" else "run"
        extra = [] if command == "validate" else ["-o", f"{kind}.h5", "--no-progress"]
        found.append((f"runtime: world {kind} ({command})", [command, path.name, *extra], folder, env))
    for name, stage in PLUGINS.items():
        out = ["-o", f"{name}.h5", "--no-progress"]
        if stage == "continuation":  # an arena scenario: the stage is asked at sensor samples
            argv = ["run", str(ARENA), "--set", f'learner.plugins.continuation="{name}"', "--set", "run.trials=1", *out]
        else:
            path = folder / f"{name}.toml"
            path.write_text(GRID.format(kind="grid", plugins=f'{stage} = "{name}"'), encoding="utf-8")
            argv = ["run", path.name, *out]
        found.append((f"runtime: plugin {name} ({stage})", argv, folder, env))
    return found
