"""A trial's moves in one compiled call (ncs_des.compiled.moves, ncs_des.learner.moves) against the
same run taken one decision at a time: the grid's move table read by hand, the same histories bit for
bit (covering, the decision cap, the exploit phase, constructivism, a full birth buffer), and the
cases where the learner must decide one step at a time."""

from __future__ import annotations

import numpy as np
import pytest

from ncs_des.learner import moves as learner_moves
from ncs_des.plugins.hookspecs import hookimpl
from ncs_des.runs.build import build_run, execute, run_replicate
from ncs_des.worlds.grid.world import GridWorld

from conftest import make_loaded
from helpers import Records


class EachStep:
    """An ``ncs_step`` observer that does nothing: the learner must then decide one step at a time."""

    name = "each-step"

    def __init__(self):
        self.steps = 0

    @hookimpl
    def ncs_step(self, learner, ctx):
        self.steps += 1


def both(loaded):
    """``(compiled, stepped)``: ``(world, learner, records)`` of the run with the compiled moves and of
    the same run taken one decision at a time."""
    out = []
    for extra in ([], [EachStep()]):
        records = Records()
        world, learner, _ = execute(loaded, 0, [records, *extra])
        out.append((world, learner, records.rows))
    return out


def assert_same(compiled, stepped):
    (cw, cl, crows), (sw, sl, srows) = compiled, stepped
    assert cl.mover() is not None and sl.mover() is None
    assert len(crows) == len(srows)
    for a, b in zip(crows, srows, strict=True):
        assert a.keys() == b.keys()
        for key in a:
            assert np.array_equal(a[key], b[key]), (a["trial"], key)
    for key, value in cl.pop.state().items():
        assert np.array_equal(value, sl.pop.state()[key]), key
    assert (cl.step_count, cl.covers, cl.ga_events, cl.pop.next_id) == (sl.step_count, sl.covers, sl.ga_events,
                                                                        sl.pop.next_id)
    assert cl.prev_action_set.tolist() == sl.prev_action_set.tolist()
    assert cl.rng.bit_generator.state == sl.rng.bit_generator.state
    assert cw.pos == sw.pos and cw.rng.bit_generator.state == sw.rng.bit_generator.state
    assert np.array_equal(cl.births.drain(), sl.births.drain())
    for key, value in cl.cache.state().items():
        assert np.array_equal(value, sl.cache.state()[key]), key


def test_the_move_table_of_a_small_maze_by_hand():
    """A 3x3 toroidal maze, food in the middle of the top row, a tree at the bottom left.  The blank
    cells, row by row: (0,0)=0 (0,2)=1 (1,0)=2 (1,1)=3 (1,2)=4 (2,1)=5 (2,2)=6."""
    grid = np.array([[0, 2, 0], [0, 0, 0], [1, 0, 0]])  # BLANK 0, TREE 1, FOOD 2
    world = GridWorld(grid, reward=7.0)
    table = world.move_table()
    assert world.blank_cells == [(0, 0), (0, 2), (1, 0), (1, 1), (1, 2), (2, 1), (2, 2)]
    assert table.goal_reward == 7.0
    # from (1,1): N is the food; NE (0,2)=1, E (1,2)=4, SE (2,2)=6, S (2,1)=5, SW (2,0) a tree: stays (3),
    # W (1,0)=2, NW (0,0)=0
    assert table.targets[3].tolist() == [-1, 1, 4, 6, 5, 3, 2, 0]
    # from (0,0), toroidal: N (2,0) a tree: stays; NE (2,1)=5; E (0,1) food; SE (1,1)=3; S (1,0)=2;
    # SW (1,2)=4; W (0,2)=1; NW (2,2)=6
    assert table.targets[0].tolist() == [0, 5, -1, 3, 2, 4, 1, 6]
    # (1,1) reads N food 11, NE blank 00, E 00, SE 00, S 00, SW tree 10, W 00, NW 00
    assert table.inputs[3].tolist() == [1, 1, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0]
    for state, cell in enumerate(world.blank_cells):
        assert table.inputs[state].tolist() == world.sensor(cell).tolist()
        world.enter_state(state)
        assert world.pos == cell and world.move_state() == state
        for action in range(8):
            target = world.target(cell, action)
            expected = -1 if grid[target] == 2 else world.blank_cells.index(target)
            assert table.targets[state, action] == expected


XCS = {"select_action": "xcs_prediction_array", "reinforce": "xcs_reinforcement", "discover": "xcs_ga",
       "delete": "xcs_deletion"}


@pytest.mark.parametrize("learner, run", [
    ({"population": 200}, {"trials": 300, "max_steps_per_trial": 200}),
    ({"population": 200, "plugins": XCS}, {"trials": 300, "max_steps_per_trial": 200}),
    ({"population": 40, "phi": 20.0, "plugins": XCS}, {"trials": 200, "exploit_trials": 50, "max_steps_per_trial": 6}),
    ({"population": 100, "plugins": {**XCS, "constructivism": "self_adaptive_constructivism"}},
     {"trials": 200, "exploit_trials": 20, "max_steps_per_trial": 50}),
    # a small rule-base covers often; a low cap truncates trials; the last trials exploit
    ({"population": 30}, {"trials": 200, "exploit_trials": 50, "max_steps_per_trial": 6}),
    ({"population": 100, "plugins": {"constructivism": "self_adaptive_constructivism"}},
     {"trials": 200, "exploit_trials": 20, "max_steps_per_trial": 50}),
])  # fmt: skip
def test_compiled_moves_give_the_history_of_one_decision_at_a_time(learner, run):
    compiled, stepped = both(make_loaded(learner=learner, run=run))
    assert_same(compiled, stepped)
    rows = compiled[2]
    assert sum(r["ga_events"] for r in rows) > 0
    if learner["population"] <= 40:
        assert sum(r["covers"] for r in rows) > 0  # a small rule-base covers
    if run["max_steps_per_trial"] < 10:
        assert any(r["steps"] == run["max_steps_per_trial"] for r in rows)  # some trials hit the cap


@pytest.mark.parametrize("learner", [{"ga_rate": 1.0}, {"plugins": XCS, "params": {"xcs_ga": {"theta_ga": 0.0}}}])
def test_a_full_birth_buffer_returns_mid_trial_and_loses_nothing(monkeypatch, learner):
    """With room for 3 GA events a call (2 are kept free: the accuracy-based GA may run twice in a step),
    a trial's moves come back to Python again and again."""
    monkeypatch.setattr(learner_moves, "EVENTS_PER_CALL", 3)
    settings = {key: value for key, value in learner.items() if key != "params"}
    loaded = make_loaded(learner={"population": 100, **settings}, run={"trials": 60, "max_steps_per_trial": 40},
                         params=learner.get("params"))
    compiled, stepped = both(loaded)
    assert len(compiled[1].mover().log[0]) == 3
    assert_same(compiled, stepped)
    assert compiled[1].ga_events > 3 * 60


def test_the_learner_decides_one_step_at_a_time_where_the_compiled_moves_do_not_apply(build):
    _, _, learner = build()
    assert learner.mover() is not None
    _, _, rbf = build(learner={"plugins": {"representation": "rbf"}})
    assert rbf.mover() is None  # not the MLP
    _, _, observed = build(observers=[EachStep()])
    assert observed.mover() is None  # a step observer sees each step
    _, _, accuracy = build(learner={"plugins": XCS})
    assert accuracy.fused is None and accuracy.mover().accuracy is not None  # the accuracy-based NCS's own
    _, _, mixed = build(learner={"plugins": {**XCS, "delete": "inverse_fitness_roulette"}})
    assert mixed.fused is None and mixed.mover() is None  # a mixture neither compiled credit repeats


def test_an_action_log_takes_the_decisions_one_at_a_time_and_records_the_same_trials():
    loaded = make_loaded(learner={"population": 60}, run={"trials": 40})
    plain, logged = Records(), Records()
    execute(loaded, 0, [plain])
    replicate = build_run(loaded, 0, [logged])
    run_replicate(loaded, 0, replicate, log_actions=True)
    for a, b in zip(plain.rows, logged.rows, strict=True):
        assert len(b.pop("action_log")) == b["steps"]
        assert a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)
