"""Rule evolution as tables: genealogy, ancestry, founders, class counts, a snapshot's rules, trials_frame,
and the commands that print and draw them (``ncs-des rules``, ``ncs-des plot --lineage``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ncs_des import analysis as an
from ncs_des.analysis.cells import maze_at
from ncs_des.analysis.genealogy import climb
from ncs_des.errors import HistoryError
from ncs_des.history.schema import TRIAL_DTYPES

from helpers import cli

REPO = Path(__file__).resolve().parents[1]
CONSTRUCT = REPO / "scenarios" / "woods1-nonstationary-constructivism.toml"
TRIALS, CHANGE = 300, 150
SETS = ("--set", f"run.trials={TRIALS}", "--set", "run.exploit_trials=30", "--set", "run.runs=2",
        "--set", "record.snapshot_every=100", "--set", f"changes.0.at_trial={CHANGE}",
        "--set", "record.flush_every=41", "--no-progress")  # fmt: skip


@pytest.fixture(scope="module")
def moved(tmp_path_factory):
    """Two short runs of Fig. 5's scenario (constructivism, the food moved at trial 150)."""
    folder = tmp_path_factory.mktemp("genealogy")
    done = cli(folder, "run", CONSTRUCT, "-o", "m.h5", *SETS)
    assert done.returncode == 0, done.stderr
    return folder / "m.h5"


def test_climb_finds_each_nodes_root_and_depth():
    """A hand-drawn forest: 0 <- 1 <- 2 <- 4, 0 <- 3; 5 alone; 6 <- 7 <- 8 <- 9 <- 10."""
    parent = np.array([-1, 0, 1, 0, 2, -1, -1, 6, 7, 8, 9])
    root, depth = climb(parent)
    assert root.tolist() == [0, 0, 0, 0, 0, 5, 6, 6, 6, 6, 6]
    assert depth.tolist() == [0, 1, 2, 1, 3, 0, 0, 1, 2, 3, 4]


@settings(max_examples=200, deadline=None)
@given(st.lists(st.integers(min_value=-1, max_value=10**6), min_size=1, max_size=300))
def test_climb_agrees_with_walking_each_chain(raw):
    """Any forest in which a parent comes before its child (as in a birth log): each node's root and
    depth are those of walking its chain one parent at a time."""
    parent = np.array([-1 if p < 0 or i == 0 else p % i for i, p in enumerate(raw)], dtype=np.int64)
    root, depth = climb(parent)
    for i in range(len(parent)):
        node, steps = i, 0
        while parent[node] >= 0:
            node, steps = parent[node], steps + 1
        assert (root[i], depth[i]) == (node, steps)


@pytest.mark.slow
def test_every_living_rules_ancestry_ends_at_a_founder(moved):
    for run in (0, 1):
        g = an.genealogy(moved, run)
        living = g.index[g["alive"]]
        assert set(living) == set(an.snapshots(moved, run)["ids"][-1].tolist())
        for rule in living[:: max(1, len(living) // 25)]:  # a spread of them, each walked by ancestry()
            line = an.ancestry(moved, run, int(rule))
            assert line.index[0] == rule and line["operator"].iloc[-1] in ("init", "cover")
            assert line["parent"].iloc[-1] == -1 and line["parent"].iloc[:-1].tolist() == line.index[1:].tolist()
            assert line["generation"].tolist() == list(range(len(line) - 1, -1, -1))
            assert (line.index[-1] == g.at[rule, "founder"]) and (np.diff(line["birth_trial"]) <= 0).all()


@pytest.mark.slow
def test_genealogy_deaths_agree_with_the_births_and_the_snapshots(moved):
    g = an.genealogy(moved, 0)
    b = an.births(moved, 0)
    assert g.index.tolist() == b["id"].tolist()
    dead = g[~g["alive"]]
    killers = g.loc[dead["replaced_by"]]
    assert (killers["birth_trial"].to_numpy() == dead["death_trial"].to_numpy()).all()
    assert (dead["lifetime"] == dead["death_trial"] - dead["birth_trial"]).all() and (dead["lifetime"] >= 0).all()
    assert g.loc[g["alive"], "lifetime"].isna().all() and g.loc[g["alive"], "death_trial"].isna().all()
    assert (g.loc[g["alive"], "lifetime_so_far"] == TRIALS - g.loc[g["alive"], "birth_trial"]).all()
    snaps = an.snapshots(moved, 0)
    for k, done in enumerate(snaps["trial"].tolist()):  # alive after trial t: the snapshot taken after t + 1 trials
        assert set(g.index[an.alive_after(g, done - 1)]) == set(snaps["ids"][k].tolist()), done


@pytest.mark.slow
def test_class_counts_by_hidden_rebuild_the_recorded_hidden_counts(moved):
    for run in (0, 1):
        counts = an.class_counts(moved, run, by="hidden")
        recorded = an.hidden_distribution(moved, [run])[0]
        assert counts.index.name == "trial" and len(counts) == TRIALS
        assert np.array_equal(counts.reindex(columns=range(recorded.shape[1]), fill_value=0).to_numpy(), recorded)
    by_operator = an.class_counts(moved, 0, by="operator")
    assert (by_operator.sum(axis=1) == 1000).all()  # the rule-base's size, every trial
    with pytest.raises(HistoryError, match="cannot count rules by 'lifetime'"):
        an.class_counts(moved, 0, by="lifetime")


@pytest.mark.slow
def test_founders_count_the_living_descendants(moved):
    g = an.genealogy(moved, 1)
    for trial in (None, CHANGE - 1, TRIALS - 1):
        f = an.founders(moved, 1, trial)
        alive = g[an.alive_after(g, trial)]
        assert f["alive"].sum() == len(alive) == 1000
        assert f["alive"].tolist() == sorted(f["alive"].tolist(), reverse=True)
        assert f.index.isin(g.index[g["parent"] == -1]).all()
        top = f.index[0]
        assert f.at[top, "alive"] == int((alive["founder"] == top).sum())
        assert f.at[top, "alive_hidden"] == pytest.approx(alive.loc[alive["founder"] == top, "hidden"].mean())


@pytest.mark.slow
def test_descendants_are_the_rules_whose_lines_pass_through_a_rule(moved):
    g = an.genealogy(moved, 0)
    founder = int(an.founders(moved, 0).index[0])
    below = an.descendants(moved, 0, founder)
    assert set(below.index) == set(g.index[(g["founder"] == founder) & (g.index != founder)])
    assert (below["generations"] == below["generation"]).all() and below["generations"].min() == 1
    middle = int(below.index[len(below) // 2])
    under = an.descendants(moved, 0, middle)
    for rule in under.index:  # each one's ancestry passes through ``middle``
        assert middle in an.ancestry(moved, 0, int(rule)).index
    assert (under["generations"] == under["generation"] - g.at[middle, "generation"]).all()


@pytest.mark.slow
def test_trials_frame_keeps_each_names_dtype(moved):
    frame = an.trials_frame(moved)
    assert list(frame.columns[:2]) == ["run", "trial"] and len(frame) == 2 * TRIALS
    assert frame["run"].tolist() == [0] * TRIALS + [1] * TRIALS and frame["trial"].tolist() == list(range(TRIALS)) * 2
    for name in an.trial_names(moved):
        assert frame[name].dtype == TRIAL_DTYPES.get(name, np.float64), name
        assert np.array_equal(frame.loc[frame["run"] == 1, name].to_numpy(), an.trials(moved, name, [1])[0]), name
    assert frame["exploit"].dtype == np.int8 and frame["exploit"].sum() == 2 * 30
    counts = an.hidden_distribution(moved, [0])[0]
    assert np.array_equal(frame.loc[frame["run"] == 0, [f"hidden_counts_{h}" for h in range(5)]].to_numpy(), counts)


def forward_by_hand(genes: dict, hidden: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The paper's MLP rule on one input, written out: sigmoid hidden nodes (bias last, the unconnected
    ones silent), sigmoid outputs (bias last); extra_node matching: the last output highest -> no match."""
    w_h, w_o = genes["genes/w_hidden"], genes["genes/w_out"]
    H = w_h.shape[1]
    h = 1 / (1 + np.exp(-(np.einsum("rhi,i->rh", w_h[:, :, :-1], x) + w_h[:, :, -1])))
    h *= np.arange(H)[None, :] < hidden[:, None]
    out = 1 / (1 + np.exp(-(np.einsum("roh,rh->ro", w_o[:, :, :H], h) + w_o[:, :, H])))
    best = out.argmax(axis=1)
    return np.where(best == out.shape[1] - 1, -1, best)


@pytest.mark.slow
def test_rules_advocacy_agrees_with_a_forward_pass_by_hand(moved):
    rules = an.rules(moved, 1, snapshot=1)
    snaps = an.snapshots(moved, 1)
    assert rules.attrs["trial"] == snaps["trial"][1] == 200
    assert rules.index.tolist() == snaps["ids"][1].tolist() and np.array_equal(rules["fitness"], snaps["fitness"][1])
    genes = {k: v[1] for k, v in snaps.items() if k.startswith("genes/")}
    cells = [c for c in rules.columns if c.startswith("act_")]
    assert len(cells) == 16  # Woods1's blank cells
    world, _, _ = maze_at(moved, 1, 1)
    for column in cells:
        r, c = (int(v) for v in column[5:].split("c"))
        expected = forward_by_hand(genes, snaps["hidden"][1], world.sensor((r, c)).astype(float))
        assert np.array_equal(rules[column].to_numpy(), expected), column
    assert np.array_equal(rules["matched"], (rules[cells].to_numpy() >= 0).sum(axis=1))
    assert rules["matched"].max() > 0
    g = an.genealogy(moved, 1)
    assert (rules["age"] == 200 - g.loc[rules.index, "birth_trial"].to_numpy()).all()
    assert (rules["generation"] == g.loc[rules.index, "generation"].to_numpy()).all()


@pytest.mark.slow
def test_rules_command_prints_the_fittest_first_and_csv_has_every_column(moved):
    done = cli(moved.parent, "rules", moved.name, "--run", "1", "--top", "5")
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert "5 of 1000 rules, fittest first" in lines[0] and lines[1].split()[:3] == ["id", "fitness", "mu"]
    ids = [int(line.split()[0]) for line in lines[2:7]]
    rules = an.rules(moved, 1)
    expected = rules.iloc[np.lexsort((rules.index.to_numpy(), -rules["fitness"].to_numpy()))].index[:5].tolist()
    assert ids == expected
    csv = cli(moved.parent, "rules", moved.name, "--run", "1", "--csv")
    frame = pd.read_csv(pd.io.common.StringIO(csv.stdout))
    assert len(frame) == 1000 and {"id", "fitness", "generation", "founder", "act_r0c0", "matched"} <= set(
        frame.columns
    )
    assert (
        frame["id"].tolist()
        == rules.iloc[np.lexsort((rules.index.to_numpy(), -rules["fitness"].to_numpy()))].index.tolist()
    )
    for args, message in ((("--snapshot", "9"), "snapshot 9 is out of range"),
                          (("--run", "7"), "no run 7 (runs: [0, 1])"),
                          (("--top", "0"), "--top 0: expected a whole number of rules, 1 or more")):  # fmt: skip
        bad = cli(moved.parent, "rules", moved.name, *args)
        assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and message in bad.stderr, bad.stderr


@pytest.mark.slow  # 3.5-7 s of CPU: the fast tier's heaviest (reproduce/checks/suite-times.txt)
def test_a_run_without_a_birth_log_is_one_line(tmp_path):
    done = cli(tmp_path, "run", CONSTRUCT, "-o", "off.h5", *SETS, "--set", "run.runs=1", "--set", "run.trials=40",
               "--set", "run.exploit_trials=5", "--set", "changes.0.at_trial=20",
               "--set", "record.births=false")  # fmt: skip
    assert done.returncode == 0, done.stderr
    with pytest.raises(HistoryError, match="run 0 has no birth log"):
        an.genealogy(tmp_path / "off.h5", 0)
    rules = an.rules(tmp_path / "off.h5", 0)  # the rest of the table is still there
    assert rules["generation"].isna().all() and rules["fitness"].notna().all()
    bad = cli(tmp_path, "plot", "off.h5", "--lineage")
    assert bad.returncode == 2 and "no birth log" in bad.stderr and "Traceback" not in bad.stderr


@pytest.mark.slow
def test_plot_lineage_draws_the_muller_plot_and_the_ancestry_tree(moved, tmp_path):
    done = cli(moved.parent, "plot", moved.name, "--lineage", "--run", "1", "--top", "6", "-o", tmp_path)
    assert done.returncode == 0, done.stderr
    for name in ("m-muller-run1.png", "m-ancestry-run1.png"):
        with open(tmp_path / name, "rb") as f:
            assert f.read(8) == b"\x89PNG\r\n\x1a\n", name
    from ncs_des.plotting.lineage import ancestry_lines

    g = an.genealogy(moved, 1)
    leaves = an.snapshots(moved, 1)["ids"][-1][:6].tolist()
    ids, y = ancestry_lines(g, leaves)
    expected = set()
    for leaf in leaves:
        expected |= set(an.ancestry(moved, 1, leaf).index)
    assert set(ids.tolist()) == expected and (y >= 0).all() and (y <= 5).all()

