"""NCS learns Woods1: a short run with the paper's parameters beats a random walk by far."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from ncs_des import analysis as an
from ncs_des.cli import main

REPO = Path(__file__).resolve().parents[1]
WOODS1 = REPO / "scenarios" / "woods1.toml"

TRIALS = 3000
EXPLOIT = 300
OPTIMUM = 1.6875  # mean shortest path to food over Woods1's 16 blank cells
RANDOM_WALK = 27.0


@pytest.fixture(scope="module")
def learned(tmp_path_factory):
    d = tmp_path_factory.mktemp("learning")
    scen = d / "woods1.toml"
    scen.write_text(WOODS1.read_text(encoding="utf-8"), encoding="utf-8")
    out = d / "woods1.h5"
    rc = main(
        [
            "run", str(scen), "-o", str(out), "--no-progress", "--runs", "1",
            "--set", f"run.trials={TRIALS}", "--set", f"run.exploit_trials={EXPLOIT}",
            "--set", "run.seed=1", "--set", "record.snapshot_every=0",
        ]
    )
    assert rc == 0
    return out


@pytest.mark.slow
def test_uses_the_paper_parameters(learned):
    r = an.resolved_scenario(learned)
    lp = r["learner"]
    assert lp["population"] == 1000
    assert (lp["f0"], lp["beta"], lp["gamma"], lp["phi"], lp["ga_rate"]) == (20.0, 0.9, 0.3, 0.5, 0.25)
    assert lp["hidden"] == 4
    assert r["world"]["map"] == "woods1"
    assert r["run"]["trials"] == TRIALS and r["run"]["exploit_trials"] == EXPLOIT


@pytest.mark.slow
def test_learns_far_better_than_random(learned):
    steps = an.trials(learned, "steps")[0]
    exploit = an.trials(learned, "exploit")[0]
    assert steps.shape == (TRIALS,)
    assert np.isfinite(steps).all() and steps.min() >= 1
    learning = steps[exploit == 0]
    assert len(learning) == TRIALS - EXPLOIT
    last = learning[-500:].mean()
    first = learning[:100].mean()
    assert last < 8, f"mean steps over the last 500 learning trials: {last:.2f} (random walk ~{RANDOM_WALK})"
    assert last < first / 2, (first, last)
    exploit_mean = steps[exploit == 1].mean()
    assert exploit_mean < 4, f"exploit-phase mean steps {exploit_mean:.2f} (optimum {OPTIMUM})"
    # nothing can beat the shortest paths (300 random starts: a margin for sampling)
    assert exploit_mean > OPTIMUM - 0.25
    s = an.summary(learned)
    assert s["optimal_steps"] == pytest.approx(OPTIMUM)
    assert s["exploit_steps"] == pytest.approx(exploit_mean)


@pytest.mark.slow
def test_mean_mu_falls(learned):
    mu = an.trials(learned, "mean_mu")[0]
    assert mu.min() >= 0 and mu.max() <= 1
    assert mu[-1] < mu[0], (mu[0], mu[-1])
    # not a one-trial blip: the last 300 trials against the first 100
    assert mu[-EXPLOIT:].mean() < mu[:100].mean()


@pytest.mark.slow
def test_summary_printed_after_run_reports_it(learned, capsys):
    rc = main(["summary", str(learned)])
    assert rc == 0
    text = capsys.readouterr().out
    m = re.search(r"exploit (\d+\.\d\d)", text)
    assert m and float(m.group(1)) < 4
