"""``ncs_des.cells`` and ``ncs-des cells``: the final rule-base, cell by cell.

Histories are made with the real CLI (a subprocess, as a user would), from a
copy of scenarios/woods1.toml shrunk with ``--set``; the tests then rebuild
the learner from the file and check the per-cell report against numpy
recomputations done here.
"""

from __future__ import annotations

import json
import os
import re
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest

from ncs_des import analysis
from ncs_des.analysis.cells import cell_report, format_grid, is_optimal, maze_at
from ncs_des.analysis.rebuild import rebuild
from ncs_des.errors import HistoryError
from ncs_des.history.reader import resolved_scenario
from ncs_des.worlds.grid import BLANK, FOOD, MOVE_NAMES, TREE

from helpers import assert_usage_error, cli

REPO = Path(__file__).resolve().parents[1]
WOODS1 = REPO / "scenarios" / "woods1.toml"
SMALL = (
    "run.trials=1500", "run.exploit_trials=0", "run.runs=1", "learner.population=300", "record.snapshot_every=500",
)
CHANGE = '\n[[changes]]\nat_trial = 700\nkind = "move_food"\nto = [1, 1]\n'
FOOD_CELL = (1, 3)
WIDTH = 8  # a Woods1 grid cell: 7 characters ("SE 4.0*") and one space


def make_history(folder: Path, name: str, sets=SMALL, extra_text: str = "", map_text: str | None = None) -> Path:
    """Run the CLI on woods1.toml (+ ``extra_text``) in ``folder``; return the history path."""
    text = WOODS1.read_text(encoding="utf-8") + extra_text
    if map_text is not None:
        (folder / "maze.txt").write_text(map_text, encoding="utf-8")
        text = text.replace('map = "woods1"', 'map = "maze.txt"')
        assert 'map = "maze.txt"' in text, "scenario template changed"
    (folder / f"{name}.toml").write_text(text, encoding="utf-8")
    args = ["run", f"{name}.toml", "-o", f"{name}.h5", "--no-progress"]
    for s in sets:
        args += ["--set", s]
    proc = cli(folder, *args)
    assert proc.returncode == 0, proc.stderr
    return folder / f"{name}.h5"


@pytest.fixture(scope="module")
def hist(tmp_path_factory):
    return make_history(tmp_path_factory.mktemp("cells"), "h")


@pytest.fixture(scope="module")
def nonstationary(tmp_path_factory):
    return make_history(tmp_path_factory.mktemp("cells-ns"), "ns", extra_text=CHANGE)


@pytest.fixture(scope="module")
def final(hist):
    return rebuild(hist)


@pytest.fixture(scope="module")
def report(final):
    world, learner, _ = final
    return cell_report(world, learner)


def forward_advocacy(pop, x):
    """Each rule's advocated action for input ``x`` (-1: no match), by hand:
    sigmoid MLP over the connected hidden nodes, last output = "not for me"."""
    w_h, w_o = pop.genes["w_hidden"], pop.genes["w_out"]  # (P, H, I+1), (P, O, H+1)
    H = w_h.shape[1]
    sig = lambda z: 1.0 / (1.0 + np.exp(-z))  # noqa: E731
    h = sig(np.einsum("phi,i->ph", w_h[:, :, :-1], x) + w_h[:, :, -1])
    h = h * (np.arange(H)[None, :] < pop.hidden[:, None])
    out = sig(np.einsum("poh,ph->po", w_o[:, :, :H], h) + w_o[:, :, H])
    best = out.argmax(axis=1)
    return np.where(best == out.shape[1] - 1, -1, best)


# ------------------------------------------------------------------ rebuild
@pytest.mark.slow
def test_rebuild_final_snapshot_is_the_population(hist, final):
    world, learner, trial = final
    assert trial == 1500
    snaps = analysis.snapshots(hist, 0)
    pop = learner.pop
    np.testing.assert_array_equal(pop.fitness, snaps["fitness"][-1])
    np.testing.assert_array_equal(pop.hidden, snaps["hidden"][-1])
    for k in ("mu", "psi", "omega", "ids", "parents", "birth"):
        np.testing.assert_array_equal(getattr(pop, k), snaps[k][-1], err_msg=k)
    for name, sl in pop.layout.slices.items():  # the genome itself, not only the views
        np.testing.assert_array_equal(pop.genome[:, sl], snaps[f"genes/{name}"][-1].reshape(pop.size, -1), err_msg=name)
    assert not np.allclose(snaps["fitness"][-1], 20.0), "the snapshot should be a learned rule-base"
    assert world.grid[FOOD_CELL] == FOOD


@pytest.mark.slow
def test_rebuild_first_snapshot(hist):
    _, learner, trial = rebuild(hist, snapshot=0)
    assert trial == 500
    snaps = analysis.snapshots(hist, 0)
    np.testing.assert_array_equal(learner.pop.fitness, snaps["fitness"][0])
    np.testing.assert_array_equal(learner.pop.genes["w_out"], snaps["genes/w_out"][0])
    assert rebuild(hist, snapshot=-3)[2] == 500


@pytest.mark.slow
def test_rebuild_snapshot_out_of_range(hist):
    with pytest.raises(HistoryError, match=r"h\.h5.*snapshot 3.*3 snapshots"):
        rebuild(hist, snapshot=3)
    with pytest.raises(HistoryError, match=r"h\.h5"):
        rebuild(hist, snapshot=-4)


@pytest.mark.slow
def test_rebuild_unknown_run(hist):
    with pytest.raises(HistoryError, match=r"h\.h5.*no run 5"):
        rebuild(hist, run=5)


@pytest.mark.slow
def test_rebuild_non_grid_world(hist, monkeypatch):
    import ncs_des.analysis.rebuild as rebuilding

    real = rebuilding.build_run

    def no_cells(loaded, index, observers=(), **kw):
        world, pm, learner = real(loaded, index, observers, **kw)
        return object(), pm, learner

    monkeypatch.setattr(rebuilding, "build_run", no_cells)
    with pytest.raises(HistoryError, match=r"h\.h5.*not a grid maze"):
        maze_at(hist)


def test_history_holds_its_map_and_reads_no_path(tmp_path):
    """The map is in the history: a copy elsewhere, with the map file gone,
    rebuilds the same maze; a history whose scenario names a path and holds no
    map (an older one) is refused without reading that path."""
    sets = ("run.trials=60", "run.exploit_trials=0", "run.runs=1", "learner.population=50")
    maze = (REPO / "ncs_des/worlds/grid/maps/woods1.txt").read_text()
    path = make_history(tmp_path, "m", sets, map_text=maze)
    world, _, trial = rebuild(path)
    assert trial == 60 and len(world.blank_cells) == 16
    assert resolved_scenario(path)["world"]["map_text"] == maze
    moved = tmp_path / "elsewhere"
    moved.mkdir()
    shutil.copy(path, moved / "m.h5")
    (tmp_path / "maze.txt").unlink()
    again, _, _ = rebuild(moved / "m.h5")
    assert (again.grid == world.grid).all()

    # an older history: the resolved scenario names a path and holds no map text
    old = moved / "old.h5"
    shutil.copy(path, old)
    with h5py.File(old, "r+") as f:
        resolved = json.loads(f["scenario_resolved"][()])
        resolved["world"]["map_text"] = None
        resolved["world"]["map"] = "/etc/passwd"
        del f["scenario_resolved"]
        f["scenario_resolved"] = json.dumps(resolved)
    reads = []
    real_open = os.open
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(os, "open", lambda p, *a, **k: reads.append(str(p)) or real_open(p, *a, **k))
        with pytest.raises(HistoryError, match=r"old\.h5.*'/etc/passwd' is not a built-in map.*never read from a path"):
            rebuild(old)
    assert "/etc/passwd" not in reads


# -------------------------------------------------------------- cell_report
@pytest.mark.slow
def test_report_covers_every_blank_cell(final, report):
    world, learner, _ = final
    assert len(report) == 16
    assert [e["cell"] for e in report] == world.blank_cells
    for e in report:
        assert -1 <= e["action"] <= 7
        assert e["action_name"] == (MOVE_NAMES[e["action"]] if e["action"] >= 0 else "-")
        acts = forward_advocacy(learner.pop, world.sensor(e["cell"]))
        assert e["match_size"] == int((acts >= 0).sum()), e["cell"]
        expected_a = int((acts == e["action"]).sum()) if e["action"] >= 0 else 0
        assert e["action_set_size"] == expected_a, e["cell"]
        assert e["optimal"] == is_optimal(world, e["cell"], e["action"])
        if e["action_set_size"]:
            assert 1 <= e["fittest_hidden"] <= learner.params.hidden_max
            assert 1 <= e["mean_hidden"] <= learner.params.hidden_max


@pytest.mark.slow
def test_report_one_cell_by_hand(final, report):
    world, learner, _ = final
    pop = learner.pop
    cell = (4, 2)
    entry = next(e for e in report if e["cell"] == cell)
    acts = forward_advocacy(pop, world.sensor(cell))
    m = np.flatnonzero(acts >= 0)
    assert len(m) > 0
    sums = np.zeros(8)
    for i in m:
        sums[acts[i]] += pop.fitness[i]
    action = int(np.argmax(sums))
    assert entry["action"] == action
    a = m[acts[m] == action]
    assert entry["action_set_size"] == len(a)
    f, h = pop.fitness[a], pop.hidden[a]
    assert entry["mean_hidden"] == pytest.approx(float((f * h).sum() / f.sum()))
    assert entry["fittest_hidden"] == int(h[np.argmax(f)])


@pytest.mark.slow
def test_learned_policy_mostly_optimal(report):
    """1500 trials of learning: better than chance (2-3 of 8 moves are optimal per cell)."""
    assert sum(e["optimal"] for e in report) >= 6


@pytest.mark.slow
def test_is_optimal_hand_picked(final):
    world = final[0]
    cell = (0, 3)  # directly above the food
    assert world.target(cell, 4) == FOOD_CELL
    assert is_optimal(world, cell, 4)  # S: onto the food
    assert not is_optimal(world, cell, 0)  # N: wraps to (4, 3), two moves from food
    assert not is_optimal(world, cell, 3)  # SE: (1, 4) is itself one move from food, no closer
    assert is_optimal(world, (0, 2), 3)  # SE onto the food from the diagonal
    assert not is_optimal(world, (0, 2), 4)  # S into a tree: stays put
    assert world.distances()[(4, 3)] == 2
    assert is_optimal(world, (4, 3), 4)  # S wraps to (0, 3): one move closer
    assert not is_optimal(world, (4, 3), 2)  # E to (4, 4): also two moves away
    assert not is_optimal(world, cell, -1)  # no action


# -------------------------------------------------------------- format_grid
def cells_of(line):
    assert len(line) <= 5 * WIDTH
    return [line[i * WIDTH : (i + 1) * WIDTH].strip() for i in range(5)]


@pytest.mark.slow
def test_format_grid_woods1(final, report):
    world = final[0]
    text = format_grid(world, report)
    lines = text.splitlines()
    assert len(lines) == 7  # 5 grid rows, a legend, a summary
    by_cell = {e["cell"]: e for e in report}
    label = re.compile(r"^(N|NE|E|SE|S|SW|W|NW) (\d+\.\d)(\*?)$|^- n/a\*$")
    for r, line in enumerate(lines[:5]):
        row = cells_of(line)
        assert all(row), line
        for c, tok in enumerate(row):
            kind = int(world.grid[r, c])
            if kind == TREE:
                assert tok == "T"
            elif kind == FOOD:
                assert tok == "F" and (r, c) == FOOD_CELL
            else:
                assert kind == BLANK
                e = by_cell[(r, c)]
                m = label.match(tok)
                assert m, tok
                assert tok.split()[0] == e["action_name"]
                assert tok.endswith("*") == (not e["optimal"])
                if e["action"] >= 0:
                    assert float(m.group(2)) == pytest.approx(e["mean_hidden"], abs=0.051)
    assert "legend" in lines[5] and "*" in lines[5]
    good = sum(e["optimal"] for e in report)
    assert f"optimal in {good}/16 blank cells ({good / 16:.3f})" in lines[6]
    assert f"{np.nanmean([e['mean_hidden'] for e in report]):.2f}" in lines[6]


@pytest.mark.slow
def test_format_grid_marks_unmatched_cells(final):
    world = final[0]
    report = [
        {"cell": c, "action": -1, "action_name": "-", "mean_hidden": float("nan"), "optimal": False,
         "match_size": 0, "action_set_size": 0, "fittest_hidden": None}
        for c in world.blank_cells
    ]
    text = format_grid(world, report)
    assert cells_of(text.splitlines()[0]) == ["- n/a*"] * 5
    assert "optimal in 0/16" in text and "n/a" in text.splitlines()[-1]


# ---------------------------------------------------------------------- CLI


@pytest.mark.slow
def test_cli_cells_prints_the_grid(hist, final, report):
    proc = cli(hist.parent, "cells", hist.name)
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout.splitlines()
    assert "h.h5" in out[0] and "run 0" in out[0] and "1500" in out[0]
    assert "\n".join(out[1:]) == format_grid(final[0], report)
    proc = cli(hist.parent, "cells", hist.name, "--snapshot", "0", "--run", "0")
    assert proc.returncode == 0, proc.stderr
    assert "500" in proc.stdout.splitlines()[0]


@pytest.mark.slow
def test_cli_cells_bad_snapshot(hist):
    line = assert_usage_error(cli(hist.parent, "cells", hist.name, "--snapshot", "7"))
    assert "h.h5" in line and "3 snapshots" in line


def test_cli_cells_no_snapshots(tmp_path):
    sets = ("run.trials=50", "run.exploit_trials=0", "run.runs=1", "learner.population=50",
            "record.snapshot_every=0", "record.snapshot_final=false")
    path = make_history(tmp_path, "bare", sets)
    line = assert_usage_error(cli(tmp_path, "cells", path.name))
    assert "bare.h5" in line and "no population snapshots" in line
    with pytest.raises(HistoryError, match="bare.h5"):
        rebuild(path)


def test_cli_cells_not_a_history(tmp_path):
    (tmp_path / "x.h5").write_text("hello")
    line = assert_usage_error(cli(tmp_path, "cells", "x.h5"))
    assert "x.h5" in line


# --------------------------------------------------------- non-stationary
@pytest.mark.slow
def test_nonstationary_food_follows_the_snapshot(nonstationary):
    snaps = analysis.snapshots(nonstationary, 0)
    assert list(snaps["trial"]) == [500, 1000, 1500]
    world0, _, t0 = rebuild(nonstationary, snapshot=0)
    assert t0 == 500
    assert world0.grid[1, 3] == FOOD and world0.grid[1, 1] == TREE
    world1, learner1, t1 = rebuild(nonstationary, snapshot=1)
    assert t1 == 1000
    assert world1.grid[1, 1] == FOOD and world1.grid[1, 3] == TREE  # swapped
    report = cell_report(world1, learner1)
    assert len(report) == 16
    # optimality is judged against the moved food: from (0, 1) S steps onto it
    assert is_optimal(world1, (0, 1), 4) and not is_optimal(world1, (0, 3), 4)
