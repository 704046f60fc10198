"""The ``ncs-des`` command line, run as a user would run it (a subprocess).

Bad input must give exactly one line on stderr, ``ncs-des: error: ...``, naming
the file and the key and what was expected, exit status 2, no traceback, and
no output file (neither ``OUT.h5`` nor ``OUT.h5.partial``).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

from helpers import assert_usage_error, cli, listing, run_bad, substitute

REPO = Path(__file__).resolve().parents[1]
SCENARIOS = REPO / "scenarios"
WOODS1 = SCENARIOS / "woods1.toml"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
STAGES = [
    "representation",
    "match",
    "cover",
    "select_action",
    "continuation",
    "reinforce",
    "discover",
    "select_parents",
    "mutate",
    "constructivism",
    "delete",
]


def tiny_text():
    """woods1.toml, shrunk in the file itself: 300 trials (50 exploit), 2 runs, P = 200."""
    t = WOODS1.read_text(encoding="utf-8")
    t = substitute(t, r"^trials = \d+", "trials = 300")
    t = substitute(t, r"^exploit_trials = \d+", "exploit_trials = 50")
    t = substitute(t, r"^runs = \d+", "runs = 2")
    t = substitute(t, r"^population = \d+", "population = 200")
    return t


def write(tmp_path, text, name="scen.toml"):
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


# ----------------------------------------------------------- scenario errors
def test_module_entry_point_runs():
    proc = subprocess.run([sys.executable, "-m", "ncs_des", "--help"], capture_output=True, text=True)
    assert proc.returncode == 0
    assert "run" in proc.stdout and "validate" in proc.stdout


@pytest.mark.parametrize(
    "pattern, replacement, expected",
    [
        pytest.param(r"^\[learner\]\n", "[learner]\nbetta = 0.9\n", ("learner.betta", "unknown key"), id="unknown-key"),
        pytest.param(r"^trials = \d+", 'trials = "many"', ("run.trials", "integer", "many"), id="wrong-type"),
        pytest.param(
            r"^beta = [0-9.]+", "beta = 1.5", ("learner.beta", "less than or equal to 1", "1.5"), id="out-of-range"
        ),
        pytest.param(
            r"^exploit_trials = \d+", "exploit_trials = 500", ("exploit_trials", "500", "300"), id="exploit-gt-trials"
        ),
    ],
)
def test_bad_value_names_file_and_key(tmp_path, pattern, replacement, expected):
    write(tmp_path, substitute(tiny_text(), pattern, replacement))
    line = run_bad(tmp_path, "scen.toml")
    assert "scen.toml" in line
    for text in expected:
        assert text in line


def _bad_plugin(tmp_path):
    write(tmp_path, substitute(tiny_text(), r"^\[learner\.plugins\]\n", '[learner.plugins]\nselect_action = "bogus"\n'))
    return run_bad(tmp_path, "scen.toml")


def test_unknown_plugin_lists_available(tmp_path):
    line = _bad_plugin(tmp_path)
    assert "learner.plugins.select_action" in line
    assert "bogus" in line
    assert "roulette" in line


def test_unknown_plugin_names_file(tmp_path):
    line = _bad_plugin(tmp_path)
    assert "scen.toml" in line


def test_unknown_change_kind(tmp_path):
    text = tiny_text() + '\n[[changes]]\nat_trial = 100\nkind = "sensor_swapped"\n'
    write(tmp_path, text)
    line = run_bad(tmp_path, "scen.toml")
    assert "scen.toml" in line
    assert "changes.0" in line
    assert "sensor_swapped" in line
    assert "move_food" in line and "set_cell" in line


@pytest.mark.parametrize("at", [300, 5000])
def test_change_beyond_the_run(tmp_path, at):
    text = tiny_text() + f'\n[[changes]]\nat_trial = {at}\nkind = "move_food"\nto = [1, 1]\n'
    write(tmp_path, text)
    line = run_bad(tmp_path, "scen.toml")
    assert "scen.toml" in line
    assert "changes.0.at_trial" in line
    assert str(at) in line and "300" in line


def _with_map(tmp_path, map_name, map_text):
    if map_text is not None:
        (tmp_path / map_name).write_text(map_text, encoding="utf-8")
    write(tmp_path, substitute(tiny_text(), r'^map = "woods1"', f'map = "{map_name}"'))
    return run_bad(tmp_path, "scen.toml")


def test_map_without_food(tmp_path):
    line = _with_map(tmp_path, "nofood.txt", ".....\n.TTT.\n.TTT.\n.....\n")
    assert "world.map" in line
    assert "nofood.txt" in line
    assert "no food" in line


def test_map_without_blank(tmp_path):
    line = _with_map(tmp_path, "noblank.txt", "TTT\nTFT\nTTT\n")
    assert "world.map" in line
    assert "noblank.txt" in line
    assert "no blank" in line


def test_missing_map_file(tmp_path):
    line = _with_map(tmp_path, "missing-map.txt", None)
    assert "world.map" in line
    assert "missing-map.txt" in line
    assert "woods1" in line  # lists the built-in maps


def test_invalid_toml_syntax(tmp_path):
    lines = tiny_text().splitlines()
    k = next(i for i, ln in enumerate(lines) if ln.startswith("gamma"))
    lines[k] = "gamma = = 0.3"
    write(tmp_path, "\n".join(lines) + "\n")
    line = run_bad(tmp_path, "scen.toml")
    assert "scen.toml" in line
    assert "TOML" in line
    assert f"line {k + 1}" in line


def test_missing_scenario_file(tmp_path):
    line = run_bad(tmp_path, "nope.toml")
    assert "nope.toml" in line


@pytest.mark.parametrize(
    "damage, expected",
    [
        pytest.param(lambda t: t.encode() + b"\n# caf\xe9\n", "cannot read scenario: not UTF-8 text (byte",
                     id="not-utf8"),
        pytest.param(lambda t: (t + "x = " + "[" * 3000 + "]" * 3000 + "\n").encode(),
                     "not valid TOML: arrays or tables nested too deeply", id="deep-nesting"),
        pytest.param(lambda t: substitute(t, r"^trials = \d+", "trials = " + "9" * 5000).encode(),
                     "not valid TOML: a number with too many digits to read", id="5000-digits"),
        pytest.param(lambda t: t.encode() + b"# " + b"x" * (1 << 20) + b"\n",
                     "more than the 1,048,576 a scenario may have", id="too-big"),
    ],
)  # fmt: skip
def test_an_unreadable_scenario_is_one_line(tmp_path, damage, expected):
    (tmp_path / "scen.toml").write_bytes(damage(tiny_text()))
    line = run_bad(tmp_path, "scen.toml")
    assert line.startswith("ncs-des: error: scen.toml: ") and expected in line, line


@pytest.mark.parametrize(
    "map_name, content, expected",
    [
        pytest.param("/dev/zero", None, "cannot read map: not a regular file", id="dev-zero"),
        pytest.param("folder", None, "cannot read map: not a regular file", id="folder"),
        pytest.param("latin1.txt", b"...\n.F\xe9\n", "cannot read map: not UTF-8 text", id="not-utf8"),
        pytest.param("big.txt", b"." * (1 << 20) + b"F\n", "more than the 1,048,576 a map may have", id="too-big"),
        pytest.param(
            "secret.txt", b"root:x:0:0:root:/root:/bin/bash\n", "map row 1, column 1: not a map cell", id="not-a-map"
        ),
    ],
)
def test_an_unreadable_map_is_one_line_that_never_echoes_it(tmp_path, map_name, content, expected):
    if map_name == "folder":
        (tmp_path / "folder").mkdir()
    if content is not None:
        (tmp_path / map_name).write_bytes(content)
    write(tmp_path, substitute(tiny_text(), r'^map = ".*"', f"map = {map_name!r}".replace("'", '"')))
    line = run_bad(tmp_path, "scen.toml")
    assert "world.map" in line and expected in line, line
    assert "root" not in line and "\\xe9" not in line and "é" not in line


@pytest.mark.parametrize(
    "override, expected",
    [
        pytest.param("run.trials", ("--set", "run.trials", "KEY=VALUE"), id="no-equals"),
        pytest.param(
            "run.trials=-5", ("scen.toml", "run.trials", "greater than or equal to 1", "-5"), id="out-of-range"
        ),
        pytest.param("learner.betta=0.9", ("scen.toml", "learner.betta", "unknown key"), id="unknown-key"),
        pytest.param("changes.-1.at_trial=5", ("--set changes.-1.at_trial", "no such list item"), id="negative-index"),
        pytest.param(
            "run.trials=" + "9" * 5000,
            ("scen.toml", "run.trials", "Unable to parse input string as an integer"),
            id="5000-digits",
        ),
        pytest.param(
            "run.trials=" + "[" * 3000 + "]" * 3000, ("scen.toml", "run.trials", "valid integer"), id="deep-nesting"
        ),
    ],
)
def test_bad_set(tmp_path, override, expected):
    write(tmp_path, tiny_text())
    line = run_bad(tmp_path, "scen.toml", "--set", override)
    for text in expected:
        assert text in line


def test_set_is_validated_like_the_file(tmp_path):
    write(tmp_path, tiny_text())
    line = run_bad(tmp_path, "scen.toml", "--set", "run.exploit_trials=301")
    assert "scen.toml" in line and "exploit_trials" in line


def test_nonexistent_output_folder(tmp_path):
    write(tmp_path, tiny_text())
    line = run_bad(tmp_path, "scen.toml", out="/nonexistent/dir/x.h5")
    assert "/nonexistent/dir/x.h5" in line
    assert "does not exist" in line
    assert not Path("/nonexistent").exists()


def test_output_folder_is_a_file(tmp_path):
    write(tmp_path, tiny_text())
    (tmp_path / "afile").write_text("x")
    line = run_bad(tmp_path, "scen.toml", out="afile/x.h5")
    assert "afile/x.h5" in line


@pytest.mark.skipif(hasattr(os, "geteuid") and os.geteuid() == 0, reason="root can write to any folder")
def test_unwritable_output_folder(tmp_path):
    write(tmp_path, tiny_text())
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        line = run_bad(tmp_path, "scen.toml", out="ro/x.h5")
        assert "ro/x.h5" in line and "not writable" in line
        assert listing(ro) == []
    finally:
        ro.chmod(0o700)


def test_bad_jobs(tmp_path):
    write(tmp_path, tiny_text())
    line = run_bad(tmp_path, "scen.toml", "--jobs", "0")
    assert "--jobs" in line


def test_a_usage_error_is_one_line_not_a_usage_block(tmp_path):
    write(tmp_path, tiny_text())
    line = run_bad(tmp_path, "scen.toml", "--jobs", "abc")
    assert line == "ncs-des: error: argument --jobs: invalid int value: 'abc' (see ncs-des run --help)"
    assert assert_usage_error(cli(tmp_path, "frobnicate")).startswith(
        "ncs-des: error: argument command: invalid choice"
    )


@pytest.mark.slow
def test_jobs_beyond_the_cpus_are_capped_with_a_note(tmp_path):
    write(tmp_path, tiny_text())
    cpus = len(os.sched_getaffinity(0))
    proc = cli(tmp_path, "run", "scen.toml", "-o", "o.h5", "--no-progress", "--set", "run.trials=60",
               "--set", "run.exploit_trials=10", "--jobs", cpus + 3)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == (
        f"ncs-des: note: --jobs {cpus + 3} is more than the {cpus} CPUs this process may use; running {cpus} at once\n"
    )


@pytest.mark.parametrize(
    "out, expected",
    [("", "ncs-des: error: -o: expected a history file name, got an empty one"),
     ("/dev/null", "ncs-des: error: /dev/null: is not a regular file (a device, a pipe or a socket); "
                   "name a history file with -o")],
)  # fmt: skip
def test_an_output_that_is_no_file_name_is_refused(tmp_path, out, expected):
    write(tmp_path, tiny_text())
    before = listing(tmp_path)
    line = assert_usage_error(cli(tmp_path, "run", "scen.toml", "-o", out, "--force", "--no-progress"))
    assert line == expected
    assert listing(tmp_path) == before


def test_a_closed_pipe_ends_quietly(tmp_path):
    """``ncs-des plugins | head -3``: the reader has gone before the output is written."""
    read_end, write_end = os.pipe()
    os.close(read_end)  # every write now fails with EPIPE, whatever the pipe's buffer
    proc = subprocess.run([sys.executable, "-m", "ncs_des", "plugins"], stdout=write_end, stderr=subprocess.PIPE,
                          text=True, timeout=120)  # fmt: skip
    os.close(write_end)
    assert proc.returncode == 141 and proc.stderr == ""


# ----------------------------------------------------------- output refusal
def test_existing_output_refused_without_force(tmp_path):
    write(tmp_path, tiny_text())
    out = tmp_path / "out.h5"
    original = b"an earlier history, not to be touched\x00\x01"
    out.write_bytes(original)
    mtime = out.stat().st_mtime_ns
    before = listing(tmp_path)
    proc = cli(tmp_path, "run", "scen.toml", "-o", "out.h5", "--no-progress")
    line = assert_usage_error(proc)
    assert "out.h5" in line and "--force" in line
    assert out.read_bytes() == original
    assert out.stat().st_mtime_ns == mtime
    assert listing(tmp_path) == before


def test_stale_partial_refused_without_force(tmp_path):
    write(tmp_path, tiny_text())
    partial = tmp_path / "out.h5.partial"
    partial.write_bytes(b"stale")
    proc = cli(tmp_path, "run", "scen.toml", "-o", "out.h5", "--no-progress")
    line = assert_usage_error(proc)
    # not a folder ncs-des wrote: --force would not delete it either (issue 25)
    assert "out.h5.partial: is not a partial history ncs-des wrote (it is not a folder)" in line
    assert partial.read_bytes() == b"stale"
    assert not (tmp_path / "out.h5").exists()


def test_existing_output_replaced_with_force(tmp_path):
    write(tmp_path, tiny_text())
    out = tmp_path / "out.h5"
    out.write_bytes(b"an earlier history")
    proc = cli(tmp_path, "run", "scen.toml", "-o", "out.h5", "--no-progress", "--force",
               "--set", "run.trials=20", "--set", "run.exploit_trials=5")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert h5py.is_hdf5(out)
    with h5py.File(out, "r") as f:
        assert f.attrs["format"] == "ncs-des-history"
        assert sorted(f["runs"]) == ["0", "1"]
        assert f["runs/0/trials/steps"].shape == (20,)
    assert not (tmp_path / "out.h5.partial").exists()
    assert listing(tmp_path) == ["out.h5", "scen.toml"]


def test_existing_output_refused_one_line_with_progress_bar(tmp_path):
    write(tmp_path, tiny_text())
    out = tmp_path / "out.h5"
    out.write_bytes(b"keep")
    proc = cli(tmp_path, "run", "scen.toml", "-o", "out.h5")  # progress bar on (the default)
    assert out.read_bytes() == b"keep"
    assert_usage_error(proc)


def test_output_is_a_folder_with_force(tmp_path):
    write(tmp_path, tiny_text())
    (tmp_path / "adir").mkdir()
    proc = cli(tmp_path, "run", "scen.toml", "-o", "adir", "--no-progress", "--force",
               "--set", "run.trials=20", "--set", "run.exploit_trials=0", "--runs", "1")
    assert not (tmp_path / "adir.partial").exists()
    line = assert_usage_error(proc)
    assert "adir" in line


def test_move_food_outside_the_map_is_rejected_before_running(tmp_path):
    text = tiny_text() + '\n[[changes]]\nat_trial = 100\nkind = "move_food"\nto = [9, 9]\n'
    write(tmp_path, text)
    proc = cli(tmp_path, "validate", "scen.toml")
    assert proc.returncode == 2, proc.stdout
    line = run_bad(tmp_path, "scen.toml")
    assert "scen.toml" in line and "changes.0.to" in line


# ----------------------------------------------------------- other commands
def test_validate_shipped_scenarios():
    """Every shipped scenario passes what ``validate`` checks (in this process: one interpreter start-up,
    not one per file); the command itself on one of them."""
    from ncs_des.config.loading import load
    from ncs_des.runs.runner import validate

    shipped = sorted(SCENARIOS.glob("*.toml"))
    names = {p.name for p in shipped}
    assert {"woods1.toml", "woods1-nonstationary.toml", "cartpole.toml"} <= names
    for p in shipped:
        validate(load(p))  # raises ScenarioError (the command's one line) on a bad scenario
    proc = cli(REPO, "validate", SCENARIOS / "woods1-nonstationary.toml")
    assert proc.returncode == 0, proc.stderr
    assert f"{SCENARIOS / 'woods1-nonstationary.toml'}: ok (10 runs x 30000 trials, 1 change)" in proc.stdout


def test_validate_applies_overrides(tmp_path):
    write(tmp_path, tiny_text())
    proc = cli(tmp_path, "validate", "scen.toml", "--set", "run.trials=1234", "--set", "run.runs=3")
    assert proc.returncode == 0, proc.stderr
    assert "3 runs x 1234 trials" in proc.stdout
    assert listing(tmp_path) == ["scen.toml"]


def test_validate_rejects_like_run(tmp_path):
    write(tmp_path, substitute(tiny_text(), r"^beta = [0-9.]+", "beta = 1.5"))
    line = assert_usage_error(cli(tmp_path, "validate", "scen.toml"))
    assert "scen.toml" in line and "learner.beta" in line


def test_plugins_lists_every_stage_with_its_plugins_and_their_parameters():
    proc = cli(REPO, "plugins")
    assert proc.returncode == 0, proc.stderr
    from ncs_des.plugins.stages import STAGES as CODE_STAGES

    assert [s.name for s in CODE_STAGES] == STAGES  # the README's list is the code's
    lines = proc.stdout.splitlines()
    heads = {
        ln.strip().split(":")[0]: i for i, ln in enumerate(lines) if ln.startswith("  ") and not ln.startswith("   ")
    }
    assert list(heads) == STAGES
    for stage in CODE_STAGES:  # the default is listed under its stage, marked
        start = heads[stage.name]
        block = lines[
            start + 1 : start + 1 + next(i for i, ln in enumerate(lines[start + 1 :]) if not ln.startswith("    "))
        ]
        assert any(ln.split()[:2] == [stage.default, "*"] for ln in block), (stage.name, block)
    assert re.search(r"params\.rbf\.spread_min +float > 0 = 0\.01 +spreads are kept", proc.stdout)
    assert re.search(r"params\.tncs_semi_markov\.reward_discount +float >= 0 = 0\.01", proc.stdout)


# ------------------------------------------------- commands on a real history
@pytest.fixture(scope="module")
def history(tmp_path_factory):
    d = tmp_path_factory.mktemp("hist")
    write(d, tiny_text())
    proc = cli(d, "run", "scen.toml", "-o", "h.h5", "--no-progress")
    assert proc.returncode == 0, proc.stderr
    return d / "h.h5", proc


def _expected_numbers(path):
    with h5py.File(path, "r") as f:
        exploit_means, mu_last, mu_first = [], [], []
        for k in f["runs"]:
            t = f[f"runs/{k}/trials"]
            steps, exploit, mu = t["steps"][()], t["exploit"][()], t["mean_mu"][()]
            exploit_means.append(steps[exploit == 1].mean())
            mu_last.append(mu[-1])
            mu_first.append(mu[0])
    return float(np.mean(exploit_means)), float(np.mean(mu_first)), float(np.mean(mu_last))


def test_run_prints_summary(history):
    path, proc = history
    assert "wrote" in proc.stdout and "h.h5" in proc.stdout
    exploit, mu_first, mu_last = _expected_numbers(path)
    assert f"exploit {exploit:.2f}" in proc.stdout
    assert f"last trial {mu_last:.3f}" in proc.stdout
    assert f"first trial {mu_first:.3f}" in proc.stdout
    assert "runs: 2 (2 complete), trials: 300" in proc.stdout
    assert "optimum 1.688" in proc.stdout


def test_summary_command(history):
    path, run_proc = history
    proc = cli(path.parent, "summary", path.name)
    assert proc.returncode == 0, proc.stderr
    exploit, _, mu_last = _expected_numbers(path)
    assert f"exploit {exploit:.2f}" in proc.stdout
    assert f"last trial {mu_last:.3f}" in proc.stdout
    # the same summary the run printed after "wrote ...", and a last line of the run's metadata
    *lines, last = proc.stdout.strip().splitlines()
    assert "\n".join(lines) in run_proc.stdout and last.startswith("metadata: ncs-des ")


def test_summary_of_missing_history(tmp_path):
    line = assert_usage_error(cli(tmp_path, "summary", "nothere.h5"))
    assert "nothere.h5" in line


def test_summary_of_non_history(tmp_path):
    write(tmp_path, tiny_text())
    line = assert_usage_error(cli(tmp_path, "summary", "scen.toml"))
    assert "scen.toml" in line


def test_plot_command(history, tmp_path):
    path, _ = history
    out = tmp_path / "figs"
    proc = cli(tmp_path, "plot", path, "-o", out)
    assert proc.returncode == 0, proc.stderr
    written = [Path(ln.split("wrote ", 1)[1]) for ln in proc.stdout.splitlines() if ln.startswith("wrote ")]
    assert len(written) >= 3
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(p.name for p in written)
    assert {"h-steps.png", "h-mu.png", "h-match.png"} <= set(names)
    for p in out.iterdir():
        data = p.read_bytes()
        assert data.startswith(PNG_MAGIC) and len(data) > 1000


def test_plot_output_dir_is_a_file(history, tmp_path):
    path, _ = history
    (tmp_path / "notadir").write_text("x")
    line = assert_usage_error(cli(tmp_path, "plot", path, "-o", "notadir"))
    assert "notadir" in line
