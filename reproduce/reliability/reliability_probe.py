"""The kill, signal and concurrency cases of docs/reliability.md, tried many times.

Usage (from the repository root, after the README's install):

    .venv/bin/python reproduce/reliability/reliability_probe.py [TRIES]      # default 10 per case

Every case runs the shipped Woods1 scenario, shortened (4 runs x 6,000
trials, a checkpoint every 600), as real ``ncs-des run`` processes in a
session of their own, and compares with one uninterrupted run of it.  It
prints one row per case: tries, passed, and what failed.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np

REPO = Path(__file__).resolve().parents[2]
SCENARIO = REPO / "scenarios" / "woods1.toml"
SETS = ["--set", "run.trials=6000", "--set", "run.exploit_trials=600", "--set", "run.runs=4",
        "--set", "record.snapshot_every=2000", "--set", "record.checkpoint_every=600", "--no-progress"]  # fmt: skip


def start(cwd, *args, session=True):
    return subprocess.Popen([sys.executable, "-m", "ncs_des", *map(str, args)], cwd=cwd, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=session)  # fmt: skip


def run(cwd, *args):
    return subprocess.run([sys.executable, "-m", "ncs_des", *map(str, args)], cwd=cwd, capture_output=True, text=True)


def datasets(path):
    out = {}
    with h5py.File(path, "r") as f:
        f.visititems(lambda n,
                     o: out.__setitem__(n, o[()]) if isinstance(o, h5py.Dataset) and n.startswith("runs/") else None)
    return out


def identical(a, b) -> bool:
    da, db = datasets(a), datasets(b)
    return sorted(da) == sorted(db) and all(da[k].dtype == db[k].dtype and da[k].tobytes() == db[k].tobytes()
                                            for k in da)


def readable_prefix(partial, reference) -> int:
    from ncs_des import analysis

    n = 0
    for r in analysis.run_indices(partial):
        got, want = analysis.trials(partial, "steps", [r])[0], analysis.trials(reference, "steps", [r])[0]
        assert np.array_equal(got, want[: len(got)])
        n += len(got)
    return n


def group_alive(pgid):
    alive = []
    for e in Path("/proc").iterdir():
        if e.name.isdigit():
            try:
                stat = (e / "stat").read_text()
            except OSError:
                continue
            fields = stat[stat.rindex(")") + 2:].split()
            if fields[0] != "Z" and int(fields[2]) == pgid:
                alive.append(int(e.name))
    return alive


def case_sigkill(folder, reference, jobs, rng, group=True):
    """SIGKILL (of the group, or of the main pid only) at a random moment;
    nothing left running; readable; --resume bit for bit."""
    proc = start(folder, "run", SCENARIO, "-o", "k.h5", "--jobs", jobs, *SETS)
    time.sleep(rng.uniform(1.0, 8.0))
    (os.killpg if group else os.kill)(proc.pid, signal.SIGKILL)
    proc.communicate()
    time.sleep(0.5)
    assert group_alive(proc.pid) == [], "processes left"
    note = ""
    if not (folder / "k.h5").exists():
        note = f"{readable_prefix(folder / 'k.h5.partial', reference)} trials readable"
    done = run(folder, "run", SCENARIO, "-o", "k.h5", "--jobs", jobs, "--resume", *SETS)
    assert done.returncode == 0, done.stderr
    assert identical(folder / "k.h5", reference), "resumed history differs"
    return note


def case_signal(folder, reference, jobs, rng, sig, group):
    """SIGINT/SIGTERM (to the group, or to the main pid only): status, one line, nothing left, resume."""
    proc = start(folder, "run", SCENARIO, "-o", "k.h5", "--jobs", jobs, *SETS)
    time.sleep(rng.uniform(1.0, 6.0))
    (os.killpg if group else os.kill)(proc.pid, sig)
    sent = time.monotonic()
    _, err = proc.communicate()
    took = time.monotonic() - sent
    if proc.returncode == 0:
        return "finished before the signal"
    assert proc.returncode == 128 + sig, (proc.returncode, err)
    assert len(err.strip().splitlines()) == 1 and "resume with" in err, err
    time.sleep(0.5)
    assert group_alive(proc.pid) == [], "processes left"
    readable_prefix(folder / "k.h5.partial", reference)
    done = run(folder, "run", SCENARIO, "-o", "k.h5", "--jobs", jobs, "--resume", *SETS)
    assert done.returncode == 0, done.stderr
    assert identical(folder / "k.h5", reference), "resumed history differs"
    return f"stopped in {took:.2f} s"


def case_two_writers(folder, reference, force, rng):
    """Two runs on one output at once: the second is refused, the first intact."""
    first = start(folder, "run", SCENARIO, "-o", "k.h5", *SETS, *(["--force"] if force else []))
    time.sleep(rng.uniform(0.8, 3.0))
    second = run(folder, "run", SCENARIO, "-o", "k.h5", *SETS, *(["--force"] if force else []))
    first.communicate()
    assert first.returncode == 0
    assert second.returncode == 2 and "another ncs-des run" in second.stderr, second.stderr
    assert identical(folder / "k.h5", reference)
    return ""


def case_output_is_input(folder, reference, rng):
    scenario = folder / "s.toml"
    scenario.write_text(SCENARIO.read_text())
    before = scenario.read_bytes()
    proc = run(folder, "run", "s.toml", "-o", "s.toml", "--force", *SETS)
    assert proc.returncode == 2 and "an input of this run" in proc.stderr and scenario.read_bytes() == before
    return ""


def main(tries: int) -> None:
    rng = np.random.default_rng(2026)
    with tempfile.TemporaryDirectory() as tmp:
        ref_dir = Path(tmp) / "reference"
        ref_dir.mkdir()
        assert run(ref_dir, "run", SCENARIO, "-o", "ref.h5", *SETS).returncode == 0
        reference = ref_dir / "ref.h5"
        cases = [
            ("SIGKILL of the group at a random moment, --jobs 1; then --resume",
             lambda d: case_sigkill(d, reference, 1, rng)),
            ("SIGKILL of the group at a random moment, --jobs 2; then --resume",
             lambda d: case_sigkill(d, reference, 2, rng)),
            ("SIGKILL of the main pid only, --jobs 2; then --resume",
             lambda d: case_sigkill(d, reference, 2, rng, False)),
        ]
        for jobs in (1, 2):
            for sig in (signal.SIGINT, signal.SIGTERM):
                for group in (True, False):
                    label = (f"{signal.Signals(sig).name} to the {'group' if group else 'main pid'}, "
                             f"--jobs {jobs}; then --resume")
                    cases.append((label, lambda d, j=jobs, s=sig, g=group: case_signal(d, reference, j, rng, s, g)))
        cases += [
            ("two runs on one output at once", lambda d: case_two_writers(d, reference, False, rng)),
            ("two runs on one output at once, both --force", lambda d: case_two_writers(d, reference, True, rng)),
            ("-o onto the scenario file, --force", lambda d: case_output_is_input(d, reference, rng)),
        ]
        print("| case | tries | passed | notes |\n|---|---|---|---|", flush=True)
        for label, case in cases:
            passed, notes, failures = 0, [], []
            for k in range(tries):
                folder = Path(tmp) / f"case-{abs(hash(label))}-{k}"
                folder.mkdir()
                try:
                    note = case(folder)
                    passed += 1
                    if note:
                        notes.append(note)
                except Exception as exc:  # noqa: BLE001 - any failure is a row's note, not the probe's end
                    failures.append(f"{type(exc).__name__}: {exc}"[:100])
            shown = "; ".join(failures[:2]) if failures else ", ".join(notes[:4]) + (" ..." if len(notes) > 4 else "")
            print(f"| {label} | {tries} | {passed} | {shown} |", flush=True)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("tries", nargs="?", type=int, default=10, metavar="TRIES", help="tries per case (default 10)")
    main(ap.parse_args().tries)
