"""Rule-bases carried from one run to another: ``ncs-des export`` writes a
rule-base file from a history's snapshot, ``[learner] init_from`` starts a run
from one (checked against the scenario, parsed as data only)."""

import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ncs_des.config.loading import load
from ncs_des.errors import HistoryError, ScenarioError
from ncs_des.history import reader
from ncs_des.history.rulefile import FORMAT, read_rule_file, write_rule_file
from ncs_des.runs.build import build_run
from ncs_des.runs.initial import chosen_rows

from helpers import cli

REPO = Path(__file__).resolve().parents[1]
WOODS1 = REPO / "scenarios" / "woods1.toml"
PHOTOTAXIS = REPO / "scenarios" / "phototaxis.toml"
SHORT = ["run.runs=1", "run.exploit_trials=0"]
PER_RULE = ("fitness", "mu", "psi", "omega", "hidden")


def sets(*overrides):
    return [a for o in overrides for a in ("--set", o)]


def learner_of(scenario, *overrides):
    return build_run(load(scenario, list(overrides)), 0).learner


def started_arrays(learner) -> dict:
    """What a started run's rule-base holds, by the rule-file's names (no lineage)."""
    return {k: np.array(v) for k, v in learner.pop.state().items() if k not in ("ids", "parents", "birth")}


# ------------------------------------------------------------- hand-built files (no run)
def woods1_facts(learner) -> dict:
    pop = learner.pop
    return {"rules": pop.size, "representation": "ncs-des:mlp", "n_inputs": 16, "n_actions": 8, "n_outputs": 9,
            "hidden_max": 4, "genes": {"w_hidden": [4, 17], "w_out": [9, 5]}, "traits": [], "world_kind": "grid"}


@pytest.fixture(scope="module")
def small():
    """A learner of woods1 with 20 rules: its rule-base written as a rule-base file by hand."""
    return learner_of(WOODS1, "learner.population=20")


def hand_file(path, learner, facts=None, arrays=None) -> Path:
    state = {k: np.array(v) for k, v in learner.pop.state().items()}
    return write_rule_file(path, arrays or state, facts or woods1_facts(learner), "title = 'x'", "{}")


def test_a_hand_built_file_reads_back_exactly(small, tmp_path):
    path = hand_file(tmp_path / "r.h5", small)
    rules = read_rule_file(path)
    assert rules.size == 20 and rules.facts["genes"] == {"w_hidden": (4, 17), "w_out": (9, 5)}
    for name, value in small.pop.state().items():
        assert rules.arrays[name].dtype == value.dtype and np.array_equal(rules.arrays[name], value), name
    with h5py.File(path) as f:
        assert f.attrs["format"] == FORMAT and f.attrs["format_version"] == 1


def test_a_run_starts_from_the_files_rules(small, tmp_path):
    path = hand_file(tmp_path / "r.h5", small)
    started = learner_of(WOODS1, "learner.population=20", f"learner.init_from={path}")
    for name, value in started_arrays(started).items():
        assert np.array_equal(value, small.pop.state()[name]), name
    # every rule a founder: fresh ids, no parents, birth step 0
    assert started.pop.ids.tolist() == list(range(20)) and (started.pop.parents == -1).all()
    assert (started.pop.birth == 0).all() and started.pop.next_id == 20


def test_the_random_stream_is_where_it_is_without_init_from(small, tmp_path):
    path = hand_file(tmp_path / "r.h5", small)
    plain = learner_of(WOODS1, "learner.population=20", "run.seed=7")
    started = learner_of(WOODS1, "learner.population=20", "run.seed=7", f"learner.init_from={path}")
    assert plain.rng.bit_generator.state == started.rng.bit_generator.state


def test_a_larger_file_gives_its_fittest_rules_a_smaller_one_keeps_seeded_rules(small, tmp_path):
    fitness = np.array([5.0, 1.0, 9.0, 5.0, 2.0, 7.0, 5.0, 0.5, 3.0, 4.0] * 2)
    assert chosen_rows(fitness, 25).tolist() == list(range(20))
    # the 5 fittest: 9 (row 2), 9 (row 12), 7 (5), 7 (15), then the first 5.0 (row 0): in the file's order
    assert chosen_rows(fitness, 5).tolist() == [0, 2, 5, 12, 15]
    state = {k: np.array(v) for k, v in small.pop.state().items()}
    state["fitness"] = fitness
    path = hand_file(tmp_path / "r.h5", small, arrays=state)
    fewer = learner_of(WOODS1, "learner.population=5", f"learner.init_from={path}")
    assert fewer.pop.fitness.tolist() == [5.0, 9.0, 7.0, 9.0, 7.0]
    assert np.array_equal(fewer.pop.genes["w_out"], state["genes/w_out"][[0, 2, 5, 12, 15]])
    more = learner_of(WOODS1, "learner.population=30", f"learner.init_from={path}")
    seeded = learner_of(WOODS1, "learner.population=30")
    assert np.array_equal(more.pop.genome[:20], small.pop.genome) and more.pop.fitness[:20].tolist() == list(fitness)
    assert np.array_equal(more.pop.genome[20:], seeded.pop.genome[20:])  # rows after: the seeded rules
    assert np.array_equal(more.pop.traits[:, 20:], seeded.pop.traits[:, 20:])


def refusal(scenario, *overrides) -> str:
    with pytest.raises(ScenarioError) as caught:
        learner_of(scenario, *overrides)
    return str(caught.value)


def test_each_difference_from_the_scenario_is_one_line(small, tmp_path):
    path = hand_file(tmp_path / "r.h5", small)
    lines = refusal(WOODS1, "learner.population=20", "learner.hidden_max=5", f"learner.init_from={path}").split("\n")
    where = f"{WOODS1}: learner.init_from: {path}"
    assert lines == [f"{where}: hidden_max: the file's 4, the scenario's 5",
                     f"{where}: genes.w_hidden: the file's (4, 17), the scenario's (5, 17)",
                     f"{where}: genes.w_out: the file's (9, 5), the scenario's (9, 6)"]  # fmt: skip
    lines = refusal(PHOTOTAXIS, f"learner.init_from={path}").split("\n")
    where = f"{PHOTOTAXIS}: learner.init_from: {path}"
    assert lines[:5] == [f"{where}: representation: the file's 'ncs-des:mlp', the scenario's 'ncs-des:rbf'",
                         f"{where}: n_inputs: the file's 16, the scenario's 3",
                         f"{where}: n_actions: the file's 8, the scenario's 3",
                         f"{where}: n_outputs: the file's 9, the scenario's 3",
                         f"{where}: hidden_max: the file's 4, the scenario's 5"]  # fmt: skip
    assert f"{where}: genes.centres: the file's absent, the scenario's (5, 3)" in lines
    assert f"{where}: genes.w_hidden: the file's (4, 17), the scenario's absent" in lines
    # the accuracy-based NCS declares per-rule traits the file has not
    line = refusal(REPO / "scenarios" / "woods1-accuracy.toml", "learner.population=20", f"learner.init_from={path}")
    assert line.startswith(f"{REPO / 'scenarios' / 'woods1-accuracy.toml'}: learner.init_from: {path}: traits: "
                           "the file's [], the scenario's ['accuracy', ")  # fmt: skip
    assert "\n" not in line


def test_the_path_is_relative_to_the_scenarios_folder(small, tmp_path):
    hand_file(tmp_path / "r.h5", small)
    (tmp_path / "s.toml").write_text(WOODS1.read_text() + "\n", encoding="utf-8")
    text = (tmp_path / "s.toml").read_text().replace("population = 1000", 'population = 20\ninit_from = "r.h5"')
    (tmp_path / "s.toml").write_text(text, encoding="utf-8")
    started = learner_of(tmp_path / "s.toml")
    assert np.array_equal(started.pop.genome, small.pop.genome)
    from ncs_des.runs.inputs import input_files

    assert tmp_path / "r.h5" in input_files(load(tmp_path / "s.toml"))


# ------------------------------------------------------------- damaged and malicious files
def corrupt(path, edit) -> None:
    with h5py.File(path, "a") as f:
        edit(f)


def replace(name, data):
    def edit(f):
        if name in f:
            del f[name]
        f[name] = data

    return edit


def set_attr(name, value):
    def edit(f):
        f.attrs[name] = value

    return edit


def delete(name, attr=False):
    def edit(f):
        if attr:
            del f.attrs[name]
        else:
            del f[name]

    return edit


def huge(f):
    del f["rules/genes/w_out"]
    f.create_dataset("rules/genes/w_out", shape=(20, 9, 5, 10**7), dtype="f8")  # never written: no storage


def huge_rules(f):
    f.attrs["rules"] = 10**7
    for name in ("fitness", "mu", "psi", "omega"):
        del f[f"rules/{name}"]
        f.create_dataset(f"rules/{name}", shape=(10**7,), dtype="f8")


def external(f):
    del f["rules/fitness"]
    f["rules/fitness"] = h5py.ExternalLink("/etc/passwd", "/x")


NAN = np.full(20, np.nan)
CASES = {
    "strings for fitness": (replace("rules/fitness", np.array(["a"] * 20, dtype="S1")),
                            "/rules/fitness holds values of type |S1, expected floating-point numbers"),
    "ints for mu": (replace("rules/mu", np.zeros(20, dtype=np.int64)),
                    "/rules/mu holds values of type int64, expected floating-point numbers"),
    "floats for hidden": (replace("rules/hidden", np.zeros(20)),
                          "/rules/hidden holds values of type float64, expected whole numbers"),
    "NaN fitness": (replace("rules/fitness", NAN), "/rules/fitness holds a NaN or infinite value"),
    "infinite gene": (replace("rules/genes/w_out", np.full((20, 9, 5), np.inf)),
                      "/rules/genes/w_out holds a NaN or infinite value"),
    "short fitness": (replace("rules/fitness", np.zeros(19)), "/rules/fitness has shape (19,), expected (20,)"),
    "wrong gene shape": (replace("rules/genes/w_out", np.zeros((20, 5, 9))),
                         "/rules/genes/w_out has shape (20, 5, 9), expected (20, 9, 5)"),
    "missing dataset": (delete("rules/psi"), "no dataset /rules/psi"),
    "missing group": (delete("rules"), "no group /rules"),
    "extra gene": (replace("rules/genes/extra", np.zeros((20, 2))),
                   "/rules/genes holds ['extra', 'w_hidden', 'w_out'], expected ['w_hidden', 'w_out']"),
    "hidden beyond hidden_max": (replace("rules/hidden", np.full(20, 9)), "/rules/hidden holds 9 .. 9, expected"),
    "rate above 1": (replace("rules/omega", np.full(20, 1.5)), "/rules/omega holds 1.5 .. 1.5, expected rates"),
    "huge shape": (huge, "/rules/genes/w_out has shape (20, 9, 5, 10000000), expected (20, 9, 5)"),
    "huge declared rule count": (huge_rules, "/rules/hidden has shape (20,), expected (10000000,)"),
    "rule count beyond the limit": (set_attr("rules", 10**9), "root attribute rules is 1000000000, expected"),
    "negative inputs": (set_attr("n_inputs", -3), "root attribute n_inputs is -3, expected a whole number"),
    "genes not JSON": (set_attr("genes", "{nope"), "root attribute genes is not JSON text of a dict"),
    "genes of a bad shape": (set_attr("genes", json.dumps({"w_out": [9, -5]})), "root attribute genes: 'w_out'"),
    "traits not a list": (set_attr("traits", json.dumps({"a": 1})), "root attribute traits is not JSON text"),
    "another format": (set_attr("format", "ncs-des-history"), "not an ncs-des rule-base file"),
    "a later version": (set_attr("format_version", 2), "rule-base format_version 2 is not one this reader knows"),
    "no representation": (delete("representation", attr=True), "root attribute representation is missing"),
    "an external link": (external, "/rules/fitness is a link to another file"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_a_damaged_file_is_one_line(case, small, tmp_path):
    path = hand_file(tmp_path / "r.h5", small)
    edit, expected = CASES[case]
    corrupt(path, edit)
    with pytest.raises(HistoryError) as caught:
        read_rule_file(path)
    message = str(caught.value)
    assert message.startswith(f"{path}: ") and expected in message and "\n" not in message, message
    line = refusal(WOODS1, "learner.population=20", f"learner.init_from={path}")
    assert line == f"{WOODS1}: learner.init_from: {message}"


def test_not_a_file_not_hdf5(tmp_path):
    (tmp_path / "t.h5").write_text("not hdf5")
    for path, expected in ((tmp_path / "none.h5", "no such rule-base file"), (tmp_path, "not a regular file"),
                           (tmp_path / "t.h5", "not an HDF5 file")):  # fmt: skip
        with pytest.raises(HistoryError, match=expected):
            read_rule_file(path)


VALUES = st.one_of(
    st.integers(-(2**63), 2**63 - 1), st.floats(allow_nan=True),
    st.text(st.characters(exclude_characters="\x00"), max_size=30),  # (h5py cannot store a NUL in an attribute)
    st.lists(st.integers(-5, 30), max_size=4).map(json.dumps), st.dictionaries(
        st.sampled_from(["w_hidden", "w_out", "x", "1a"]), st.lists(st.integers(-2, 20), max_size=4)).map(json.dumps),
)  # fmt: skip
ATTRS = ["rules", "n_inputs", "n_actions", "n_outputs", "hidden_max", "genes", "traits", "representation",
         "format_version", "source_run"]
DATASETS = ["rules/fitness", "rules/mu", "rules/hidden", "rules/parents", "rules/genes/w_out", "rules/ids"]
ARRAYS = st.tuples(st.sampled_from(["f8", "f4", "i8", "u8", "i1", "S3", "bool"]),
                   st.lists(st.integers(0, 25), min_size=0, max_size=3), st.sampled_from([0.0, 1.0, np.nan, 7.0]))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(attrs=st.dictionaries(st.sampled_from(ATTRS), VALUES, max_size=3),
       datasets=st.dictionaries(st.sampled_from(DATASETS), ARRAYS, max_size=2))
def test_fuzzed_files_are_read_or_refused_in_one_line(small, tmp_path, attrs, datasets):
    path = hand_file(tmp_path / "fuzz.h5", small)
    with h5py.File(path, "a") as f:
        for name, value in attrs.items():
            f.attrs[name] = value
        for name, (dtype, shape, fill) in datasets.items():
            del f[name]
            with np.errstate(invalid="ignore"):  # NaN cast to an integer type: whatever it becomes
                f[name] = np.full(shape, fill).astype(dtype) if dtype != "S3" else np.full(shape, b"abc")
    try:
        rules = read_rule_file(path)
    except HistoryError as exc:
        assert str(exc).startswith(f"{path}: ") and "\n" not in str(exc)
        return
    for name, value in rules.arrays.items():  # read: then every array is as the layout says
        assert value.dtype in (np.float64, np.int64) and value.shape[0] == rules.size, name
        assert np.isfinite(value).all()


# ------------------------------------------------------------- from real runs
@pytest.fixture(scope="module")
def woods1_run(tmp_path_factory):
    """A 30-trial Woods1 run in process, and its final snapshot exported."""
    folder = tmp_path_factory.mktemp("woods1")
    done = cli(folder, "run", WOODS1, "-o", "w.h5", "--no-progress", *sets(*SHORT, "run.trials=30"))
    assert done.returncode == 0, done.stderr
    done = cli(folder, "export", "w.h5", "-o", "rules.h5")
    assert done.returncode == 0, done.stderr
    assert done.stdout == "wrote rules.h5: 1000 rules of run 0, snapshot 0 (after trial 30) of w.h5\n"
    return folder


@pytest.mark.slow
def test_export_holds_the_snapshot_and_its_provenance(woods1_run):
    history, path = woods1_run / "w.h5", woods1_run / "rules.h5"
    rules = read_rule_file(path)
    snaps = reader.snapshots(history, 0)
    for name, value in rules.arrays.items():
        assert value.dtype == snaps[name].dtype and np.array_equal(value, snaps[name][-1]), name
    f = rules.facts
    assert (f["rules"], f["n_inputs"], f["n_actions"], f["n_outputs"], f["hidden_max"]) == (1000, 16, 8, 9, 4)
    assert f["representation"] == "ncs-des:mlp" and f["world_kind"] == "grid" and f["traits"] == []
    assert (f["source_run"], f["source_snapshot"], f["source_trial"]) == (0, 0, 30)
    assert f["source_step"] == int(snaps["step"][-1]) and f["source_history"] == str(history.resolve())
    assert f["source_sha256"] == hashlib.sha256(history.read_bytes()).hexdigest()
    assert f["plugins"] == reader.plugins_used(history) and f["created"].endswith("Z")
    assert rules.scenario == reader.scenario_text(history)
    assert json.loads(rules.scenario_resolved) == reader.resolved_scenario(history)


@pytest.mark.slow
def test_a_run_from_the_export_starts_from_its_arrays_exactly(woods1_run):
    path = woods1_run / "rules.h5"
    exported = read_rule_file(path).arrays
    started = learner_of(WOODS1, f"learner.init_from={path}")
    for name, value in started_arrays(started).items():
        assert np.array_equal(value, exported[name]), name


@pytest.mark.slow
def test_export_refusals_are_one_line(woods1_run):
    def error(*args):
        done = cli(woods1_run, "export", *args)
        assert done.returncode == 2 and done.stderr.count("\n") == 1, done.stderr
        return done.stderr.removeprefix("ncs-des: error: ").strip()

    assert error("w.h5", "-o", "rules.h5") == "rules.h5: exists; pass --force to replace it"
    assert error("w.h5", "--run", "3", "-o", "x.h5") == "w.h5: no run 3 (runs: [0])"
    assert error("w.h5", "--snapshot", "4", "-o", "x.h5") == ("w.h5: snapshot 4 is out of range: run 0 has 1 "
                                                              "snapshot (indices 0..0, or negative from the end)")
    assert error("nope.h5", "-o", "x.h5") == "nope.h5: no such history file"
    assert error("rules.h5", "-o", "x.h5").startswith("rules.h5: not an ncs-des history")
    assert error("w.h5", "-o", "w.h5") == "w.h5: is the history being exported; choose another -o"
    assert error("w.h5", "-o", "no/x.h5") == "no/x.h5: folder 'no' does not exist"
    assert not (woods1_run / "x.h5").exists()
    assert cli(woods1_run, "export", "w.h5", "-o", "rules.h5", "--force").returncode == 0
    assert np.array_equal(read_rule_file(woods1_run / "rules.h5").arrays["fitness"],
                          reader.snapshots(woods1_run / "w.h5", 0)["fitness"][-1])


@pytest.mark.slow
def test_a_run_will_not_write_over_its_rule_base(woods1_run):
    done = cli(woods1_run, "run", WOODS1, "-o", "rules.h5", *sets(*SHORT, "run.trials=2",
                                                                  f"learner.init_from={woods1_run / 'rules.h5'}"))
    assert done.returncode == 2 and "would overwrite" in done.stderr and done.stderr.count("\n") == 1, done.stderr


@pytest.mark.slow
def test_phototaxis_from_an_export_is_deterministic_and_recorded(tmp_path):
    args = sets(*SHORT, "run.trials=3")
    assert cli(tmp_path, "run", PHOTOTAXIS, "-o", "p.h5", "--no-progress", *args).returncode == 0
    assert cli(tmp_path, "export", "p.h5", "-o", "rules.h5").returncode == 0
    rules = tmp_path / "rules.h5"
    for out in ("a.h5", "b.h5"):
        done = cli(tmp_path, "run", PHOTOTAXIS, "-o", out, "--no-progress", *args,
                   *sets(f"learner.init_from={rules}"))  # fmt: skip
        assert done.returncode == 0, done.stderr
    a, b = (reader.snapshots(tmp_path / n, 0) for n in ("a.h5", "b.h5"))
    assert a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)
    for name in reader.trial_names(tmp_path / "a.h5"):
        assert np.array_equal(reader.trials(tmp_path / "a.h5", name), reader.trials(tmp_path / "b.h5", name),
                              equal_nan=True), name  # fmt: skip
    # the start differs from a seeded one: the first trial's rule-base is the export's
    births = reader.births(tmp_path / "a.h5", 0)
    first = births["operator"] == "init"
    assert first.sum() == 1000 and np.array_equal(births["fitness"][first], read_rule_file(rules).arrays["fitness"])
    with h5py.File(tmp_path / "a.h5") as f:
        record = json.loads(f.attrs["init_from"])
        inputs = json.loads(f.attrs["inputs"])
    assert record["sha256"] == hashlib.sha256(rules.read_bytes()).hexdigest() == inputs[str(rules)]
    assert record["source_trial"] == 3 and record["source_history"] == str((tmp_path / "p.h5").resolve())
    with h5py.File(tmp_path / "p.h5") as f:
        assert "init_from" not in f.attrs  # a run without init_from: no attribute


@pytest.mark.slow
def test_resume_refuses_a_changed_rule_base_and_continues_with_the_same(small, tmp_path):
    """The rule-base file is an input of the run: a stopped run resumes only while it is unchanged,
    and then ends as the run that was never stopped."""
    rules = hand_file(tmp_path / "r.h5", small)
    kept = rules.read_bytes()
    args = ["run", WOODS1, "--no-progress", *sets("run.runs=1", "run.trials=400", "run.exploit_trials=0",
                                                    "learner.population=20", "record.flush_every=10",
                                                    f"learner.init_from={rules}")]  # fmt: skip
    assert cli(tmp_path, *args, "-o", "straight.h5").returncode == 0
    proc = subprocess.Popen([sys.executable, "-m", "ncs_des", *map(str, args), "-o", "k.h5"], cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.monotonic() + 60
    while not list(tmp_path.glob("k.h5.partial/runs/0/seg-*")) and proc.poll() is None:
        assert time.monotonic() < deadline, "no segment written in 60 s"
        time.sleep(0.01)  # (polling a state: the first flushed segment)
    os.killpg(proc.pid, signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    if proc.returncode == 0:  # finished before the signal came: nothing to resume on this machine
        pytest.skip("the run finished before it could be stopped")
    assert proc.returncode == 143, err
    with h5py.File(rules, "a") as f:
        f.attrs["note"] = "changed"
    done = cli(tmp_path, *args, "-o", "k.h5", "--resume")
    assert done.returncode == 2 and f"the input {rules} has changed since it started" in done.stderr, done.stderr
    rules.write_bytes(kept)
    done = cli(tmp_path, *args, "-o", "k.h5", "--resume")
    assert done.returncode == 0, done.stderr
    for name in reader.trial_names(tmp_path / "straight.h5"):
        assert np.array_equal(reader.trials(tmp_path / "k.h5", name), reader.trials(tmp_path / "straight.h5", name),
                              equal_nan=True), name  # fmt: skip
