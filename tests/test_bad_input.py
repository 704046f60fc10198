"""Every bad input gets one line: the cases of issue 10's probe, and a fuzz suite.

The regression cases run ``ncs-des run`` as a user would (a subprocess) and
check, through :func:`helpers.run_bad`, one ``ncs-des: error:`` line naming
the file and the key, status 2, no traceback and no file left behind.  The
fuzz suite (Hypothesis) mutates the shipped scenarios and maps and runs
``ncs-des validate`` in this process, for speed: status 0 or 2, at most one
line, never a traceback or an unexpected error (status 1), no file made,
and bounded time and memory per case.
"""

from __future__ import annotations

import contextlib
import io
import resource
import shutil
import time
import tomllib
from datetime import timedelta
from pathlib import Path

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from ncs_des.cli.main import main
from ncs_des.config.loading import load
from ncs_des.config.overrides import format_value
from ncs_des.errors import ScenarioError
from ncs_des.runs.memory import BASE_BYTES, GENOME_COPIES, TRAITS, WORD, check_memory, estimate
from ncs_des.worlds.grid import GridWorld
from ncs_des.worlds.registry import make_world

from helpers import cli, listing, run_bad

REPO = Path(__file__).resolve().parents[1]
SCENARIOS = REPO / "scenarios"
SHIPPED = sorted(p.name for p in SCENARIOS.glob("*.toml"))


def copy(tmp_path, name: str, extra: str = "") -> str:
    text = (SCENARIOS / name).read_text(encoding="utf-8")
    (tmp_path / name).write_text(text + extra, encoding="utf-8")
    return name


# ------------------------------------------------------ the probe's cases
CASES = [
    # non-finite numbers where they have no meaning, and ranges the algorithm needs
    ("woods1.toml", "params.mlp.weight_init=[nan, nan]", ("params.mlp.weight_init.0", "finite number")),
    ("woods1.toml", "params.mlp.weight_init=[-inf, inf]", ("params.mlp.weight_init.0", "finite number")),
    ("woods1.toml", "params.mlp.weight_bounds=[nan, 1]", ("params.mlp.weight_bounds.0", "-inf/inf")),
    ("woods1.toml", "learner.mu_init=[0, inf]", ("learner.mu_init.1", "finite number")),
    ("woods1.toml", "learner.mu_init=[0.5, 2]", ("learner.mu_init", "must lie in [0, 1]")),
    ("woods1.toml", "learner.f0=nan", ("learner.f0", "finite number")),
    ("woods1.toml", "world.reward=nan", ("world.reward", "finite number")),
    ("woods1.toml", "world.reward=inf", ("world.reward", "finite number")),
    ("woods1.toml", "world.reward=0", ("world.reward", "greater than 0")),
    ("woods1.toml", "params.self_adaptive.step=inf", ("params.self_adaptive.step", "finite number")),
    ("woods1.toml", "params.self_adaptive.rate_max=1.5", ("params.self_adaptive.rate_max", "less than or equal to 1")),
    ("woods1-rbf.toml", "params.rbf.spread_init=[-1, 0]", ("params.rbf.spread_init", "a spread is a width")),
    # sizes that cannot fit
    ("woods1.toml", "learner.population=10000000", ("learner.population", "GiB of memory", "available")),
    ("woods1.toml", "learner.population=1000000000", ("learner.population", "GiB of memory")),
    ("woods1.toml", "learner.population=9223372036854775807", ("learner.population", "GiB of memory")),
    ("woods1.toml", "learner.hidden_max=1000000000000", ("learner.hidden_max", "GiB of memory")),
    ("woods1.toml", "learner.hidden_max=1000000", ("learner.hidden_max", "GiB of memory")),
    ("woods1.toml", "learner.match_cache=100000000", ("learner.match_cache", "the match cache")),
    # the arena as a whole
    ("phototaxis.toml", "world.width=inf", ("world.width", "finite number")),
    ("phototaxis.toml", "world.box_size=[-1, -1]", ("world.box_size", "size must be positive")),
    ("phototaxis.toml", "world.start_pose=[5, 5, 0]", ("world.start_pose", "is not inside the 2.2 x 1.7 m arena")),
    ("phototaxis.toml", "world.start_pose=[nan, 0.5, 0]", ("world.start_pose.0", "finite number")),
    ("phototaxis.toml", "world.start_pose=[0.1, 0.85, 0]", ("world.start_pose", "is not inside")),
    ("phototaxis.toml", "world.start_pose=[2.0, 0.85, 0]", ("world.start_pose", "overlaps a light's bumper")),
    ("phototaxis-obstacle.toml", "world.start_pose=[1.1, 0.85, 0]", ("world.start_pose", "overlaps the box")),
    ("phototaxis.toml", "world.box_centre=[3, 3]", ("world.box_centre", "does not lie inside")),
    ("phototaxis.toml", "world.light_sensor_angles=[nan, 0, 0]", ("world.light_sensor_angles.0", "finite number")),
    ("phototaxis.toml", "world.ir_angles=[0, inf, 0]", ("world.ir_angles.1", "finite number")),
    ("phototaxis.toml", "world.robot_radius=5", ("world.robot_radius", "does not fit")),
    ("phototaxis.toml", "world.bumper_radius=1", ("world.bumper_radius", "does not fit")),
]


@pytest.mark.parametrize("name, override, expected", CASES, ids=[c[1] for c in CASES])
def test_each_case_of_the_probe_is_one_line(tmp_path, name, override, expected):
    line = run_bad(tmp_path, copy(tmp_path, name), "--set", override)
    assert line.startswith(f"ncs-des: error: {name} (with --set ") or line.startswith(f"ncs-des: error: {name}: "), line
    for text in expected:
        assert text in line, line


def test_a_box_moved_outside_the_arena_by_a_change_is_refused(tmp_path):
    name = copy(tmp_path, "phototaxis.toml", '\n[[changes]]\nkind = "set_box"\nat_trial = 5\ncentre = [9.0, 9.0]\n')
    line = run_bad(tmp_path, name)
    assert "changes.0.centre" in line and "does not lie inside the 2.2 x 1.7 m arena" in line, line


def test_unbounded_weights_are_still_a_valid_choice(tmp_path):
    proc = cli(tmp_path, "validate", copy(tmp_path, "woods1.toml"), "--set", "params.mlp.weight_bounds=[-inf, inf]")
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr


# ------------------------------------------------------------------- maps
def grid_scenario(tmp_path, map_text: str, toroidal: bool = False) -> str:
    (tmp_path / "m.txt").write_text(map_text, encoding="utf-8")
    (tmp_path / "s.toml").write_text(
        f'[world]\nkind = "grid"\nmap = "m.txt"\ntoroidal = {str(toroidal).lower()}\n'
        "[learner]\npopulation = 50\n[run]\ntrials = 20\nexploit_trials = 0\nruns = 1\n",
        encoding="utf-8",
    )
    return "s.toml"


def test_a_map_whose_food_some_blank_cell_cannot_reach_is_refused_naming_the_cell(tmp_path):
    line = run_bad(tmp_path, grid_scenario(tmp_path, "TTTTT\nT.T.T\nTTTFT\nT...T\nTTTTT\n"))
    assert "world.map: food cannot be reached from the blank cell at row 1, column 1" in line, line


def test_a_change_that_walls_off_the_food_is_refused(tmp_path):
    name = grid_scenario(tmp_path, "TTTTT\nT...T\nT.F.T\nT...T\nTTTTT\n")
    with open(tmp_path / name, "a", encoding="utf-8") as f:
        for cell in ([1, 1], [1, 2], [1, 3], [2, 1], [2, 3], [3, 1], [3, 2]):
            f.write(f'[[changes]]\nkind = "set_cell"\nat_trial = 5\ncell = {cell}\nto = "tree"\n')
    # after seven trees, the only blank cell left is (3, 3), beside the food: all is well
    assert cli(tmp_path, "validate", name).returncode == 0
    (tmp_path / name).write_text((tmp_path / name).read_text() + '[[changes]]\nkind = "set_cell"\nat_trial = 6\n'
                                 'cell = [1, 1]\nto = "food"\n[[changes]]\nkind = "set_cell"\nat_trial = 7\n'
                                 'cell = [2, 2]\nto = "tree"\n', encoding="utf-8")  # fmt: skip
    line = run_bad(tmp_path, name)
    assert "changes.8.cell: after this change food cannot be reached from the blank cell at row 3, column 3" in line, (
        line
    )


def test_a_map_of_too_many_cells_is_refused_before_it_is_built(tmp_path):
    line = run_bad(tmp_path, grid_scenario(tmp_path, ("F" + "." * 299 + "\n") * 300))
    assert "300 rows of 300 cells is more than the 65,536 cells a map may have" in line, line


# ----------------------------------------------------------------- memory
def test_the_memory_estimate_is_the_hand_computed_sum():
    """Woods1 with MLP rules: 16 inputs, 8 actions + 1 (extra-node matching),
    4 hidden nodes: a rule has 4 x 17 hidden weights and 9 x 5 output weights."""
    cfg = load(SCENARIOS / "woods1.toml", ["learner.population=1000"]).config
    genes = 4 * 17 + 9 * 5
    parts = estimate(cfg, 16, 8, default_cache=256)
    assert parts == {
        "rule-base": WORD * 1000 * (GENOME_COPIES * genes + TRAITS + 4 * 4 + 9),
        "match cache": WORD * 256 * (1000 + 16),
        "hidden-node counts": WORD * 5 * 500,
    }
    world = make_world(cfg.world, SCENARIOS)
    assert (world.n_inputs, world.n_actions, world.default_cache) == (16, 8, 256)
    total = check_memory(cfg, world, parallel=1, free=10**12)
    assert total == BASE_BYTES + sum(parts.values())
    with pytest.raises(ScenarioError, match=r"learner.population: with 1,000, 2 replicates at once need about"):
        check_memory(cfg, world, parallel=2, free=total + 1)


# ------------------------------------------------------------------- fuzz
def validate_in_process(folder: Path, name: str, *sets: str) -> tuple[int, str, str]:
    """``ncs-des validate`` here, timed and with its peak memory growth bounded."""
    out, err = io.StringIO(), io.StringIO()
    argv = ["validate", str(folder / name), *(x for s in sets for x in ("--set", s))]
    before, start = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, time.monotonic()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main(argv)
    grown = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before  # KiB on Linux
    assert time.monotonic() - start < 30, "validation took more than 30 s"
    assert grown < 1 << 20, f"validation grew the process by {grown:,} KiB"
    return status, out.getvalue(), err.getvalue()


def assert_one_clean_outcome(status: int, out: str, err: str, name: str) -> None:
    event(f"status {status}")  # --hypothesis-show-statistics: how many were refused
    assert status in (0, 2), (status, err)
    assert "Traceback" not in err and "Traceback" not in out
    if status == 0:
        assert err == "" and out.count("\n") == 1 and ": ok (" in out, (out, err)
    else:
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("ncs-des: error: "), err
        assert out == ""


def to_toml(data: dict) -> str:
    """A scenario dict as TOML: top-level tables, arrays of tables, inline tables below."""
    lines = [f'"{k}" = {format_value(v)}' for k, v in data.items() if not isinstance(v, (dict, list)) or
             (isinstance(v, list) and not all(isinstance(x, dict) for x in v)) or v == []]  # fmt: skip
    for key, value in data.items():
        if isinstance(value, dict):
            scalars = {k: v for k, v in value.items() if not isinstance(v, dict)}
            lines += [f'["{key}"]'] + [f'"{k}" = {format_value(v)}' for k, v in scalars.items()]
            for sub, table in value.items():
                if isinstance(table, dict):
                    lines += [f'["{key}"."{sub}"]'] + [f'"{k}" = {format_value(v)}' for k, v in table.items()]
        elif isinstance(value, list) and value and all(isinstance(x, dict) for x in value):
            for table in value:
                lines += [f'[["{key}"]]'] + [f'"{k}" = {format_value(v)}' for k, v in table.items()]
    return "\n".join(lines) + "\n"


def leaves(data, path=()):
    """Paths of every scalar and list of scalars."""
    if isinstance(data, dict):
        for k, v in data.items():
            yield from leaves(v, (*path, k))
    elif isinstance(data, list) and data and all(isinstance(x, dict) for x in data):
        for i, v in enumerate(data):
            yield from leaves(v, (*path, i))
    else:
        yield path


NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.sampled_from([0, -1, 1, 2**63 - 1, 10**9, 1e308, -0.0, 1e-320]),
)
VALUES = st.one_of(
    NUMBERS,
    st.booleans(),
    st.text(max_size=12),
    st.lists(NUMBERS, max_size=4),
    st.dictionaries(st.text(min_size=1, max_size=5), NUMBERS, max_size=2),
)
EDIT = st.one_of(st.just(("delete",)), st.tuples(st.just("set"), VALUES), st.tuples(st.just("add"), VALUES))


def mutate(data: dict, path: tuple, edit: tuple) -> None:
    *parents, last = path
    holder = data
    for key in parents:
        holder = holder[key]
    if edit[0] == "delete":
        del holder[last]
    elif edit[0] == "set":
        holder[last] = edit[1]
    elif isinstance(holder, dict):
        holder["no_such_key"] = edit[1]


@pytest.mark.slow  # 3.5-7 s of CPU: the fast tier's heaviest (reproduce/checks/suite-times.txt)
@settings(max_examples=80, deadline=timedelta(seconds=30), suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(name=st.sampled_from(SHIPPED), data=st.data())
def test_fuzz_mutated_scenarios(tmp_path_factory, name, data):
    """Every leaf deleted, retyped, made NaN, inf, negative or huge, and unknown keys."""
    folder = tmp_path_factory.mktemp("fuzz")
    scenario = tomllib.loads((SCENARIOS / name).read_text(encoding="utf-8"))
    for _ in range(data.draw(st.integers(1, 3), label="edits")):
        paths = list(leaves(scenario))
        if not paths:
            break
        mutate(scenario, data.draw(st.sampled_from(paths), label="leaf"), data.draw(EDIT, label="edit"))
    (folder / name).write_text(to_toml(scenario), encoding="utf-8")
    before = listing(folder)
    assert_one_clean_outcome(*validate_in_process(folder, name), name)
    assert listing(folder) == before


@settings(max_examples=60, deadline=timedelta(seconds=30), suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(name=st.sampled_from(SHIPPED), data=st.data())
def test_fuzz_damaged_scenario_text(tmp_path_factory, name, data):
    """Truncation, junk bytes and deep nesting anywhere in the file."""
    folder = tmp_path_factory.mktemp("fuzz")
    raw = (SCENARIOS / name).read_bytes()
    kind = data.draw(st.sampled_from(["truncate", "junk", "nest"]), label="damage")
    at = data.draw(st.integers(0, len(raw)), label="at")
    if kind == "truncate":
        raw = raw[:at]
    elif kind == "junk":
        raw = raw[:at] + data.draw(st.binary(min_size=1, max_size=64), label="junk") + raw[at:]
    else:
        depth = data.draw(st.integers(1, 5000), label="depth")
        raw = raw + b"\nx = " + b"[" * depth + b"]" * depth + b"\n"
    (folder / name).write_bytes(raw)
    before = listing(folder)
    assert_one_clean_outcome(*validate_in_process(folder, name), name)
    assert listing(folder) == before


CELL = st.sampled_from(".......TOF")


@st.composite
def map_rows(draw):
    """A rectangle of cells, now and then with one row cut short or lengthened."""
    height, width = draw(st.integers(1, 10)), draw(st.integers(1, 10))
    rows = [draw(st.text(alphabet=CELL, min_size=width, max_size=width)) for _ in range(height)]
    if draw(st.integers(0, 9)) == 0:
        k = draw(st.integers(0, height - 1))
        rows[k] = rows[k][: draw(st.integers(0, width))] + draw(st.text(alphabet=CELL, max_size=3))
    return rows


@pytest.mark.slow  # 3.5-7 s of CPU: the fast tier's heaviest (reproduce/checks/suite-times.txt)
@settings(max_examples=80, deadline=timedelta(seconds=30), suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(rows=map_rows(), junk=st.one_of(st.just(b""), st.binary(max_size=8)), toroidal=st.booleans())
def test_fuzz_mutated_maps(tmp_path_factory, rows, junk, toroidal):
    """A map accepted is rectangular, has food and a blank cell, and food
    reachable from every blank cell; any other is one line."""
    folder = tmp_path_factory.mktemp("map")
    name = grid_scenario(folder, "", toroidal)
    (folder / "m.txt").write_bytes("\n".join(rows).encode() + junk)
    status, out, err = validate_in_process(folder, name)
    assert_one_clean_outcome(status, out, err, name)
    if status == 0:
        world = GridWorld.from_config(load(folder / name).config.world, folder)
        assert len(world.distances()) == len(world.blank_cells) > 0
        assert junk or len({len(r) for r in rows if r}) == 1  # (blank lines are skipped)
    else:
        assert "world.map" in err, err


def test_the_shipped_scenarios_validate_in_process(tmp_path):
    for name in SHIPPED:
        shutil.copy(SCENARIOS / name, tmp_path / name)
        assert validate_in_process(tmp_path, name)[0] == 0
