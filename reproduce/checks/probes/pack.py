"""Packing and checksums (issue 25 §9, §8 write side): histories too large for the disk, flipped bytes in a packed history.

A scenario whose snapshots alone cannot fit on any disk (``validate`` and
``run``: refused in one line, nothing written), and a real small history
packed here, then damaged: a bit flipped in ``births/operator``'s chunk
(Fletcher-32 since issue 25), read by ``rules``, and one in the ``/scenario``
text (a ``sha256`` attribute since issue 25), read by ``summary`` and ``rules``.
"""  # noqa: E501 - the first line is the probe's category in bad_input_probe.py's table

from __future__ import annotations

import contextlib
import io
import shutil
import sys
from pathlib import Path

import h5py

REPO = Path(__file__).resolve().parents[3]
WOODS1 = str(REPO / "scenarios" / "woods1.toml")
#: snapshots of 100,000 rules every trial over 30,000 trials x 10 runs: about 27 TiB
HUGE = ["--set", "learner.population=100000", "--set", "record.snapshot_every=1"]
SMALL = ["--set", "run.runs=1", "--set", "run.trials=6", "--set", "run.exploit_trials=0", "--set",
         "learner.population=30", "--set", "record.snapshot_every=2", "--set",
         "run.max_steps_per_trial=50"]  # fmt: skip


def _flip(path: Path, offset: int) -> None:
    with open(path, "r+b") as fh:
        fh.seek(offset)
        byte = fh.read(1)[0]
        fh.seek(offset)
        fh.write(bytes([byte ^ 0x01]))


def _history(folder: Path) -> Path:
    """A small Woods1 history, packed (in this process: ``ncs_des.cli.main``)."""
    sys.path.insert(0, str(REPO))
    from ncs_des.cli.main import main

    out = folder / "small.h5"
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        status = main(["run", WOODS1, "-o", str(out), "--no-progress", *SMALL])
    if status != 0:
        raise RuntimeError(f"the probe's small run failed (status {status})")
    return out


def cases(folder) -> list:
    folder = Path(folder)
    out = [
        ("disk: validate, snapshots every trial of 100,000 rules", ["validate", WOODS1, *HUGE], folder),
        ("disk: run, snapshots every trial of 100,000 rules", ["run", WOODS1, "-o", str(folder / "huge.h5"), *HUGE],
         folder),
    ]
    good = _history(folder)
    operator = folder / "operator.h5"
    shutil.copy(good, operator)
    with h5py.File(operator, "r") as f:
        info = f["runs/0/births/operator"].id.get_chunk_info(0)
    _flip(operator, info.byte_offset + info.size // 2)
    scenario = folder / "scenario.h5"
    shutil.copy(good, scenario)
    data = scenario.read_bytes()
    _flip(scenario, data.index(b'kind = "grid"') + len('kind = "gr'))  # "grid" -> "gsid": the heap has no checksum
    # (summary reads no birth log: a damaged one is found by what reads it, rules)
    out.append(("checksum: births/operator flipped: rules", ["rules", str(operator)], folder))
    out += [(f"checksum: /scenario text flipped: {cmd}", [cmd, str(scenario)], folder) for cmd in ("summary", "rules")]
    return out
