"""The grid world (ncs_des.worlds.grid) on Woods1 and on small hand-made maps.

Expected sensor readings are written out by hand from the paper's encoding:
16 bits, two per neighbour, N first then clockwise (N, NE, E, SE, S, SW, W, NW);
blank 00, tree 10, food 11.  Woods1 (0-based rows/cols, toroidal)::

    row 0   . . . . .
    row 1   . T T F .
    row 2   . T T T .
    row 3   . T T T .
    row 4   . . . . .
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ncs_des.errors import ScenarioError
from ncs_des.worlds import make_world
from ncs_des.worlds.grid import BLANK, FOOD, MAPS_DIR, TREE, GridWorld, MoveFood, SetCell, parse_map
from ncs_des.worlds.grid import GridConfig as GridWorldConfig

B, T, F = "00", "10", "11"  # sensor codes
N, NE, E, SE, S, SW, W, NW = range(8)  # action numbers = sensor order


def step(w, action):
    """One move as ``(reading or None at the food, reward, done)``."""
    out = w.move(action)
    return (None if out.terminated else w.observe()), out.reward, out.terminated


def bits(*codes) -> list:
    """Eight two-bit codes (N first, clockwise) -> the 16 sensor values."""
    assert len(codes) == 8
    return [float(ch) for code in codes for ch in code]


def woods1(**kw) -> GridWorld:
    text = (MAPS_DIR / "woods1.txt").read_text(encoding="utf-8")
    return GridWorld(parse_map(text, "woods1"), rng=np.random.default_rng(0), **kw)


# ----------------------------------------------------------------- the map
def test_woods1_map_counts_and_food_position():
    w = woods1()
    g = w.grid
    assert g.shape == (5, 5)
    assert int((g == BLANK).sum()) == 16
    assert int((g == TREE).sum()) == 8
    assert int((g == FOOD).sum()) == 1
    assert [tuple(map(int, rc)) for rc in np.argwhere(g == FOOD)] == [(1, 3)]
    # the 3x3 wood block rows 1-3, cols 1-3, with food at its top-right
    trees = {tuple(map(int, rc)) for rc in np.argwhere(g == TREE)}
    assert trees == {(r, c) for r in (1, 2, 3) for c in (1, 2, 3)} - {(1, 3)}
    assert len(w.blank_cells) == 16


def test_builtin_map_by_name_through_config():
    cfg = GridWorldConfig(kind="grid", map="woods1")
    w = make_world(cfg, Path("/nonexistent-folder"), np.random.default_rng(0))
    assert w.render() == ".....\n.TTF.\n.TTT.\n.TTT.\n....."
    assert w.n_inputs == 16 and w.n_actions == 8


# ---------------------------------------------------------------- sensing
@pytest.mark.parametrize(
    "cell, expected",
    [
        # directly above the food: S is food, SW (1,2) a tree; N wraps to (4,3)
        ((0, 3), bits(B, B, B, B, F, T, B, B)),
        # corner: N (4,0), NE (4,1), SE (1,1) tree, SW (1,4), W (0,4), NW (4,4)
        ((0, 0), bits(B, B, B, T, B, B, B, B)),
        # right edge: NE wraps to (1,0); SW (3,3) tree, W (2,3) tree, NW (1,3) food
        ((2, 4), bits(B, B, B, B, B, T, T, F)),
        # left of the food row: E (1,1) tree, NE (0,1), SE (2,1) tree, W wraps to (1,4)
        ((1, 0), bits(B, B, T, T, B, B, B, B)),
        # below the block: N (3,2) tree, NE (3,3) tree, NW (3,1) tree, S wraps to (0,2)
        ((4, 2), bits(T, T, B, B, B, B, B, T)),
    ],
)
def test_woods1_sensor_by_hand(cell, expected):
    w = woods1()
    reading = w.sensor(cell)
    assert reading.shape == (16,)
    assert reading.tolist() == expected


def test_every_blank_cell_sees_the_food_iff_adjacent_to_it():
    w = woods1()
    adjacent = {(0, 2), (0, 3), (0, 4), (1, 4), (2, 4)}  # the food (1,3)'s blank neighbours
    for cell in w.blank_cells:
        codes = ["".join(str(int(v)) for v in w.sensor(cell)[2 * k : 2 * k + 2]) for k in range(8)]
        assert (F in codes) == (cell in adjacent), cell
        assert codes.count(F) <= 1


# ------------------------------------------------------------------ moves
def test_toroidal_moves_wrap():
    w = woods1()
    w.pos = (0, 0)
    obs, reward, done = step(w, N)
    assert w.pos == (4, 0) and reward == 0.0 and done is False
    assert obs.tolist() == w.sensor((4, 0)).tolist()
    w.pos = (0, 0)
    step(w, W)
    assert w.pos == (0, 4)
    w.pos = (0, 0)
    step(w, NW)
    assert w.pos == (4, 4)
    w.pos = (4, 4)
    step(w, SE)
    assert w.pos == (0, 0)


def test_moving_into_a_tree_leaves_position_unchanged():
    w = woods1()
    w.pos = (0, 0)
    obs, reward, done = step(w, SE)  # (1,1) is a tree
    assert w.pos == (0, 0)
    assert reward == 0.0 and done is False
    assert obs.tolist() == bits(B, B, B, T, B, B, B, B)
    w.pos = (1, 0)
    step(w, E)  # (1,1) tree again
    assert w.pos == (1, 0)


def test_moving_onto_food_pays_and_ends():
    w = woods1()
    w.pos = (0, 3)
    _, reward, done = step(w, S)
    assert reward == 1000.0 and done is True
    w.pos = (2, 4)
    _, reward, done = step(w, NW)
    assert reward == 1000.0 and done is True


def test_perform_is_one_tick_event_with_the_outcome():
    import simpy

    w = woods1()
    env = simpy.Environment()
    w.pos = (0, 2)
    ev = w.perform(env, SE)  # (1,3): food
    env.run()
    assert env.now == 1
    assert ev.value.reward == 1000.0 and ev.value.terminated is True and ev.value.duration == 1
    assert ev.value.cause == "goal"


def test_reset_starts_on_blank_cells_uniformly():
    w = woods1()
    counts = {}
    for _ in range(3200):
        x = w.reset()
        assert w.grid[w.pos] == BLANK
        assert x.tolist() == w.sensor(w.pos).tolist()
        counts[w.pos] = counts.get(w.pos, 0) + 1
    assert len(counts) == 16
    assert all(120 < n < 280 for n in counts.values())  # expected 200 each


def test_optimal_steps_is_27_over_16():
    w = woods1()
    d = w.distances()
    one = {c for c, v in d.items() if v == 1}
    assert one == {(0, 2), (0, 3), (0, 4), (1, 4), (2, 4)}
    assert set(d.values()) == {1, 2} and len(d) == 16
    assert w.optimal_steps() == 1.6875  # (5 * 1 + 11 * 2) / 16


# ---------------------------------------------------------------- changes
def test_move_food_swap_updates_grid_and_sensors():
    w = woods1()
    w.apply_change(MoveFood(kind="move_food", at_trial=0, to=(1, 1), vacated="swap"))
    g = w.grid
    assert int((g == BLANK).sum()) == 16
    assert int((g == TREE).sum()) == 8
    assert int((g == FOOD).sum()) == 1
    assert g[1, 1] == FOOD and g[1, 3] == TREE
    # (0,0): SE (1,1) is now the food
    assert w.sensor((0, 0)).tolist() == bits(B, B, B, F, B, B, B, B)
    # (0,3): S (1,3) is now a tree, SW (1,2) still a tree
    assert w.sensor((0, 3)).tolist() == bits(B, B, B, B, T, T, B, B)
    # (2,4): NW (1,3) is now a tree
    assert w.sensor((2, 4)).tolist() == bits(B, B, B, B, B, T, T, T)
    # (1,0): E (1,1) is the food
    assert w.sensor((1, 0)).tolist() == bits(B, B, F, T, B, B, B, B)
    # moves follow the new map
    w.pos = (0, 3)
    _, reward, done = step(w, S)
    assert (reward, done, w.pos) == (0.0, False, (0, 3))
    w.pos = (0, 0)
    _, reward, done = step(w, SE)
    assert (reward, done) == (1000.0, True)
    # the mirror image of Woods1: still 5 cells at distance 1, optimum unchanged
    assert w.optimal_steps() == 1.6875


def test_move_food_blank_vacates_the_old_cell():
    w = woods1()
    w.apply_change(MoveFood(kind="move_food", at_trial=0, to=(1, 1), vacated="blank"))
    g = w.grid
    assert g[1, 1] == FOOD and g[1, 3] == BLANK
    assert int((g == BLANK).sum()) == 17 and int((g == TREE).sum()) == 7
    assert (1, 3) in w.blank_cells


def test_set_cell_and_bad_changes():
    w = woods1()
    w.apply_change(SetCell(kind="set_cell", at_trial=0, cell=(0, 4), to="tree"))
    assert w.grid[0, 4] == TREE
    assert w.sensor((0, 3)).tolist() == bits(B, B, T, B, F, T, B, B)
    with pytest.raises(ScenarioError, match="outside the 5x5 map"):
        w.apply_change(MoveFood(kind="move_food", at_trial=3, to=(5, 0)))
    with pytest.raises(ScenarioError, match="no food cell"):
        w.apply_change(SetCell(kind="set_cell", at_trial=3, cell=(1, 3), to="blank"))
    assert w.grid[1, 3] == FOOD  # a refused change leaves the map as it was


# ----------------------------------------------------------------- parsing
def test_parse_map_comments_and_O_trees():
    g = parse_map("# a comment\n..F\n.O.\n\n")
    assert g.tolist() == [[BLANK, BLANK, FOOD], [BLANK, TREE, BLANK]]


@pytest.mark.parametrize(
    "text, needle",
    [
        ("...\n..\n.F.\n", r"row 2 has 2 cells, expected 3"),
        ("...\n.X.\n.F.\n", r"row 2, column 2: not a map cell \(expected one of \. T O F\)"),
        ("...\n.T.\n...\n", r"no food cell"),
        ("TTT\nTFT\n", r"no blank cell"),
        ("# only a comment\n", r"empty"),
    ],
)
def test_parse_errors_name_the_problem(text, needle):
    with pytest.raises(ScenarioError, match=needle) as info:
        parse_map(text, "maps/bad.txt")
    assert str(info.value).startswith("maps/bad.txt:")


def test_missing_map_file_is_a_scenario_error(tmp_path):
    cfg = GridWorldConfig(kind="grid", map="no-such-map.txt")
    with pytest.raises(ScenarioError, match=r"world.map: .*no-such-map.txt: cannot read map: .*woods1"):
        make_world(cfg, tmp_path)


def test_map_file_relative_to_scenario(tmp_path):
    (tmp_path / "tiny.txt").write_text(".F\n..\n", encoding="utf-8")
    w = make_world(GridWorldConfig(kind="grid", map="tiny.txt", reward=5.0), tmp_path)
    assert w.grid.tolist() == [[BLANK, FOOD], [BLANK, BLANK]]
    w.pos = (0, 0)
    assert step(w, E)[1:] == (5.0, True)


# ------------------------------------------------------------- non-toroidal
def test_non_toroidal_edges_are_trees():
    w = woods1(toroidal=False)
    # (0,0): N, NE, SW, W, NW are off the map (tree); E (0,1) blank; SE (1,1) tree; S (1,0) blank
    assert w.sensor((0, 0)).tolist() == bits(T, T, B, T, B, T, T, T)
    # (0,3): N, NE, NW off the map; S food; SW (1,2) tree
    assert w.sensor((0, 3)).tolist() == bits(T, T, B, B, F, T, B, T)
    w.pos = (0, 0)
    _, reward, done = step(w, N)
    assert (w.pos, reward, done) == ((0, 0), 0.0, False)
    step(w, W)
    assert w.pos == (0, 0)
    w.pos = (4, 4)
    step(w, SE)
    assert w.pos == (4, 4)
    # without wrap-around the cells along the bottom are farther from food
    d = w.distances()
    assert d[(4, 4)] == 3  # (4,4) -> (3,4) -> (2,4) -> food
    assert w.optimal_steps() > 1.6875
