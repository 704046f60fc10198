"""A newcomer's rough edges (issue 25 section 11): bench options, plot of a folder, the reports' --csv.

Each case must be one clean line (status 2): ``bench`` options the benchmark scenario refuses (they
were status 1 with pydantic's text, or "best: 0" for ``--repeat 0``), ``plot`` of a study folder
without ``--by`` and of a plain folder (they said "no such history file"), and the new ``--csv``
of ``cells`` and of one history's ``summary`` on a file that is no history.
"""

from __future__ import annotations

import json


def cases(folder):
    study = folder / "study"
    study.mkdir()
    points = [{"file": "point-000.h5", "values": {"learner.gamma": "0.3"}, "overrides": ["learner.gamma=0.3"]}]
    (study / "study.json").write_text(json.dumps({"study": "s.toml", "replicates": 1, "points": points}))
    plain = folder / "plain"
    plain.mkdir()
    (folder / "text.h5").write_text("not a history\n")
    out = []
    for option, value in (("--trials", "0"), ("--trials", "-5"), ("--population", "0"), ("--population", "1"),
                          ("--seed", "-1"), ("--repeat", "0"), ("--repeat", "-1")):  # fmt: skip
        out.append((f"bench {option} {value}", ["bench", option, value], folder))
    out.append(("bench --arena --repeat 0", ["bench", "--arena", "missing.toml", "--repeat", "0"], folder))
    out.append(("plot a study folder without --by", ["plot", str(study)], folder))
    out.append(("plot a plain folder", ["plot", str(plain)], folder))
    out.append(("cells --csv of a non-history", ["cells", str(folder / "text.h5"), "--csv"], folder))
    out.append(("summary --csv of a non-history", ["summary", str(folder / "text.h5"), "--csv"], folder))
    out.append(("summary --csv of a missing file", ["summary", str(folder / "missing.h5"), "--csv"], folder))
    out.append(("trials --csv of a missing file", ["trials", str(folder / "missing.h5"), "--csv"], folder))
    return out
