"""The one-sided rank-sum column of docs/beyond.md's Woods1 gradient table, by ncs-des compare's test.

Usage: python reproduce/beyond/rank_sums.py [reproduce/beyond/beyond-numbers.txt]

Reads the per-run "first trial with a 50-trial moving average <= 5 steps" of each history in
the numbers file's "early" section (the first line is plain RBF), and prints, for each other
history, the one-sided Mann-Whitney p that its runs get there sooner
(``ncs_des.analysis.compare.mann_whitney(x, rbf, alternative="less")``, scipy: exact without
ties, else the normal approximation with tie correction), its Vargha-Delaney A, and the exact
permutation p the numbers file printed (beyond_numbers.py's own count) beside it.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

from ncs_des.analysis.compare import mann_whitney, vargha_delaney

NEVER = 1e9
LINE = re.compile(r"^(\S+): first trial with moving average <= 5: .*?per run \[([^\]]*)\].*?(?:p = ([0-9.]+))?$")


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("numbers", nargs="?", default="reproduce/beyond/beyond-numbers.txt")
    path = Path(p.parse_args().numbers)
    lines = path.read_text(encoding="utf-8").splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("# early:"))
    rows = []
    for line in lines[start + 1 :]:
        if line.startswith("#"):
            break
        m = LINE.match(line)
        if m:  # a run that never gets there ranks above every run that does (a finite stand-in: compare drops inf)
            runs = [NEVER if v.strip() == "None" else float(v) for v in m.group(2).split(",")]
            rows.append((m.group(1), runs, m.group(3)))
    name0, base, _ = rows[0]
    print(f"# .venv/bin/python reproduce/beyond/rank_sums.py {path}")
    print(f"# against {name0}: one-sided Mann-Whitney p (ncs-des compare's test), Vargha-Delaney A, and the exact "
          "permutation p of beyond_numbers.py")
    for name, runs, exact in rows[1:]:
        u, p = mann_whitney(runs, base, alternative="less")
        print(f"{name}: U {u:g}, p {p:.3f}, A {vargha_delaney(runs, base):.3f} (exact permutation p {exact})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
