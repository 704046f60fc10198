"""A run's whole state between two trials, saved to one file and restored exactly.

A checkpoint holds everything the rest of the run depends on, as data only
(arrays and JSON values, :mod:`.statedata`; never a pickle):

* the learner (:meth:`~ncs_des.learner.Learner.checkpoint`): the rule-base
  arrays, the match cache, [A]-1, the counters, the random generator's
  ``bit_generator.state``;
* the world, by its :meth:`~ncs_des.kernel.world.World.save_state` (its random
  stream's ``bit_generator.state``, the applied changes, the arena's pose and
  the pymunk space's clock and cached contacts);
* each plugin's per-run state, from its ``ncs_checkpoint`` hook (data too);
* where the run stands: the next trial (so the changes still due), the clock,
  the trials and steps already recorded, the wall time spent so far.

It is an ``.npz`` file written atomically: a kill leaves the previous
checkpoint or this one.  Resuming builds the run afresh from its scenario and
seed and loads the state into it (:func:`restore`); running on gives the same
history, bit for bit, as never stopping.

Reading one runs no code: ``numpy.load(allow_pickle=False)``, ``json.loads``
and checks.  A file that is not a checkpoint this version wrote -- truncated,
edited, holding an object array or an older version's pickles, with a key
missing or an array of the wrong dtype or shape -- is refused in one line
(:class:`~ncs_des.errors.HistoryError`, status 2).
"""

from __future__ import annotations

import math
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import HistoryError, NcsError, RunFailed
from ..history.atomic import read_arrays, write_arrays
from ..plugins.calling import Hooks
from . import statedata
from .statedata import NotData

#: this layout; 1 was the pickling one (``world.pickle``, ``plugins.pickle``), never read
FORMAT = 2
RUN_KEYS = ("next_trial", "now", "done", "steps")
#: the learner arrays whose first axis varies (the cache's slots, [A]-1); the rest keep the fresh learner's shape
VARIABLE_ROWS = ("cache/inputs", "cache/table", "cache/pending", "prev_action_set")
LEARNER_COUNTS = ("next_id", "step_count", "covers", "ga_events")
#: what a restore may raise on a state that is not its own
REFUSALS = (ValueError, TypeError, KeyError, IndexError, AttributeError)
START_OVER = "start the run over with --force"


def world_label(world) -> str:
    cls = type(world)
    return f"world kind {getattr(world, 'kind', '?')!r} (class {cls.__module__}.{cls.__qualname__})"


def _reason(exc: BaseException) -> str:
    text = " ".join(str(exc).split()) or "(no message)"
    return f"{type(exc).__name__}: {text[:200]}"


def _as_data(value, prefix: str) -> tuple[str, dict]:
    arrays: dict[str, np.ndarray] = {}
    return statedata.dumps(statedata.pack(value, prefix, arrays)), arrays


def check_state(world, round_trip: bool = True) -> None:
    """Refuse, in one line and before the first trial, a world that cannot be
    checkpointed: its :meth:`save_state` must give data that round-trips,
    through JSON text and :meth:`load_state`, to the same state.  With
    ``round_trip`` False (a run's own world, maybe restored already), only
    that the state is data: ``load_state`` wants a world not yet resumed."""
    label = world_label(world)
    try:
        state = world.save_state()
    except NotImplementedError:
        raise NcsError(f"{label}: cannot be checkpointed: it defines no save_state() and load_state() "
                       f"(docs/plugins.md, 'World kinds from a package')") from None  # fmt: skip
    try:
        text, arrays = _as_data(state, "world/")
    except NotData as exc:
        raise NcsError(f"{label}: save_state() returned something that is not data, {exc}") from None
    if not isinstance(state, dict):
        raise NcsError(f"{label}: save_state() returned a {type(state).__name__}, not a dict")
    if not round_trip:
        return
    back = statedata.unpack(statedata.loads(text), {k: v.copy() for k, v in arrays.items()})
    try:
        world.load_state(back)
        again = world.save_state()
    except (NotImplementedError, *REFUSALS) as exc:
        raise NcsError(f"{label}: load_state() does not take back its own save_state() ({_reason(exc)})") from None
    if not statedata.same(statedata.unpack(statedata.loads(text), arrays), again):
        raise NcsError(f"{label}: save_state() after load_state() of its own state differs from "
                       "it: it does not round-trip")


def plugin_label(plugin, name: str) -> str:
    """``plugin NAME (package DIST)`` of a registered plugin object."""
    from importlib.metadata import packages_distributions

    top = type(plugin).__module__.split(".")[0]
    dists = packages_distributions().get(top) or [top]
    return f"plugin {name!r} (package {dists[0]})"


def plugin_states(pm, learner) -> tuple[str, dict]:
    """``(JSON text, arrays)`` of ``{plugin name: state}``, every plugin whose
    ``ncs_checkpoint`` returned one; :class:`~ncs_des.errors.RunFailed`
    naming the plugin and the hook if a state is not data."""
    states: dict[str, Any] = {}
    arrays: dict[str, np.ndarray] = {}
    for call in Hooks(pm).each("ncs_checkpoint"):
        state = call(learner=learner)
        if state is None:
            continue
        try:
            states[call.name] = statedata.pack(state, "plugins/", arrays)
        except NotData as exc:
            raise RunFailed(f"{plugin_label(call.plugin, call.name)}: ncs_checkpoint returned something that is "
                            f"not data, {exc}; a plugin's state must be arrays and "
                            "JSON values (docs/plugins.md)") from None  # fmt: skip
    return statedata.dumps(states), arrays


@dataclass
class Saved:
    """A checkpoint read back, as data (nothing in it has been built yet)."""

    path: Path
    next_trial: int
    now: int
    done: int
    steps: int
    wall_seconds: float
    learner_arrays: dict
    learner_values: dict
    world: dict
    plugins: dict


def save(path: Path, *, learner, world, pm, next_trial: int, now: int, done: int, steps: int,
         wall_seconds: float) -> None:
    arrays, values = learner.checkpoint()
    try:
        world_text, world_arrays = _as_data(world.save_state(), "world/")
    except NotData as exc:  # check_state passed at the start: this state differs in kind
        raise RunFailed(f"{world_label(world)}: save_state() returned something that is not data, {exc}") from None
    plugins, plugin_arrays = plugin_states(pm, learner)
    run = {"format": FORMAT, "next_trial": next_trial, "now": now, "done": done, "steps": steps,
           "wall_seconds": wall_seconds}
    out = {f"learner/{k}": v for k, v in arrays.items()}
    out.update(world_arrays)
    out.update(plugin_arrays)
    out["learner.json"] = np.array(statedata.dumps(values))
    out["run.json"] = np.array(statedata.dumps(run))
    out["world.json"] = np.array(world_text)
    out["plugins.json"] = np.array(plugins)
    write_arrays(path, out)


def _refuse(path, what: str) -> HistoryError:
    return HistoryError(f"{path}: not a checkpoint this ncs-des wrote ({what}); nothing in it was run; {START_OVER}")


def _read(path: Path) -> dict:
    """The checkpoint's entries, by ``numpy.load(allow_pickle=False)``: data or a one-line refusal."""
    try:
        if not zipfile.is_zipfile(path):
            raise _refuse(path, "not an .npz file")
        arrays = read_arrays(path)
    except HistoryError:
        raise
    except ValueError as exc:
        if "pickle" in str(exc):
            raise _refuse(path, "it holds a pickled object, which is never loaded") from None
        raise _refuse(path, _reason(exc)) from None
    except Exception as exc:  # noqa: BLE001 - a truncated or foreign file: zipfile's, numpy's or the OS's errors
        raise _refuse(path, _reason(exc)) from None
    if "world.pickle" in arrays or "plugins.pickle" in arrays:
        raise HistoryError(f"{path}: a checkpoint of an earlier ncs-des, which held pickles: it is not read (a pickle "
                           f"can run code); {START_OVER}")  # fmt: skip
    return arrays


def _json(path, arrays: dict, key: str):
    value = arrays.get(key)
    if value is None:
        raise _refuse(path, f"{key} is missing")
    if value.dtype.kind != "U" or value.shape != ():
        raise _refuse(path, f"{key} is not JSON text")
    try:
        return statedata.loads(str(value))
    except ValueError as exc:
        raise _refuse(path, f"{key}: {_reason(exc)}") from None


def _run_values(path, arrays: dict) -> dict:
    run = _json(path, arrays, "run.json")
    if not isinstance(run, dict) or set(run) != {"format", *RUN_KEYS, "wall_seconds"} or run["format"] != FORMAT:
        raise _refuse(path, f"run.json: expected format {FORMAT} with {', '.join(RUN_KEYS)} and wall_seconds")
    for key in RUN_KEYS:
        if type(run[key]) is not int or run[key] < 0:
            raise _refuse(path, f"run.json: {key}: expected an integer >= 0, got {run[key]!r}")
    if type(run["wall_seconds"]) is not float or not math.isfinite(run["wall_seconds"]) or run["wall_seconds"] < 0:
        raise _refuse(path, "run.json: wall_seconds: expected a finite number >= 0")
    return run


def saved_trial(path: Path) -> int:
    """The trials a checkpoint had recorded (reads only its ``run.json``)."""
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {"run.json": data["run.json"]} if "run.json" in data.files else {}
    except Exception as exc:  # noqa: BLE001 - as in _read
        raise _refuse(path, _reason(exc)) from None
    return _run_values(path, arrays)["done"]


def load(path: Path) -> Saved:
    """Read a checkpoint as data, checked for its layout (:func:`restore` checks it fits the run)."""
    arrays = _read(path)
    run = _run_values(path, arrays)
    known = {"run.json", "learner.json", "world.json", "plugins.json"}
    for key in arrays:
        if key not in known and not key.startswith(("learner/", "world/", "plugins/")):
            raise _refuse(path, f"an entry {key!r} that no checkpoint has")
    try:
        world = statedata.unpack(_json(path, arrays, "world.json"),
                                 {k: v for k, v in arrays.items() if k.startswith("world/")})
        plugins = statedata.unpack(_json(path, arrays, "plugins.json"),
                                   {k: v for k, v in arrays.items() if k.startswith("plugins/")})
    except NotData as exc:
        raise _refuse(path, str(exc)) from None
    values = _json(path, arrays, "learner.json")
    if not isinstance(world, dict) or not isinstance(plugins, dict) or not isinstance(values, dict):
        raise _refuse(path, "world.json, plugins.json and learner.json must each hold an object")
    return Saved(
        path=path,
        next_trial=run["next_trial"],
        now=run["now"],
        done=run["done"],
        steps=run["steps"],
        wall_seconds=run["wall_seconds"],
        learner_arrays={k.removeprefix("learner/"): v for k, v in arrays.items() if k.startswith("learner/")},
        learner_values=values,
        world=world,
        plugins=plugins,
    )


def _check_learner(saved: Saved, learner) -> None:
    """The saved learner against a fresh one's checkpoint: the same arrays
    (dtype, and shape but for the rows of :data:`VARIABLE_ROWS`), rows in
    range, the same values with counts that are integers."""
    path, arrays = saved.path, saved.learner_arrays
    fresh, fresh_values = learner.checkpoint()
    if set(arrays) != set(fresh):
        raise _refuse(path, f"learner arrays {sorted(set(arrays) ^ set(fresh))} missing or unknown")
    for key, want in fresh.items():
        got = arrays[key]
        same_shape = (got.shape[1:] == want.shape[1:] and got.ndim == want.ndim if key in VARIABLE_ROWS
                      else got.shape == want.shape)
        if got.dtype != want.dtype or not same_shape:
            raise _refuse(path,
                          f"learner/{key}: expected {want.dtype} of shape {want.shape}, got "
                          f"{got.dtype} of shape {got.shape}")
    rows = min(v.shape[0] for k, v in fresh.items() if k.startswith("pop/") and v.ndim)
    for key in ("cache/pending", "prev_action_set"):
        if arrays[key].size and not (arrays[key].min() >= 0 and arrays[key].max() < rows):
            raise _refuse(path, f"learner/{key}: rows outside 0..{rows - 1}")
    if len(arrays["cache/inputs"]) != len(arrays["cache/table"]):
        raise _refuse(path, "learner/cache: as many inputs as table rows expected")
    values = saved.learner_values
    if set(values) != set(fresh_values):
        raise _refuse(path, f"learner.json: keys {sorted(set(values) ^ set(fresh_values))} missing or unknown")
    for key in LEARNER_COUNTS:
        if type(values[key]) is not int or values[key] < 0:
            raise _refuse(path, f"learner.json: {key}: expected an integer >= 0")


def restore(saved: Saved, world, learner, trials: int) -> None:
    """Load ``saved`` into the ``world`` and ``learner`` of a run built afresh
    from its scenario (``trials`` long); a state that does not fit them is a
    one-line :class:`~ncs_des.errors.HistoryError`."""
    path = saved.path
    if saved.done > trials or saved.next_trial > trials:
        raise _refuse(path, f"run.json: trials beyond the run's {trials}")
    _check_learner(saved, learner)
    try:
        learner.restore(saved.learner_arrays, saved.learner_values)
    except REFUSALS as exc:
        raise _refuse(path, f"the learner's state: {_reason(exc)}") from None
    try:
        world.load_state(saved.world)
    except REFUSALS as exc:
        raise _refuse(path, f"the state of {world_label(world)}: {_reason(exc)}") from None


def restore_plugins(pm, learner, saved: Saved) -> None:
    """Hand each plugin the state it saved (a plugin that refuses it, or a
    state of a plugin the run does not have, is a one-line refusal)."""
    calls = {call.name: call for call in Hooks(pm).each("ncs_restore")}
    for name, state in saved.plugins.items():
        call = calls.get(name)
        if call is None:
            raise _refuse(saved.path, f"a state of plugin {name!r}, which this run has no ncs_restore of")
        try:
            call(learner=learner, state=state)
        except REFUSALS as exc:
            raise _refuse(saved.path,
                          f"{plugin_label(call.plugin, name)}: ncs_restore refused "
                          f"its state ({_reason(exc)})") from None
