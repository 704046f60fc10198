"""Print the numbers of docs/results.md, "Rule evolution: the paper's questions
answered from the birth log" (issue 13), from histories of the shipped scenarios:

    .venv/bin/ncs-des run scenarios/woods1-constructivism.toml -o woods1-constructivism.h5 --jobs 2
    .venv/bin/ncs-des run scenarios/woods1-nonstationary-constructivism.toml -o woods1-nonstationary-constructivism.h5 --jobs 2
    .venv/bin/ncs-des run scenarios/phototaxis-random-construct.toml -o phototaxis-random-construct.h5 --jobs 2
    .venv/bin/python reproduce/woods1/lineage_numbers.py woods1-constructivism.h5 woods1-nonstationary-constructivism.h5 \\
        phototaxis-random-construct.h5

Every number comes from the ncs_des.analysis calls named beside it; the
definitions (founder, alive after a trial, lineage) are docs/history.md's.
"""  # noqa: E501 - the usage lines, printed by --help as they stand, keep one command a line

import argparse

import numpy as np
import pandas as pd

from ncs_des import analysis as an
from ncs_des.analysis.cells import cell_report, maze_at

CONTROL = 15000  # Fig. 5's change; Fig. 4 is measured at the same trial as a control


def founders(path: str) -> None:
    """Q1: how many founders the final rule-base descends from (an.founders)."""
    rows = []
    for run in an.run_indices(path):
        f = an.founders(path, run)
        rows.append((len(f), f["alive"].iloc[0] / f["alive"].sum(), int((f["operator"] == "cover").sum())))
    n, top, covers = (np.array(c) for c in zip(*rows, strict=True))
    print(f"{path}: founders of the final rule-base per run: {n.tolist()} (median {np.median(n):g}); "
          f"the largest founder's share {np.round(top, 2).tolist()} (median {np.median(top):.2f}); "
          f"founders that were covering rules: {covers.tolist()}")


def deciding_rules(path: str) -> pd.DataFrame:
    """Q2 (a maze): the rules of each blank cell's exploit action set [A] in the final rule-base, one row per
    (run, cell, rule), with the rule's age and hidden count (an.rules; the exploit choice: cells.cell_report)."""
    parts = []
    for run in an.run_indices(path):
        rules = an.rules(path, run)
        world, learner, _ = maze_at(path, run)
        for entry in cell_report(world, learner):
            r, c = entry["cell"]
            chosen = rules[rules[f"act_r{r}c{c}"] == entry["action"]] if entry["action"] >= 0 else rules.iloc[:0]
            parts.append(chosen[["fitness", "hidden", "age"]].assign(
                run=run, cell=f"r{r}c{c}", fittest=chosen["fitness"] == chosen["fitness"].max()))
    return pd.concat(parts)


def learning_end(path: str) -> int:
    """The number of learning trials: after them the exploit phase writes no rules (GA off, no covering wanted)."""
    exploit = an.trials(path, "exploit")[0]
    return int(np.argmax(exploit > 0)) if (exploit > 0).any() else len(exploit)


def ages(path: str) -> None:
    """Q2: the age of the rules that decide each cell, and of the one-node and multi-node rules, in trials
    from their birth to the end of learning (an.rules' ``age`` less the exploit trials, which write no rules)."""
    end = learning_end(path)
    shift = int(an.trials(path, "trial").shape[1]) - end
    print(f"{path}: ages are trials from birth to the end of learning (trial {end}; the final "
          f"snapshot's age less {shift})")
    if an.world_kind(path) == "grid":
        d = deciding_rules(path)
        d["age"] -= shift
        per_cell = d.groupby(["cell", "run"])["age"].median().groupby("cell").median()
        fittest = d[d["fittest"]].groupby(["cell", "run"])["age"].min().groupby("cell").median()
        print(f"    the age of the rules in each blank cell's exploit [A] in the final rule-base, "
              f"the median over {d['run'].nunique()} runs of each run's median | of [A]'s fittest rule:")
        for cell in per_cell.index:
            print(f"    {cell}: {per_cell[cell]:7.0f} | {fittest[cell]:7.0f}")
        d["nodes"] = np.where(d["hidden"] >= 2, "2+ nodes", "1 node")
        per_run = d.groupby(["run", "nodes"])["age"].median().unstack()
        gap = (per_run["2+ nodes"] - per_run["1 node"]).round().tolist()
        print("    pooled [A] members: " + "; ".join(f"{k}: {v.size} rules, median age {v.median():.0f}" for k,
                                                     v in d.groupby("nodes")["age"])
              + f"; per run, the 2+ node members' median age less the 1-node members': {gap}")  # fmt: skip
    if an.world_kind(path) == "grid":
        living = pd.concat(an.rules(path, run)[["hidden", "age"]].assign(run=run) for run in an.run_indices(path))
    else:
        living = pd.concat(g.loc[g["alive"],
                                 ["hidden",
                                  "lifetime_so_far"]].rename(columns={"lifetime_so_far": "age"}).assign(run=run)
                           for run, g in ((r, an.genealogy(path, r)) for r in an.run_indices(path)))  # fmt: skip
    living["age"] -= shift
    living["nodes"] = np.where(living["hidden"] >= 2, "2+ nodes", "1 node")
    by = living.groupby("nodes")["age"]
    per_run = living.groupby(["run", "nodes"])["age"].median().unstack()
    gap = (per_run["2+ nodes"] - per_run["1 node"]).round().astype(int).tolist()
    print(f"{path}: every living rule at the end: " + "; ".join(
        f"{k}: {v.size} rules, median age {v.median():.0f}, mean {v.mean():.0f}" for k, v in by)
        + f"; per run, the 2+ node rules' median age less the 1-node rules': {gap}")  # fmt: skip


def clade_roots(g: pd.DataFrame, trial: int, living: np.ndarray) -> np.ndarray:
    """For each rule at positions ``living``, the position of its ancestor alive after ``trial`` (or,
    for a line founded later, that founder): one step up each pass, all rules at once."""
    ids = g.index.to_numpy()
    parent = np.searchsorted(ids, g["parent"].to_numpy())
    parent[g["parent"].to_numpy() < 0] = -1
    born = g["birth_trial"].to_numpy()
    pos = living.copy()
    while True:
        up = (born[pos] > trial) & (parent[pos] >= 0)
        if not up.any():
            return pos
        pos[up] = parent[pos[up]]


def change(path: str, trial: int) -> None:
    """Q3: after a change at ``trial``, the share of the final rules born since, and the hidden nodes of
    the lineages that rise and fall (founder clades, and the clade of every rule alive at the change)."""
    born_after, median_birth, founder_rows, clade_rows, new_founders, newborn, late = [], [], [], [], [], [], []
    for run in an.run_indices(path):
        g = an.genealogy(path, run)
        end = g[g["alive"]]
        born_after.append(float((end["birth_trial"] >= trial).mean()))
        median_birth.append(float(end["birth_trial"].median()))
        ga = g[g["operator"] == "ga"]
        window = [ga.loc[(ga["birth_trial"] >= a) & (ga["birth_trial"] < b), "hidden"].mean()
                  for a, b in ((trial - 1000, trial), (trial, trial + 1000), (trial + 1000, trial + 3000))]  # fmt: skip
        newborn.append(window)
        before = an.founders(path, run, trial - 1)
        after = an.founders(path, run)
        end_counts = after[["alive"]].rename(columns={"alive": "alive_end"})
        both = before[["alive", "alive_hidden"]].join(end_counts, how="left").fillna({"alive_end": 0})
        founder_rows.append(both.assign(run=run))
        new_founders.append(len(after.index.difference(before.index)))
        at_change = np.flatnonzero(an.alive_after(g, trial - 1))
        roots = clade_roots(g, trial - 1, np.flatnonzero(g["alive"].to_numpy()))
        size = pd.Series(roots).value_counts().reindex(at_change, fill_value=0)
        clade_rows.append(pd.DataFrame({"end": size.to_numpy(), "hidden": g["hidden"].to_numpy()[at_change],
                                        "run": run}))
        late.append(int((g["birth_trial"].to_numpy()[roots] >= trial).sum()))
    print(f"{path}: final rules born at trial {trial} or later, per run: {np.round(born_after, 3).tolist()} "
          f"(median {np.median(born_after):.3f}); their median birth trial per run: "
          f"{np.round(median_birth).astype(int).tolist()}")
    print(f"    final rules whose line was founded at trial {trial} or later (by covering), per run: {late}")
    w = np.array(newborn)
    print(f"    mean hidden nodes of GA offspring at birth, trials {trial - 1000}..{trial - 1} | "
          f"{trial}..{trial + 999} | "
          f"{trial + 1000}..{trial + 2999}: {w[:, 0].mean():.2f} | {w[:, 1].mean():.2f} | {w[:, 2].mean():.2f} "
          f"(mean over runs; per run after - before: {np.round(w[:, 1] - w[:, 0], 2).tolist()})")
    f = pd.concat(founder_rows)
    rise, fall = f[f["alive_end"] > f["alive"]], f[f["alive_end"] < f["alive"]]
    print(f"    founder clades alive after trial {trial - 1}: {len(f)}; larger at the end: {len(rise)} "
          f"(their members' mean hidden at the change {rise['alive_hidden'].mean():.2f}), smaller: {len(fall)} "
          f"({fall['alive_hidden'].mean():.2f}), of which extinct: {int((fall['alive_end'] == 0).sum())}; "
          f"founders of the final rules founded after the change, per run: {new_founders}")
    c = pd.concat(clade_rows)
    groups = {"rising (2+ at the end)": c[c["end"] >= 2], "holding (1)": c[c["end"] == 1],
              "extinct (0)": c[c["end"] == 0]}
    print(f"    the clade of each rule alive after trial {trial - 1} ({len(c)} over {c['run'].nunique()} "
          "runs), by its size at the end:")
    for name, part in groups.items():
        share = (part["hidden"] >= 2).mean() if len(part) else np.nan
        print(f"      {name}: {len(part)} clades, their roots' mean hidden {part['hidden'].mean():.2f}, "
              f"share with 2+ nodes {share:.2f}, {part['end'].sum()} final rules")
    print(f"      rising roots' mean hidden against random roots drawn as many per run: p = {permutation_p(c):.3f} "
          "(one-sided, 10,000 draws)")


def permutation_p(c: pd.DataFrame, draws: int = 10_000) -> float:
    """How often the mean hidden of as many roots per run as rose, drawn at random from those alive at the
    change, reaches the rising roots' mean (seeded; clades are not independent, so a guide, not a test)."""
    rng = np.random.default_rng(13)
    rising = c["end"] >= 2
    observed = c.loc[rising, "hidden"].mean()
    total = np.zeros(draws)
    for _run, part in c.groupby("run"):
        k = int((part["end"] >= 2).sum())
        if k:
            keys = rng.random((draws, len(part))).argsort(axis=1)[:, :k]
            total += part["hidden"].to_numpy()[keys].sum(axis=1)
    return float(np.mean(total / rising.sum() >= observed))


def main(paths: list[str]) -> None:
    for path in paths:
        founders(path)
    for path in paths:
        ages(path)
    for path in paths:
        changes = an.change_trials(path)
        if an.world_kind(path) == "grid":
            change(path, changes[0] if changes else CONTROL)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("histories", nargs="*", metavar="HISTORY.h5")
    main(ap.parse_args().histories)
