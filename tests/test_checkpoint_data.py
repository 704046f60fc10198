"""Checkpoints are data (issue 25, section 1): nothing in a checkpoint runs code.

A checkpoint holds arrays and JSON values only and is read with
``allow_pickle=False``; worlds save and restore their own state
(``World.save_state`` / ``load_state``), plugins theirs through the state
hooks; a resumed run is bit for bit the run that never stopped -- here for
every shipped scenario, and for the arena stopped at every trial boundary,
one of them with the robot in contact with a wall, in both of its physics.
A tampered checkpoint is one line, status 2, and nothing in it is executed.
"""

from __future__ import annotations

import json
import math
import pickle
import shutil
import zipfile
from pathlib import Path

import h5py
import numpy as np
import pytest

from ncs_des.cli.main import main
from ncs_des.config.loading import load
from ncs_des.errors import HistoryError, NcsError, RunFailed
from ncs_des.history.assemble import pack
from ncs_des.history.segments import write_root
from ncs_des.kernel.world import World
from ncs_des.plugins.hookspecs import hookimpl
from ncs_des.plugins.manager import build_manager
from ncs_des.runs import checkpoint, statedata
from ncs_des.runs.build import build_run
from ncs_des.runs.keeper import record_run

from helpers import assert_identical

ROOT = Path(__file__).resolve().parents[1]
# (a robot scenario runs against its robot: tests/test_robot_faults.py resumes one over the link)
SCENARIOS = sorted(p for p in (ROOT / "scenarios").glob("*.toml") if "robot" not in p.stem)


def record(folder: Path, scenario: Path, overrides, stops=()) -> Path:
    """Run 0 of ``scenario`` in this process, stopping after each count of
    trials in ``stops`` and resuming from the checkpoint; the packed history."""
    folder.mkdir(parents=True)
    loaded = load(scenario, ["run.runs=1", *overrides])
    partial = folder / "x.h5.partial"
    partial.mkdir()
    write_root(partial, loaded, 1)
    for stop_at in stops:
        calls = []
        assert not record_run(
            loaded,
            0,
            partial,
            stop_requested=lambda calls=calls, stop_at=stop_at: calls.append(1) or len(calls) >= stop_at,
        )
    assert record_run(loaded, 0, partial)
    return pack(partial, folder / "x.h5")


def short(scenario: Path) -> list[str]:
    """Overrides that make a shipped scenario three short trials (the last one
    exploiting), with its first change, if it has one, at trial 2."""
    text = scenario.read_text(encoding="utf-8")
    over = ["run.trials=3", "run.exploit_trials=1"]
    if 'kind = "arena"' in text:
        over.append("world.max_trial_seconds=10")
    if "[[changes]]" in text:
        over.append("changes.0.at_trial=2")
    return over


# ----------------------------------------------------------- bit identity
@pytest.mark.parametrize("scenario", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_every_shipped_scenario_resumed_at_each_trial_is_bit_identical(scenario, tmp_path):
    over = short(scenario)
    # stopped after trial 0 and after trial 1: resumed into a learning trial and into the exploiting one,
    # which takes the change (when the scenario has one) on its way in
    assert_identical(record(tmp_path / "a", scenario, over), record(tmp_path / "b", scenario, over, (1, 1)))


ARENA_IN_CONTACT = ["run.trials=7", "run.exploit_trials=0", "world.physics=stepped"]


@pytest.mark.parametrize("physics", ["events", "stepped"])
@pytest.mark.parametrize("name", ["phototaxis", "phototaxis-obstacle"])
def test_the_arena_resumed_at_every_boundary_is_bit_identical(tmp_path, name, physics):
    """Four short trials of the plain and the box arena, stopped after each of the first three
    and resumed from the checkpoint: the history of the run that never stopped, bit for bit
    (at least one trial is cut at its time limit, the robot stopped mid-motion)."""
    scenario = ROOT / "scenarios" / f"{name}.toml"
    over = ["run.trials=4", "run.exploit_trials=1", "world.max_trial_seconds=10", f"world.physics={physics}",
            "learner.population=100"]
    whole = record(tmp_path / "a", scenario, over)
    assert_identical(whole, record(tmp_path / "b", scenario, over, (1, 1, 1)))
    with h5py.File(whole, "r") as f:
        assert not f["runs/0/trials/reached"][()].all()


@pytest.mark.slow
def test_the_arena_stopped_at_every_boundary_even_in_contact_is_bit_identical(tmp_path):
    """The stepped obstacle arena's trial 5 ends with the robot touching a wall (one
    cached contact, which the robot faces): the old pickling resumed it
    differently from trial 6 on.  Restored, every boundary goes on exactly."""
    scenario = ROOT / "scenarios" / "phototaxis-obstacle.toml"
    contacts = []
    loaded = load(scenario, ["run.runs=1", *ARENA_IN_CONTACT])
    world, _, _ = build_run(loaded, 0)
    folder = tmp_path / "b"
    folder.mkdir()
    partial = folder / "x.h5.partial"
    partial.mkdir()
    write_root(partial, loaded, 1)
    while True:
        calls = []
        if record_run(loaded, 0, partial, stop_requested=lambda calls=calls: calls.append(1) or len(calls) >= 1):
            break
        with np.load(partial / "runs/0/checkpoint.npz", allow_pickle=False) as data:
            contacts.append(len(json.loads(str(data["world.json"]))["arena"]["space"]["touching"]))
    assert contacts == [0, 0, 0, 0, 0, 1]
    assert_identical(record(tmp_path / "a", scenario, ARENA_IN_CONTACT), pack(partial, folder / "x.h5"))


# ------------------------------------------------------ tampered checkpoints
MAZE = ROOT / "scenarios" / "woods1.toml"
MAZE_SET = ["run.trials=5", "run.runs=1", "run.exploit_trials=0"]


@pytest.fixture(scope="module")
def stopped(tmp_path_factory) -> Path:
    """A folder holding ``w.toml`` and ``out.h5.partial`` with run 0 of 5 trials checkpointed after trial 3."""
    folder = tmp_path_factory.mktemp("stopped")
    shutil.copy(MAZE, folder / "w.toml")
    loaded = load(folder / "w.toml", MAZE_SET)
    partial = folder / "out.h5.partial"
    partial.mkdir()
    from ncs_des.plugins.registry import select
    from ncs_des.worlds.registry import make_world

    world = make_world(loaded.config.world, loaded.base_dir, np.random.default_rng(0))
    write_root(
        partial, loaded, 1, world, select(loaded.config)
    )  # (no input digests: the folder is copied for each case)
    calls = []
    assert not record_run(loaded, 0, partial, stop_requested=lambda: calls.append(1) or len(calls) >= 3)
    return folder


def resume(folder: Path, capsys) -> tuple[int, str]:
    argv = ["run", "w.toml", "-o", str(folder / "out.h5"), "--resume", "--no-progress"]
    for s in MAZE_SET:
        argv += ["--set", s]
    import os

    here = os.getcwd()
    os.chdir(folder)
    try:
        status = main(argv)
    finally:
        os.chdir(here)
    return status, capsys.readouterr().err


def tamper(stopped: Path, tmp_path: Path, edit) -> Path:
    folder = tmp_path / "f"
    shutil.copytree(stopped, folder)
    ckpt = folder / "out.h5.partial/runs/0/checkpoint.npz"
    with np.load(ckpt, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    arrays = edit(arrays, ckpt)
    if arrays is not None:
        with open(ckpt, "wb") as fh:
            np.savez(fh, **arrays)  # (np.savez pickles object arrays: what an attacker would write)
    return folder


def assert_refused(folder: Path, capsys, *expected: str) -> str:
    before = (folder / "out.h5.partial/runs/0/checkpoint.npz").read_bytes()
    status, err = resume(folder, capsys)
    lines = err.strip().splitlines()
    assert status == 2 and len(lines) == 1 and lines[0].startswith("ncs-des: error: "), err
    assert "Traceback" not in err
    for text in expected:
        assert text in lines[0], lines[0]
    assert not (folder / "out.h5").exists()
    assert (folder / "out.h5.partial/runs/0/checkpoint.npz").read_bytes() == before  # left as it was
    return lines[0]


class Payload:
    """Unpickled, it creates ``marker`` (``open(marker, "w")``): the code an attacker would run."""

    def __init__(self, marker: Path):
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


def test_the_untouched_checkpoint_resumes(stopped, tmp_path, capsys):
    folder = tmp_path / "f"
    shutil.copytree(stopped, folder)
    status, err = resume(folder, capsys)
    assert status == 0, err
    assert (folder / "out.h5").is_file()


def test_an_object_array_holding_a_pickle_is_refused_and_never_run(stopped, tmp_path, capsys):
    marker = tmp_path / "ran"

    def edit(arrays, _):
        payload = np.empty(1, dtype=object)
        payload[0] = Payload(marker)
        return {**arrays, "learner/pop/fitness": payload}

    line = assert_refused(tamper(stopped, tmp_path, edit), capsys, "checkpoint.npz", "pickled object", "--force")
    assert not marker.exists(), line
    pickle.loads(pickle.dumps(Payload(marker)))  # the same payload, unpickled, does run
    assert marker.exists()


def test_an_old_checkpoint_with_pickles_is_refused_and_never_run(stopped, tmp_path, capsys):
    """Today's code (before this change) did ``pickle.loads(arrays["world.pickle"].tobytes())``:
    with this file it would have created the marker."""
    marker = tmp_path / "ran"
    payload = np.frombuffer(pickle.dumps(Payload(marker)), dtype=np.uint8)

    def edit(arrays, _):
        return {k: v for k, v in arrays.items() if k not in ("world.json", "plugins.json")} | {
            "world.pickle": payload, "plugins.pickle": payload}

    line = assert_refused(tamper(stopped, tmp_path, edit), capsys, "earlier ncs-des", "pickles", "--force")
    assert not marker.exists(), line
    pickle.loads(payload.tobytes())  # what the old load did with it
    assert marker.exists()


def _drop(key):
    return lambda arrays, _: {k: v for k, v in arrays.items() if k != key}


def _set(key, value):
    return lambda arrays, _: {**arrays, key: value}


def _run_json(**change):
    def edit(arrays, _):
        run = json.loads(str(arrays["run.json"]))
        run.update(change)
        return {**arrays, "run.json": np.array(json.dumps(run))}

    return edit


def _world_json(edit_state):
    def edit(arrays, _):
        state = json.loads(str(arrays["world.json"]))
        edit_state(state)
        return {**arrays, "world.json": np.array(json.dumps(state))}

    return edit


def _truncate(arrays, path):
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def _garbage(arrays, path):
    path.write_bytes(b"not a zip file at all")


TAMPERED = {
    "bad JSON": (_set("run.json", np.array("{not json")), "run.json"),
    "run.json missing": (_drop("run.json"), "run.json is missing"),
    "world.json missing": (_drop("world.json"), "world.json is missing"),
    "an older format": (_run_json(format=1), "format 2"),
    "a negative trial": (_run_json(done=-3), "done"),
    "a float trial": (_run_json(next_trial=2.5), "next_trial"),
    "beyond the run": (_run_json(done=10**6, next_trial=10**6), "beyond the run"),
    "an unknown entry": (_set("extra", np.zeros(2)), "'extra'"),
    "JSON as bytes": (_set("plugins.json", np.frombuffer(b"{}", dtype=np.uint8)), "plugins.json is not JSON text"),
    "a dangling array reference": (
        _set("world.json", np.array('{"grid": {"$array": "world/9"}, "pos": null, "rng": {}}')),
        "world/9",
    ),
    "wrong dtype": (
        lambda a, _: {**a, "learner/pop/fitness": a["learner/pop/fitness"].astype(np.float32)},
        "learner/pop/fitness",
    ),
    "wrong shape": (lambda a, _: {**a, "learner/pop/fitness": a["learner/pop/fitness"][:-1]}, "learner/pop/fitness"),
    "a learner array missing": (_drop("learner/pop/ids"), "pop/ids"),
    "[A]-1 out of range": (_set("learner/prev_action_set", np.array([10**6], dtype=np.int64)), "prev_action_set"),
    "a counter a float": (
        lambda a, _: {**a, "learner.json": np.array(json.dumps({**json.loads(str(a["learner.json"])), "covers": 1.5}))},
        "covers",
    ),
    "a broken random state": (
        lambda a, _: {
            **a,
            "learner.json": np.array(
                json.dumps({**json.loads(str(a["learner.json"])), "rng": {"bit_generator": "PCG64"}})
            ),
        },
        "learner",
    ),
    "the world's grid reshaped": (lambda a, _: {**a, "world/0": a["world/0"][:-1]}, "grid"),
    "the world's position off the map": (_world_json(lambda s: s.update(pos=[99, 99])), "pos"),
    "the world's stream not a state": (_world_json(lambda s: s.update(rng="x")), "world kind 'grid'"),
    "a plugin this run lacks": (_set("plugins.json", np.array('{"ghost": {"x": 1}}')), "'ghost'"),
    "truncated": (_truncate, "checkpoint.npz"),
    "not a zip file": (_garbage, "checkpoint.npz"),
}


@pytest.mark.parametrize("case", sorted(TAMPERED))
def test_a_tampered_checkpoint_is_one_line_with_status_2(stopped, tmp_path, capsys, case):
    edit, expected = TAMPERED[case]
    assert_refused(tamper(stopped, tmp_path, edit), capsys, "checkpoint.npz", expected)


# ------------------------------------------------------------------ worlds
def fresh(scenario: Path, overrides=()):
    world, _, _ = build_run(load(scenario, ["run.runs=1", *overrides]), 0)
    return world


def round_trip(state):
    arrays = {}
    text = statedata.dumps(statedata.pack(state, "w/", arrays))
    return statedata.unpack(statedata.loads(text), arrays)


@pytest.mark.parametrize("name, sets", [
    ("woods1", ()), ("phototaxis-obstacle", ()), ("phototaxis-obstacle", ("world.physics=stepped",)),
    ("frozenlake", ()), ("cartpole", ()),
])  # fmt: skip
def test_every_built_in_world_kind_round_trips_its_state(name, sets):
    world = fresh(ROOT / "scenarios" / f"{name}.toml", sets)
    checkpoint.check_state(world)
    world.reset()
    state = world.save_state()
    other = fresh(ROOT / "scenarios" / f"{name}.toml", sets)
    other.load_state(round_trip(state))
    assert statedata.same(round_trip(other.save_state()), round_trip(state))


def test_a_gymnasium_world_resumed_draws_the_same_episodes():
    """At a trial boundary a Gymnasium world is its env's generator and whether it was seeded."""
    scenario = ROOT / "scenarios" / "frozenlake.toml"
    a = fresh(scenario)
    a.reset()
    b = fresh(scenario)
    b.load_state(round_trip(a.save_state()))
    for _ in range(20):
        assert np.array_equal(a.reset(), b.reset())
        assert a.env.unwrapped.s == b.env.unwrapped.s


EVERY_PHYSICS = ("events", "stepped")


@pytest.mark.parametrize("physics, edit, expected", [
    *((p, lambda s: s.update(lit=2), "lit") for p in EVERY_PHYSICS),
    *((p, lambda s: s.update(perm=[0, 0, 1, 2, 3, 4]), "perm") for p in EVERY_PHYSICS),
    *((p, lambda s: s.update(position=[float("nan"), 0.0]), "position") for p in EVERY_PHYSICS),
    *((p, lambda s: s.update(angle=math.inf), "angle") for p in EVERY_PHYSICS),
    *((p, lambda s: s.update(box_log=[[True, None], ["x", None]]), "box_log") for p in EVERY_PHYSICS),
    ("stepped", lambda s: s["space"].update(stamp=-1), "space.stamp"),
    ("stepped", lambda s: s["space"]["arbiters"].append({"a": 0}), "space.arbiters"),
    ("stepped", lambda s: s["space"].update(touching=[[1.0, 0.0, 99]]), "space.touching"),
])  # fmt: skip
def test_a_tampered_arena_state_is_refused(physics, edit, expected):
    sets = [f"world.physics={physics}"]
    world = fresh(ROOT / "scenarios" / "phototaxis-obstacle.toml", sets)
    state = round_trip(world.save_state())
    edit(state["arena"])
    with pytest.raises(ValueError, match=expected.replace(".", r"\.")):
        fresh(ROOT / "scenarios" / "phototaxis-obstacle.toml", sets).load_state(state)


class Stateless(World):
    kind = "stateless"


class Objects(World):
    kind = "objects"

    def save_state(self):
        return {"when": object()}


class Forgetful(World):
    kind = "forgetful"

    def __init__(self):
        self.n = 0

    def save_state(self):
        return {"n": self.n}

    def load_state(self, state):
        self.n = state["n"] + 1


@pytest.mark.parametrize("world, expected", [
    (Stateless(), "world kind 'stateless' (class test_checkpoint_data.Stateless): cannot be checkpointed: "
                  "it defines no save_state()"),
    (Objects(), "world kind 'objects' (class test_checkpoint_data.Objects): "
                "save_state() returned something that is not data, "
                "at ['when']: a builtins.object"),
    (Forgetful(), "world kind 'forgetful' (class test_checkpoint_data.Forgetful): "
                  "save_state() after load_state() of its own"),
])  # fmt: skip
def test_a_world_whose_state_is_not_data_is_refused_in_one_line(world, expected):
    with pytest.raises(NcsError) as info:
        checkpoint.check_state(world)
    assert str(info.value).startswith(expected) and "\n" not in str(info.value)


# ----------------------------------------------------------------- plugins
class Keeps:
    """An observer that keeps a per-run state."""

    name = "keeps"

    def __init__(self, state):
        self.state = state

    @hookimpl
    def ncs_checkpoint(self, learner):
        return self.state


def test_a_plugin_state_that_is_not_data_stops_the_run_naming_plugin_and_hook():
    pm = build_manager(None, [Keeps({"file": open})])
    with pytest.raises(RunFailed) as info:
        checkpoint.plugin_states(pm, None)
    assert str(info.value).startswith("plugin 'keeps' (package ")
    assert (
        "ncs_checkpoint returned something that is not data, at ['file']: a builtins.builtin_function_or_method"
        in str(info.value)
    )


@pytest.mark.parametrize(
    "state", [{1: 2}, {"$array": "x"}, {"n": np.int64(3)}, {"s": {1, 2}}, np.array([object()], dtype=object)]
)
def test_what_is_not_data(state):
    with pytest.raises(statedata.NotData):
        statedata.pack(state, "p/", {})


def test_data_round_trips_exactly():
    state = {"big": 2**100 + 1, "nan": math.nan, "inf": -math.inf, "f64": np.float64(0.1), "t": (1, [2.5, None, True]),
             "a": np.arange(6, dtype=np.int32).reshape(2, 3), "s": np.array(["x", "yz"]), "c": np.array(1 + 2j),
             "rng": np.random.default_rng(5).bit_generator.state}  # fmt: skip
    pm = build_manager(None, [Keeps(state)])
    text, arrays = checkpoint.plugin_states(pm, None)
    back = statedata.unpack(statedata.loads(text), arrays)["keeps"]
    assert statedata.same(back, {**state, "t": [1, [2.5, None, True]], "f64": 0.1})
    assert back["a"].dtype == np.int32 and back["big"] == 2**100 + 1


def test_a_checkpoint_file_has_no_pickle_in_it(stopped):
    """Every entry of a written checkpoint loads with allow_pickle=False and none is an object array."""
    with zipfile.ZipFile(stopped / "out.h5.partial/runs/0/checkpoint.npz") as z:
        names = z.namelist()
    assert "world.json.npy" in names and not any("pickle" in n for n in names)
    with np.load(stopped / "out.h5.partial/runs/0/checkpoint.npz", allow_pickle=False) as data:
        assert all(data[k].dtype != object for k in data.files)
    with pytest.raises(HistoryError, match="not a checkpoint"):
        checkpoint.saved_trial(stopped / "w.toml")


def test_an_arena_resumed_against_a_wall_goes_on_exactly():
    """The stepped robot driven into the west wall and stopped there (no reflex yet):
    the state holds the contact on its body, and a resumed arena then drives,
    bumps and reverses exactly as the original (without the contact, its
    first drive into the wall would run a full stretch instead of one step)."""
    from ncs_des.worlds.arena.physics import FORWARD, LEFT, RIGHT

    scenario = ROOT / "scenarios" / "phototaxis-obstacle.toml"
    world = fresh(scenario, ["world.physics=stepped"])
    a = world.arena
    a.set_pose(a.cfg.robot_radius + 0.05, 0.3, math.pi)
    assert a.drive(FORWARD, 500)[1] is not None  # touching the wall now
    state = round_trip(world.save_state())
    assert len(state["arena"]["space"]["touching"]) == 1 and len(state["arena"]["space"]["arbiters"]) == 1
    other = fresh(scenario, ["world.physics=stepped"])
    other.load_state(state)
    b = other.arena
    for action, steps in ((FORWARD, 50), (LEFT, 30), (FORWARD, 400), (RIGHT, 80), (FORWARD, 400)):
        assert a.drive(action, steps) == b.drive(action, steps)
        assert a.pose == b.pose and a.steps == b.steps
        assert a.bump_reflex() == b.bump_reflex()
        assert a.pose == b.pose and np.array_equal(a.sense(), b.sense())


def test_an_event_arena_resumed_against_a_wall_goes_on_exactly():
    """The event robot driven into the west wall and stopped at the contact (no reflex yet):
    its state is its pose, and a resumed arena meets the same contacts at the same times,
    the first at once (it faces the wall), and stands at the same poses, bit for bit."""
    from ncs_des.worlds.arena.physics import FORWARD, LEFT, RIGHT, WALL

    scenario = ROOT / "scenarios" / "phototaxis-obstacle.toml"
    world = fresh(scenario)
    a = world.arena
    a.set_pose(a.cfg.robot_radius + 0.05, 0.3, math.pi)
    seconds, kind = a.start(*a.motion(FORWARD))
    assert kind == WALL and seconds == pytest.approx(0.05 / a.cfg.speed, rel=1e-12)
    a.stop(seconds)  # touching the wall now
    state = round_trip(world.save_state())
    assert set(state["arena"]) == {"position", "angle", "lit", "perm", "box_log"}
    other = fresh(scenario)
    other.load_state(state)
    b = other.arena
    assert b.pose == a.pose and b.start(*b.motion(FORWARD)) == a.start(*a.motion(FORWARD)) == (0.0, WALL)
    for action, seconds in ((FORWARD, 0.5), (LEFT, 0.3), (FORWARD, 4.0), (RIGHT, 0.8), (FORWARD, 4.0)):
        contact = a.start(*a.motion(action))
        assert b.start(*b.motion(action)) == contact
        a.stop(min(seconds, contact[0]))
        b.stop(min(seconds, contact[0]))
        assert a.pose == b.pose
        assert a.bump_reflex() == b.bump_reflex()
        assert a.pose == b.pose and np.array_equal(a.sense(), b.sense())
