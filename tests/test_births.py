"""The birth log (``runs/<i>/births``): one row per rule ever written, the whole genealogy with the snapshots."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest

from ncs_des import analysis as an
from ncs_des.learner.births import BIRTH_DTYPE, BirthLog
from ncs_des.rulebase import RuleBatch

from helpers import cli

REPO = Path(__file__).resolve().parents[1]
WOODS1 = REPO / "scenarios" / "woods1.toml"
PHOTOTAXIS = REPO / "scenarios" / "phototaxis.toml"
QUIET = ("--set", "run.runs=1", "--no-progress")


def history(path: Path, run: int = 0) -> dict:
    """The births, the trial counters and the final snapshot's ids of one run."""
    births = an.births(path, run)
    trials = {k: an.trials(path, k, [run])[0] for k in ("covers", "ga_events", "trial")}
    return {"births": births, "trials": trials, "alive": an.snapshots(path, run)["ids"][-1]}


@pytest.fixture(scope="module")
def woods(tmp_path_factory):
    folder = tmp_path_factory.mktemp("births")
    sets = ("--set", "run.trials=400", "--set", "run.exploit_trials=50", "--set", "record.flush_every=37", *QUIET)
    assert cli(folder, "run", WOODS1, "-o", "w.h5", *sets).returncode == 0
    assert cli(folder, "run", WOODS1, "-o", "off.h5", *sets, "--set", "record.births=false").returncode == 0
    return folder


@pytest.mark.slow
def test_a_short_run_has_a_complete_genealogy(woods):
    h = history(woods / "w.h5")
    b, alive = h["births"], h["alive"]
    ids = b["id"]
    assert np.array_equal(ids, np.arange(len(ids)))  # every id once, in the order they were given
    parent_of = dict(zip(ids.tolist(), b["parents"][:, 0].tolist(), strict=True))
    op = dict(zip(ids.tolist(), b["operator"].tolist(), strict=True))
    for rule in alive.tolist():  # every living rule's ancestry ends at a rule with no parents
        while parent_of[rule] != -1:
            rule = parent_of[rule]
        assert op[rule] in ("init", "cover")
    assert (b["parents"][:, 1] == -1).all()  # no crossover: one parent at most
    assert (b["parents"][b["operator"] != "ga", 0] == -1).all() and (b["parents"][b["operator"] == "ga", 0] >= 0).all()


@pytest.mark.slow
def test_births_per_operator_agree_with_the_runs_counters(woods):
    h = history(woods / "w.h5")
    b, t = h["births"], h["trials"]
    count = {name: int(np.sum(b["operator"] == name)) for name in ("init", "cover", "ga")}
    assert count["init"] == 1000  # the woods1 scenario's N
    assert count["cover"] == t["covers"].sum()  # one rule per covering event
    assert count["ga"] == 2 * t["ga_events"].sum() > 0  # two offspring per GA event
    assert count["init"] + count["cover"] + count["ga"] == len(b["id"])
    per_trial = np.bincount(b["trial"][b["operator"] == "ga"], minlength=len(t["trial"]))
    assert np.array_equal(per_trial, 2 * t["ga_events"])  # each in the trial it happened in


@pytest.mark.slow
def test_every_death_is_a_births_replaced_rule(woods):
    h = history(woods / "w.h5")
    b, alive = h["births"], h["alive"]
    dead = b["replaced_id"][b["replaced_id"] >= 0]
    assert len(np.unique(dead)) == len(dead)  # a rule dies once
    assert np.isin(dead, b["id"]).all()
    assert np.array_equal(np.sort(np.setdiff1d(b["id"], dead)), np.sort(alive))  # the living are the born not dead
    init = b["operator"] == "init"
    assert (b["replaced_id"][init] == -1).all() and np.isnan(b["replaced_fitness"][init]).all()
    assert (b["replaced_id"][~init] >= 0).all()  # after seeding every newcomer overwrites a rule
    born_at = dict(zip(b["id"].tolist(), b["step"].tolist(), strict=True))
    assert all(born_at[d] <= s for d, s in zip(dead.tolist(), b["step"][b["replaced_id"] >= 0].tolist(), strict=True))


@pytest.mark.slow
def test_the_birth_log_changes_no_result_and_can_be_turned_off(woods):
    with h5py.File(woods / "w.h5", "r") as on, h5py.File(woods / "off.h5", "r") as off:
        assert "births" in on["runs/0"] and "births" not in off["runs/0"] and an.births(woods / "off.h5", 0) == {}
        for name, ds in off["runs/0/trials"].items():
            assert np.array_equal(ds[()], on["runs/0/trials"][name][()]), name
        for name in ("ids", "fitness", "parents"):
            assert np.array_equal(off["runs/0/snapshots"][name][()], on["runs/0/snapshots"][name][()])


def test_trial_end_ga_births_belong_to_their_trial(tmp_path):
    sets = ("--set", "run.trials=6", "--set", "learner.population=60", *QUIET)
    assert cli(tmp_path, "run", PHOTOTAXIS, "-o", "p.h5", *sets).returncode == 0
    h = history(tmp_path / "p.h5")
    b = h["births"]
    ga = b["operator"] == "ga"
    assert np.array_equal(np.bincount(b["trial"][ga], minlength=6), [4] * 6)  # 2 invocations x 2 offspring a trial
    assert (b["fitness"][ga] > 0).all() and (b["mu"] <= 0.01).all()  # the robot's mu cap holds at birth


def batch(fitness):
    """Two offspring with known traits, hidden counts and parents (no genome: the log never reads it)."""
    traits = np.array([fitness, [0.1, 0.2], [0.3, 0.4], [0.5, 0.6]], dtype=float)
    return RuleBatch(None, None, traits, np.array([3, 4]), np.array([[7, -1], [8, -1]]))


def test_a_newcomer_overwriting_one_of_its_own_batch_records_that_one_as_replaced():
    """Two offspring, ids 10 and 11, both onto row 5 (held by rule 3, fitness 2.0):
    the first replaces rule 3, the second replaces the first (fitness 1.5)."""
    log = BirthLog()
    log.add(
        np.array([5, 5]),
        batch([1.5, 2.5]),
        "ga",
        trial=4,
        step=99,
        first_id=10,
        replaced=(np.array([3, 3]), np.array([2.0, 2.0])),
    )
    rows = log.drain()
    assert rows.dtype == BIRTH_DTYPE
    assert rows["id"].tolist() == [10, 11] and rows["replaced_id"].tolist() == [3, 10]
    assert rows["replaced_fitness"].tolist() == [2.0, 1.5]
    assert (
        rows["operator"].tolist() == [b"ga", b"ga"]
        and rows["trial"].tolist() == [4, 4]
        and rows["row"].tolist() == [5, 5]
    )
    assert rows["parents"].tolist() == [[7, -1], [8, -1]] and rows["hidden"].tolist() == [3, 4]
    assert rows["mu"].tolist() == [0.1, 0.2] and rows["omega"].tolist() == [0.5, 0.6]
    assert len(log.drain()) == 0  # drained


def test_an_operator_name_longer_than_the_log_holds_is_refused(build):
    """A plugin's name for the rules it writes must fit the log's field (32 bytes of UTF-8): not cut silently."""
    _, _, learner = build()
    learner.births.enabled = True
    fits = "é" * 16  # 32 bytes
    learner.replace(learner.new_rules(1), operator=fits)
    assert learner.births.drain()["operator"][0].decode("utf-8") == fits
    with pytest.raises(ValueError, match=r"operator name 'ééé.*' is longer than 32 bytes of UTF-8"):
        learner.replace(learner.new_rules(1), operator=fits + "x")
