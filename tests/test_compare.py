"""``ncs-des compare``: the statistics on hand-made samples (exact Mann-Whitney p-values counted by
hand, the Vargha-Delaney A by hand, the bootstrap interval's coverage), and the command on two
short real histories and a study folder (per-run values, --csv columns, bad inputs in one line)."""

import csv
import io
import itertools
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from ncs_des.analysis.compare import compare, mann_whitney, median_interval, vargha_delaney
from ncs_des.analysis.summary import per_run

from helpers import assert_usage_error, cli

WOODS1 = Path(__file__).resolve().parents[1] / "scenarios" / "woods1.toml"


def exact_two_sided_p(x, y) -> float:
    """The exact two-sided Mann-Whitney p-value by counting: every way of splitting the pooled
    (tie-free) ranks into groups of len(x) and len(y), the share whose U is as extreme as x's."""
    pooled = sorted([*x, *y])
    m, n = len(x), len(y)
    u_obs = sum(a > b for a in x for b in y)
    us = []
    for chosen in itertools.combinations(range(m + n), m):
        xs = [pooled[i] for i in chosen]
        ys = [pooled[i] for i in range(m + n) if i not in chosen]
        us.append(sum(a > b for a in xs for b in ys))
    low = sum(u <= u_obs for u in us) / len(us)
    high = sum(u >= u_obs for u in us) / len(us)
    return min(1.0, 2 * min(low, high))


# U of x over y counted by hand, and the exact p: for 3 v 3 the U counts over 0..9 are 1,1,2,3,3,3,3,2,1,1 (of 20)
@pytest.mark.parametrize(("x", "y", "u", "p"), [
    ([1, 2, 3], [4, 5, 6], 0, 2 * 1 / 20),
    ([1, 3, 5], [2, 4, 6], 3, 2 * (1 + 1 + 2 + 3) / 20),
    ([10, 11, 12, 13], [1, 2, 3], 12, 2 * 1 / 35),
    ([0.5, 7.0], [1.0, 2.0, 3.0, 4.0], 4, 1.0),  # 2 v 4: U = 4 is the middle of 0..8
])  # fmt: skip
def test_mann_whitney_gives_the_exact_u_and_p_of_small_tie_free_samples(x, y, u, p):
    got_u, got_p = mann_whitney(x, y)
    assert got_u == u
    assert got_p == pytest.approx(exact_two_sided_p(x, y), abs=1e-12)
    assert got_p == pytest.approx(min(1.0, p), abs=1e-12)


def test_the_2_v_4_case_counted():
    """The U distribution of 2 v 4 runs by hand: C(6, 2) = 15 splits, U counts 1,1,2,2,3,2,2,1,1 over 0..8."""
    counts = np.bincount([sum(a > b for a in xs for b in set(range(6)) - set(xs))
                          for xs in itertools.combinations(range(6), 2)])  # fmt: skip
    assert counts.tolist() == [1, 1, 2, 2, 3, 2, 2, 1, 1]
    # U = 4 is the middle: P(U <= 4) = 9/15, so the two-sided p is 1
    assert mann_whitney([0.5, 7.0], [1.0, 2.0, 3.0, 4.0])[1] == pytest.approx(1.0)


def test_mann_whitney_with_ties_is_scipys_and_drops_non_finite_values():
    x, y = [1.0, 2.0, 2.0, math.nan, 5.0], [2.0, 3.0, 3.0, 4.0, math.inf]
    u, p = mann_whitney(x, y)
    ref = stats.mannwhitneyu([1.0, 2.0, 2.0, 5.0], [2.0, 3.0, 3.0, 4.0], alternative="two-sided")
    assert (u, p) == (ref.statistic, ref.pvalue)
    assert u == 0 + 0.5 + 0.5 + 4  # 1: below all; each 2: one tie with 2; 5: above all four
    assert math.isnan(mann_whitney([], [1.0])[1])


def test_vargha_delaney_a_by_hand():
    # pairs of [1, 2, 2] over [2, 3]: (1,2)< (1,3)< (2,2)= (2,3)< (2,2)= (2,3)<  ->  (0 + 2 / 2) / 6
    assert vargha_delaney([1, 2, 2], [2, 3]) == pytest.approx(1 / 6)
    assert vargha_delaney([4, 5], [1, 2, 3]) == 1.0
    assert vargha_delaney([1, 2, 3], [4, 5]) == 0.0
    assert vargha_delaney([1, 2, 3], [1, 2, 3]) == 0.5
    x, y = [0.3, 1.7, 2.2, 9.0], [0.1, 2.0, 5.0]
    assert vargha_delaney(x, y) == pytest.approx(mann_whitney(x, y)[0] / (len(x) * len(y)))  # A = U / (m n)
    assert math.isnan(vargha_delaney([math.nan], [1.0]))


def test_median_interval_of_three_values_spans_them():
    """Bootstrap medians of [1, 2, 3] take 1 with probability 7/27 (two or three 1s), 3 likewise:
    both tails hold far more than 2.5%, so the interval is [1, 3] around the median 2."""
    assert median_interval([3.0, 1.0, 2.0]) == (2.0, 1.0, 3.0)
    assert median_interval([4.0]) == (4.0, 4.0, 4.0)
    assert all(math.isnan(v) for v in median_interval([math.nan]))


def test_median_interval_is_seeded():
    v = np.random.default_rng(5).exponential(size=25)
    assert median_interval(v, seed=3) == median_interval(v, seed=3)
    # (few resamples of an even count: the interval's ends fall between data values, so seeds tell apart)
    assert median_interval(v[:24], resamples=100, seed=3) != median_interval(v[:24], resamples=100, seed=4)
    median, low, high = median_interval(v)
    assert low <= median <= high and median == np.median(v)


def test_median_interval_covers_the_true_median_about_95_percent():
    """200 seeded samples of 40 exponential values (median ln 2): the percentile interval covers it
    in about 95% of them (binomial sd 1.5%)."""
    rng = np.random.default_rng(2026)
    covered = 0
    for i in range(200):
        _, low, high = median_interval(rng.exponential(size=40), resamples=2000, seed=i)
        covered += low <= math.log(2) <= high
    assert 0.89 <= covered / 200 <= 0.99, covered


def test_compare_tests_each_group_against_the_first():
    rows = compare([("a", [1, 2, 3]), ("b", [4, 5, 6]), ("c", [1, 2, 3, math.nan])])
    assert [r.group for r in rows] == ["a", "b", "c"]
    assert math.isnan(rows[0].p) and math.isnan(rows[0].a) and math.isnan(rows[0].u)
    assert (rows[1].u, rows[1].a) == (9.0, 1.0) and rows[1].p == pytest.approx(0.1)
    assert rows[2].values == (1.0, 2.0, 3.0) and rows[2].a == 0.5 and rows[2].p == pytest.approx(1.0)


# the command on real histories


@pytest.fixture(scope="module")
def histories(tmp_path_factory):
    """Two short woods1 histories of 3 runs each, their seeds (and beta) differing."""
    folder = tmp_path_factory.mktemp("compare")
    settings = (("a.h5", ["--set", "run.seed=1"]), ("b.h5", ["--set", "run.seed=2", "--set", "learner.beta=0.9"]))
    for name, extra in settings:
        proc = cli(folder, "run", WOODS1, "-o", name, "--set", "run.trials=200", "--set", "run.exploit_trials=50",
                   "--runs", "3", *extra)  # fmt: skip
        assert proc.returncode == 0, proc.stderr
    return folder


@pytest.mark.slow
def test_compare_prints_each_groups_runs_median_and_test(histories):
    proc = cli(histories, "compare", "a.h5", "b.h5")
    assert proc.returncode == 0, proc.stderr
    a, b = ([r["exploit_steps"] for r in per_run(histories / n)] for n in ("a.h5", "b.h5"))
    (ra, rb) = compare([("a.h5", a), ("b.h5", b)])
    lines = proc.stdout.splitlines()
    assert "Mann-Whitney" in lines[0] and "Vargha-Delaney" in lines[0]
    assert lines[2] == "exploit_steps"  # the maze's headline figure by default
    assert lines[3].split()[:4] == ["group", "runs", "median", "95%"]
    first, second = lines[4].split(), lines[5].split()
    assert first[:3] == ["a.h5", "3", f"{ra.median:.3g}"] and first[5:8] == ["-", "-", "-"]
    assert second[:3] == ["b.h5", "3", f"{rb.median:.3g}"]
    assert second[-3:] == [f"{v:.3g}" for v in b]  # the per-run values, in run order
    assert f"{rb.p:.3g}" in second and f"{rb.a:.3g}" in second


@pytest.mark.slow
def test_compare_csv_has_a_row_per_metric_and_group(histories):
    proc = cli(histories, "compare", "a.h5", "b.h5", "--metric", "final_mean_mu", "--metric", "exploit_steps", "--csv")
    assert proc.returncode == 0, proc.stderr
    rows = list(csv.DictReader(io.StringIO(proc.stdout)))
    assert list(rows[0]) == ["metric", "group", "runs", "median", "ci_low", "ci_high", "U", "p", "A", "values"]
    assert [(r["metric"], r["group"]) for r in rows] == [
        ("final_mean_mu", "a.h5"), ("final_mean_mu", "b.h5"), ("exploit_steps", "a.h5"), ("exploit_steps", "b.h5")]
    mu_a, mu_b = ([r["final_mean_mu"] for r in per_run(histories / n)] for n in ("a.h5", "b.h5"))
    u, p = mann_whitney(mu_b, mu_a)
    assert rows[0]["p"] == rows[0]["U"] == rows[0]["A"] == ""
    assert float(rows[1]["U"]) == u and float(rows[1]["p"]) == pytest.approx(p, rel=1e-8)
    assert float(rows[1]["A"]) == pytest.approx(vargha_delaney(mu_b, mu_a), rel=1e-8)
    assert [float(v) for v in rows[1]["values"].split()] == pytest.approx(mu_b, rel=1e-8)
    assert float(rows[1]["ci_low"]) <= float(rows[1]["median"]) <= float(rows[1]["ci_high"])


@pytest.mark.slow
def test_compare_takes_a_study_folders_points_as_groups(histories, tmp_path):
    study = tmp_path / "study"
    study.mkdir()
    for n in ("a.h5", "b.h5"):
        shutil.copy(histories / n, study / n)
    points = [{"file": "a.h5", "values": {"learner.beta": 0.2}}, {"file": "b.h5", "values": {"learner.beta": 0.9}},
              {"file": "missing.h5", "values": {"learner.beta": 0.5}}]  # fmt: skip
    (study / "study.json").write_text(json.dumps({"points": points}), encoding="utf-8")
    proc = cli(tmp_path, "compare", "study", histories / "b.h5", "--csv")
    assert proc.returncode == 0, proc.stderr
    rows = list(csv.DictReader(io.StringIO(proc.stdout)))
    assert [r["group"] for r in rows] == ["study: point 0 (learner.beta = 0.2)", "study: point 1 (learner.beta = 0.9)",
                                          "study: point 2 (learner.beta = 0.5)", str(histories / "b.h5")]
    assert rows[2]["runs"] == "0" and rows[2]["median"] == ""  # a point not run yet: no runs
    assert rows[1]["values"] == rows[3]["values"] and rows[1]["A"] == rows[3]["A"]


@pytest.mark.slow
@pytest.mark.parametrize(("args", "expected"), [
    (["a.h5", "b.h5", "--metric", "time_to_nowhere"],
     "--metric time_to_nowhere: not a per-run figure of these histories (known: exploit_reached, exploit_steps, "
     "final_mean_hidden, final_mean_mu, learning_steps_ma50)"),
    (["a.h5", "none.h5"], "none.h5"),
    (["a.h5", "."], "a folder without study.json"),
    (["a.h5", "notes.txt"], "notes.txt"),
])  # fmt: skip
def test_bad_inputs_are_one_line(histories, args, expected):
    (histories / "notes.txt").write_text("not a history\n", encoding="utf-8")
    line = assert_usage_error(cli(histories, "compare", *args))
    assert expected in line, line
