"""Environment steps per second on Woods1, P = 1000, GA on (prints; asserts nothing).

    .venv/bin/python benchmarks/bench_woods1.py [--trials N] [--population P]

Same as ``ncs-des bench``.  Run it on an otherwise idle machine: it measures
one core.
"""

import sys

from ncs_des.cli import main

if __name__ == "__main__":
    sys.exit(main(["bench", *sys.argv[1:]]))
