"""Plugin parameters and names; sizes that run away, physics that breaks (issue 25, sections 4 and 6).

Each case is a CLI call that must be refused in one line with status 2 before
anything is written, except the shadowed default, which must be accepted
(status 0) with a one-line note.  A plugin package is written into the
folder (a module and its ``.dist-info``) and put on ``PYTHONPATH``.
"""

from __future__ import annotations

from pathlib import Path

REPO = Path(__file__).resolve().parents[3]
SCENARIOS = REPO / "scenarios"

PLUGINS = '''
from pydantic import BaseModel, Field
from ncs_des.plugins import Plugin, hookimpl

class Loose(Plugin):
    name = "loose"

    class Params(BaseModel):  # README's example: a plain BaseModel
        epsilon: float = Field(0.1, ge=0, le=1)

    @hookimpl
    def ncs_select_action(self, learner, ctx):
        return 0

class Shadow(Plugin):
    name = "roulette"

    @hookimpl
    def ncs_select_action(self, learner, ctx):
        return 0
'''


def _package(site: Path) -> None:
    site.mkdir()
    (site / "probe_plugins.py").write_text(PLUGINS, encoding="utf-8")
    info = site / "probe_plugins-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: probe-plugins\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[ncs_des.plugins]\nloose = "
                                           "probe_plugins:Loose\nroulette = probe_plugins:Shadow\n")


def _study(folder: Path, name: str, replicates: int, grid: dict) -> str:
    lines = [f'scenario = "{SCENARIOS / "woods1.toml"}"', f"replicates = {replicates}", "[grid]"]
    lines += [f'"{k}" = {v}' for k, v in grid.items()]
    (folder / name).write_text("\n".join(lines) + "\n")
    return name


def cases(folder: Path) -> list:
    site = folder / "site"
    _package(site)
    env = {"PYTHONPATH": str(site)}
    woods, arena, lake = (str(SCENARIOS / "woods1.toml"), str(SCENARIOS / "phototaxis-obstacle.toml"),
                          str(SCENARIOS / "frozenlake.toml"))
    continuous = str(SCENARIOS / "phototaxis-continuous.toml")
    out = []

    def validate(label, scenario, *sets, with_env=False):
        argv = ["validate", scenario, *[a for s in sets for a in ("--set", s)]]
        out.append((label, argv, folder, env) if with_env else (label, argv, folder))

    # section 4
    validate("plain BaseModel Params: params.loose.epsilonn = 0.9", woods, "learner.plugins.select_action=loose",
             "params.loose.epsilonn=0.9", with_env=True)  # fmt: skip
    validate("misspelt scenario key: run.trails = 3", woods, "run.trails=3")
    validate("misspelt world key: world.sped = 0.1", arena, "world.sped=0.1")
    validate("misspelt plugin key: params.mlp.bais = false", woods, "params.mlp.bais=false")
    validate("shadowed default roulette, not named (accepted, with a note)", woods, with_env=True)
    validate("shadowed roulette named bare", woods, "learner.plugins.select_action=roulette", with_env=True)
    validate("roulette_controls on a grid world", woods, "learner.plugins.select_action=roulette_controls")
    validate("roulette_controls with world.turn = fixed", continuous, "world.turn=fixed")
    validate("tncs_rbf_gradient with MLP rules", woods, "learner.plugins.reinforce=tncs_rbf_gradient")
    validate("zcs_rbf_gradient with MLP rules", woods, "learner.plugins.reinforce=zcs_rbf_gradient")
    # section 6: counts
    validate("run.runs = 1000000000", woods, "run.runs=1000000000")
    validate("run.runs = 2**70", woods, f"run.runs={2**70}")
    validate("run.trials = 2**70", woods, f"run.trials={2**70}")
    validate("run.max_steps_per_trial = 2**70", woods, f"run.max_steps_per_trial={2**70}")
    validate("record.flush_every = 2**70", woods, f"record.flush_every={2**70}")
    validate("learner.hidden_max = 2**70", woods, f"learner.hidden_max={2**70}")
    out.append(("run --runs 1000000000", ["run", woods, "-o", "x.h5", "--runs", "1000000000", "--no-progress"], folder))
    many = "[" + ", ".join(f"{0.5 + i / 2000}" for i in range(1000)) + "]"
    out.append(("study: a grid of 10^6 points",
                ["sweep", _study(folder, "grid.toml", 1, {"learner.tau": many, "learner.beta": many}),
                                                  "-o", "grid-out"], folder))  # fmt: skip
    out.append(("study: replicates = 1000000000",
                ["sweep", _study(folder, "reps.toml", 10**9, {"learner.tau": "[0.1]"}),
                                                   "-o", "reps-out"], folder))  # fmt: skip
    # section 6: overflow and bad arguments
    validate("world.max_trial_seconds = 1e308", arena, "world.max_trial_seconds=1e308")
    validate("world.max_action_ms = 2**70", arena, f"world.max_action_ms={2**70}")
    validate("world.width = 1e308", arena, "world.width=1e308")
    validate("world.bump_reverse = 1e308", arena, "world.bump_reverse=1e308")
    validate('gymnasium kwargs.map_name = "9x9"', lake, 'world.kwargs.map_name="9x9"')
    validate("gymnasium kwargs.desc ragged", lake, 'world.kwargs.desc=["SFF", "FG"]')
    validate("gymnasium kwargs.max_episode_steps = 0", lake, "world.kwargs.max_episode_steps=0")
    validate('gymnasium kwargs.render_mode = "human"', lake, 'world.kwargs.render_mode="human"')
    for address in ("not a url", "tcp://10.0.0.1", "http://h:8786", "tcp://h:0"):
        out.append((f"sweep --dask {address!r}",
                    ["sweep", _study(folder, "one.toml", 1, {"learner.tau": "[0.1]"}), "-o", "dask-out",
                                                   "--dask", address], folder))  # fmt: skip
    # section 6: arena physics
    for speed in (0.37, 20, 1e6, 1e-9):
        validate(f"world.speed = {speed}", arena, f"world.speed={speed}")
    return out
