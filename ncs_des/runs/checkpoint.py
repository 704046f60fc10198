"""A run's whole state between two trials, saved to one file and restored exactly.

A checkpoint holds everything the rest of the run depends on:

* the learner (:meth:`~ncs_des.learner.Learner.checkpoint`): the rule-base
  arrays, the match cache, [A]-1, the counters, the random generator's state;
* the world, pickled whole (its random stream, the applied changes, the
  arena's pymunk space with its cached contacts: pymunk pickles those);
* each plugin's per-run state, from its ``ncs_checkpoint`` hook;
* where the run stands: the next trial (so the changes still due), the clock,
  the trials and steps already recorded, the wall time spent so far.

It is an ``.npz`` file written atomically: a kill leaves the previous
checkpoint or this one.  Resuming from it and running on gives the same
history, bit for bit, as never stopping.
"""

from __future__ import annotations

import json
import pickle
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import NcsError
from ..history.atomic import read_arrays, write_arrays


def _bytes(obj) -> np.ndarray:
    return np.frombuffer(pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL), dtype=np.uint8)


def check_picklable(world) -> None:
    """Refuse, in one line and before the first trial, a world that cannot be checkpointed."""
    try:
        pickle.dumps(world, protocol=pickle.HIGHEST_PROTOCOL)
    except Exception as exc:  # noqa: BLE001 - a third-party world's attributes
        raise NcsError(f"world {world.kind!r}: cannot be checkpointed, it does not pickle ({type(exc).__name__}: {exc})") from None


def plugin_states(pm, learner) -> dict:
    """``{plugin name: state}`` of every plugin whose ``ncs_checkpoint`` returned one."""
    out = {}
    for impl in pm.hook.ncs_checkpoint.get_hookimpls():
        state = impl.function(**_args(impl, learner=learner))
        if state is not None:
            out[impl.plugin_name] = state
    return out


def _args(impl, **available) -> dict:
    """The arguments an implementation takes (pluggy's rule: any subset of the spec's)."""
    return {k: v for k, v in available.items() if k in impl.argnames}


def restore_plugins(pm, learner, states: dict) -> None:
    for impl in pm.hook.ncs_restore.get_hookimpls():
        if impl.plugin_name in states:
            impl.function(**_args(impl, learner=learner, state=states[impl.plugin_name]))


@dataclass
class Saved:
    """A checkpoint read back."""

    next_trial: int
    now: int
    done: int
    steps: int
    wall_seconds: float
    learner_arrays: dict
    learner_values: dict
    world: object
    plugins: dict


def save(path: Path, *, learner, world, pm, next_trial: int, now: int, done: int, steps: int, wall_seconds: float) -> None:
    arrays, values = learner.checkpoint()
    run = {"next_trial": next_trial, "now": now, "done": done, "steps": steps, "wall_seconds": wall_seconds}
    arrays = {f"learner/{k}": v for k, v in arrays.items()}
    arrays["learner.json"] = np.array(json.dumps(values))
    arrays["run.json"] = np.array(json.dumps(run))
    arrays["world.pickle"] = _bytes(world)
    arrays["plugins.pickle"] = _bytes(plugin_states(pm, learner))
    write_arrays(path, arrays)


def saved_trial(path: Path) -> int:
    """The trials a checkpoint had recorded (reads only its small part)."""
    with np.load(path, allow_pickle=False) as data:
        return int(json.loads(str(data["run.json"]))["done"])


def load(path: Path) -> Saved:
    arrays = read_arrays(path)
    run = json.loads(str(arrays.pop("run.json")))
    return Saved(
        next_trial=run["next_trial"],
        now=run["now"],
        done=run["done"],
        steps=run["steps"],
        wall_seconds=run["wall_seconds"],
        learner_arrays={k.removeprefix("learner/"): v for k, v in arrays.items() if k.startswith("learner/")},
        learner_values=json.loads(str(arrays["learner.json"])),
        world=pickle.loads(arrays["world.pickle"].tobytes()),
        plugins=pickle.loads(arrays["plugins.pickle"].tobytes()),
    )
