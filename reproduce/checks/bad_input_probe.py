"""Probe the command line with bad input, as issue 10's probe did, and tabulate what happens.

    python reproduce/checks/bad_input_probe.py [--out reproduce/checks/bad-input-probe.txt]

Scenario cases: every key of woods1.toml and phototaxis.toml (and the arena
keys the file leaves at their defaults) set to nan, inf, -1, 1e300, a string
or deleted, through a mutated file; plus the probe's named cases (files that
are not UTF-8, deep nesting, long numbers, maps that are devices or other
files, unreachable food, sizes that cannot fit, the small ones).  History
cases: a real small history damaged twelve ways, under ``summary``, ``plot``
and ``cells``.  Every call is a subprocess with a 60 s timeout and a 4 GiB
address-space limit, classed as: one clean line (status 2 or 1, one
``ncs-des: error:`` line, no traceback), a traceback, accepted (status 0),
or a hang / memory blow-up.  The accepted ones are listed: each must be a
value with a meaning.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import tomllib
from pathlib import Path

import h5py
import numpy as np

REPO = Path(__file__).resolve().parents[2]
VALUES = {"nan": "nan", "inf": "inf", "-1": "-1", "1e300": "1e300", "string": '"x"'}
ARENA_DEFAULTS = ["start_pose", "box_centre", "box_size", "light_sensor_angles", "ir_angles", "robot_radius"]


def limited():
    resource.setrlimit(resource.RLIMIT_AS, (4 << 30, 4 << 30))


def call(args, cwd, stdin=None, env=None) -> tuple[str, str]:
    """Run ``ncs-des ARGS`` in ``cwd`` (``env``: variables added to this process's) and class what happened."""
    try:
        proc = subprocess.run([sys.executable, "-m", "ncs_des", *args], cwd=cwd, capture_output=True, text=True,
                              timeout=60, preexec_fn=limited, errors="replace",
                              env=None if env is None else {**os.environ, **env})  # fmt: skip
    except subprocess.TimeoutExpired:
        return "hang or memory", "timed out after 60 s"
    err = proc.stderr.strip().splitlines()
    if proc.returncode < 0 or "MemoryError" in proc.stderr:
        return "hang or memory", f"status {proc.returncode}"
    if "Traceback" in proc.stderr:
        return "traceback", err[-1] if err else ""
    if proc.returncode == 0:
        return "accepted", ""
    if len(err) == 1 and err[0].startswith("ncs-des: error: "):
        return "one clean line", err[0]
    return "traceback", f"status {proc.returncode}, {len(err)} lines"


def leaves(data, path=()):
    for k, v in data.items():
        if isinstance(v, dict):
            yield from leaves(v, (*path, k))
        else:
            yield (*path, k)


def scenario_cases(work: Path):
    """(label, argv, folder) of every scenario case."""
    cases = []
    for name in ("woods1.toml", "phototaxis.toml"):
        text = (REPO / "scenarios" / name).read_text(encoding="utf-8")
        keys = [".".join(p) for p in leaves(tomllib.loads(text))]
        if name.startswith("phototaxis"):
            keys += [f"world.{k}" for k in ARENA_DEFAULTS]
        for key in keys:
            if key in ("title", "description"):
                continue
            for label, value in [*VALUES.items(), ("delete", None)]:
                folder = work / f"s{len(cases)}"
                folder.mkdir(exist_ok=True)
                if value is None:  # the file without the key's line: a required key is missed, others default
                    last = key.rsplit(".", 1)[-1]
                    kept = [ln for ln in text.splitlines() if ln.split("=")[0].strip() != last]
                    if len(kept) == len(text.splitlines()):
                        continue  # a key the file leaves at its default
                    (folder / name).write_text("\n".join(kept) + "\n", encoding="utf-8")
                    args = ["validate", name]
                else:
                    shutil.copy(REPO / "scenarios" / name, folder / name)
                    args = ["validate", name, "--set", f"{key}={value}"]
                cases.append((f"{name} {key} = {label}", args, folder))
    named = work / "named"
    named.mkdir()
    woods = (REPO / "scenarios" / "woods1.toml").read_text(encoding="utf-8")
    (named / "latin1.toml").write_bytes(woods.encode() + b"# caf\xe9\n")
    (named / "deep.toml").write_text(woods + "x = " + "[" * 3000 + "]" * 3000 + "\n", encoding="utf-8")
    (named / "digits.toml").write_text(woods.replace("trials = 30000", "trials = " + "9" * 5000), encoding="utf-8")
    (named / "big.toml").write_bytes(woods.encode() + b"#" + b"x" * (1 << 20))
    for map_name, content in {"zero": "/dev/zero", "passwd": "/etc/passwd", "up": "../../../../etc/passwd"}.items():
        (named / f"map-{map_name}.toml").write_text(woods.replace('map = "woods1"', f'map = "{content}"'),
                                                    encoding="utf-8")
    (named / "unreach.txt").write_text("TTTTT\nT.T.T\nTTTFT\nT...T\nTTTTT\n", encoding="utf-8")
    (named / "huge.txt").write_text(("F" + "." * 999 + "\n") * 1000, encoding="utf-8")
    for map_name in ("unreach", "huge"):
        text = woods.replace('map = "woods1"', f'map = "{map_name}.txt"').replace("toroidal = true", "toroidal = false")
        (named / f"map-{map_name}.toml").write_text(text, encoding="utf-8")
    shutil.copy(REPO / "scenarios" / "woods1.toml", named / "woods1.toml")
    shutil.copy(REPO / "scenarios" / "phototaxis.toml", named / "phototaxis.toml")
    for stem in ("latin1", "deep", "digits", "big", "map-zero", "map-passwd", "map-up", "map-unreach", "map-huge"):
        cases.append((f"named: {stem}", ["validate", f"{stem}.toml"], named))
    for override in ("run.trials=" + "9" * 5000, "run.trials=" + "[" * 3000 + "]" * 3000, "changes.-1.at_trial=5",
                     "learner.population=10000000", "learner.population=1000000000",
                     "learner.population=9223372036854775807", "learner.hidden_max=1000000000000",
                     "learner.hidden_max=1000000", "params.mlp.weight_init=[nan, nan]",
                     "params.mlp.weight_init=[-inf, inf]", "learner.mu_init=[0, inf]",
                     "params.self_adaptive.step=inf"):  # fmt: skip
        cases.append((f"named: --set {override[:40]}", ["validate", "woods1.toml", "--set", override], named))
    for override in ("world.width=inf", "world.box_size=[-1, -1]", "world.start_pose=[5, 5, 0]",
                     "world.start_pose=[nan, 0.5, 0]", "world.box_centre=[3, 3]",
                     "world.light_sensor_angles=[nan, 0, 0]", "world.robot_radius=5"):  # fmt: skip
        cases.append((f"named: --set {override}", ["validate", "phototaxis.toml", "--set", override], named))
    for args in (["run", "woods1.toml", "-o", ""], ["run", "woods1.toml", "-o", "/dev/null", "--force"],
                 ["run", "woods1.toml", "--jobs", "abc"]):  # fmt: skip
        cases.append((f"named: {' '.join(args)}", args, named))
    return cases


def damaged_histories(work: Path) -> dict[str, Path]:
    """A small real history, and copies damaged in twelve ways."""
    base = work / "h"
    base.mkdir()
    shutil.copy(REPO / "scenarios" / "woods1.toml", base / "w.toml")
    subprocess.run([sys.executable, "-m", "ncs_des", "run", "w.toml", "-o", "good.h5", "--no-progress",
                    "--set", "run.trials=200", "--set", "run.exploit_trials=10", "--set", "run.runs=2",
                    "--set", "learner.population=100", "--set", "record.snapshot_every=100"],
                   cwd=base, check=True, capture_output=True)  # fmt: skip
    good = base / "good.h5"
    out = {}

    def damaged(name, edit=None, raw=None):
        path = base / f"{name}.h5"
        shutil.copy(good, path)
        if edit is not None:
            with h5py.File(path, "r+") as f:
                edit(f)
        if raw is not None:
            data = bytearray(path.read_bytes())
            raw(data)
            path.write_bytes(bytes(data))
        out[name] = path

    def replace(f, name, value):
        del f[name]
        f[name] = value

    damaged("truncated", raw=lambda d: d.__delitem__(slice(len(d) // 2, None)))
    damaged("superblock-bit", raw=lambda d: d.__setitem__(9, d[9] ^ 0x10))
    damaged("format-version-abc", edit=lambda f: f.attrs.__setitem__("format_version", "abc"))
    damaged("runs-0-dataset", edit=lambda f: replace(f, "runs/0", np.zeros(3)))
    damaged("trials-dataset", edit=lambda f: replace(f, "runs/0/trials", np.zeros(3)))
    damaged("string-trials", edit=lambda f: replace(f, "runs/0/trials/steps", np.array([b"a"] * 200)))
    damaged("bad-json-resolved", edit=lambda f: replace(f, "scenario_resolved", "{not json"))
    damaged("bad-json-plugins", edit=lambda f: f.attrs.__setitem__("plugins", "{not json"))
    damaged("no-resolved", edit=lambda f: f.__delitem__("scenario_resolved"))
    damaged("no-runs", edit=lambda f: f.__delitem__("runs"))

    def chunk_bit(d):
        with h5py.File(good, "r") as f:
            ds = f["runs/0/trials/steps"]
            info = ds.id.get_chunk_info(0)
            at = info.byte_offset + info.size // 2
        d[at] ^= 0x01

    damaged("data-chunk-bit", raw=chunk_bit)
    (base / "empty.h5").write_bytes(b"")
    out["empty"] = base / "empty.h5"
    return out


def probe_modules():
    """The probe's further case families: every module of ``reproduce/checks/probes/``
    has a docstring whose first line names its category and ``cases(folder)``,
    a list of (label, argv, cwd) like :func:`scenario_cases`, or (label, argv,
    cwd, env) with variables to add (e.g. PYTHONPATH for a third-party plugin);
    ``folder`` is its own empty scratch folder."""
    import importlib.util

    found = []
    for path in sorted((REPO / "reproduce" / "checks" / "probes").glob("[!_]*.py")):
        spec = importlib.util.spec_from_file_location(f"probes.{path.stem}", path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        found.append(module)
    return found


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, help="also write the report here")
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="ncs-probe-"))
    rows: list[tuple[str, str, str, str]] = []  # category, label, class, line
    try:
        cases = [("scenarios and --set", *c) for c in scenario_cases(work)]
        for name, path in damaged_histories(work).items():
            for command in (["summary"], ["plot", "-o", str(work / "png")], ["cells"]):
                cases.append(("damaged histories", f"{name} x {command[0]}", [command[0], str(path), *command[1:]],
                              work))
        for module in probe_modules():
            category = (module.__doc__ or module.__name__).strip().splitlines()[0].rstrip(".")
            folder = work / module.__name__.rsplit(".", 1)[-1]
            folder.mkdir()
            cases += [(category, *c) for c in module.cases(folder)]
        with concurrent.futures.ThreadPoolExecutor(args.jobs) as pool:
            results = pool.map(lambda c: call(c[2], c[3], env=c[4] if len(c) > 4 else None), cases)
            for (category, label, *_), (kind, line) in zip(cases, results, strict=True):
                rows.append((category, label, kind, line))
    finally:
        shutil.rmtree(work, ignore_errors=True)
    kinds = ["one clean line", "traceback", "accepted", "hang or memory"]
    report = ["| input | tried | " + " | ".join(kinds) + " |", "|---|---" + "|---" * len(kinds) + "|"]
    for category in dict.fromkeys(r[0] for r in rows):
        mine = [r for r in rows if r[0] == category]
        report.append(f"| {category} | {len(mine)} | "
                      + " | ".join(str(sum(r[2] == k for r in mine)) for k in kinds) + " |")
    for kind in kinds[1:]:
        listed = [r for r in rows if r[2] == kind]
        if listed:
            report += ["", f"{kind} ({len(listed)}):"] + [f"  {r[1]}  {r[3]}" for r in listed]
    report += ["", "every one-line error, one per case:"] + [f"  {r[1]}  ->  {r[3]}" for r in rows if r[2] == kinds[0]]
    text = "\n".join(report) + "\n"
    print(text, end="")
    if args.out:
        args.out.write_text(f"# python reproduce/checks/bad_input_probe.py, {os.uname().nodename}\n" + text,
                            encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
