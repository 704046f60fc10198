"""Histories: names a history holds, and structure (issue 25, sections 2 and 8).

A small Woods1 history (2 runs of 20 trials, segments of 5) is written as a
partial folder and packed; a FrozenLake one likewise.  Each is then crafted:
a map path (absolute, ``../``) or a gymnasium ``module:id`` written into
``/scenario_resolved`` (the module writes ``<module>.imported`` into the
scratch folder if it is imported: none may be there after the probe); rows deleted, short, negative,
NaN or float ``steps``, a run beyond those planned, a run copied over
another, ``steps`` stored in another file (an external link,
external storage, a virtual dataset); in the partial folder a missing, overlapping or foreign segment,
an ``end.json`` on an unfinished run, a run folder that is a file, a FIFO, a
segment linked out of the folder or to ``/dev/zero``.  Each is read by the
commands that read histories; each must be one clean line (status 2).
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import h5py
import numpy as np

REPO = Path(__file__).resolve().parents[3]
SMALL = ["run.trials=20", "run.runs=2", "run.exploit_trials=5", "learner.population=60",
         "record.flush_every=5", "record.snapshot_every=10", "record.births=true"]  # fmt: skip
LAKE = ["run.trials=12", "run.runs=1", "run.exploit_trials=2", "learner.population=40"]
READERS = ("summary", "plot", "trials", "cells", "rules")


def _write(folder: Path, scenario: str, overrides, name: str) -> tuple[Path, Path]:
    """A finished partial folder of ``scenario`` and its packed file."""
    from ncs_des.config.loading import load
    from ncs_des.history.assemble import pack
    from ncs_des.history.writer import write_root
    from ncs_des.runs.keeper import record_run
    from ncs_des.worlds.registry import make_world

    loaded = load(REPO / "scenarios" / scenario, overrides)
    partial = folder / f"{name}.h5.partial"
    partial.mkdir()
    write_root(partial, loaded, loaded.config.run.runs, world=make_world(loaded.config.world, loaded.base_dir))
    for index in range(loaded.config.run.runs):
        record_run(loaded, index, partial)
    keep = folder / f"{name}-source.h5.partial"
    shutil.copytree(partial, keep)
    return keep, pack(partial, folder / f"{name}-source.h5")


def _resolved(path: Path, edit) -> None:
    with h5py.File(path, "r+") as f:
        resolved = json.loads(f["scenario_resolved"].asstr()[()])
        edit(resolved["world"])
        del f["scenario_resolved"]
        f.create_dataset("scenario_resolved", data=json.dumps(resolved), dtype=h5py.string_dtype("utf-8"))


def _h5(edit):
    def damage(path):
        with h5py.File(path, "r+") as f:
            edit(f)

    return damage


def _put(f, name, values):
    del f[name]
    f[name] = values


def _steps(f):
    return f["runs/0/trials/steps"][()]


def _swap(f):
    del f["runs/0"]
    f.copy(f["runs/1"], "runs/0")


def _outside(kind):
    """``runs/0/trials/steps`` stored in another file: an external link, external storage, a virtual dataset."""

    def damage(f):
        steps, trap = _steps(f), f"{f.filename}-outside.bin"
        del f["runs/0/trials/steps"]
        if kind == "storage":
            Path(trap).write_bytes(steps.tobytes())
            f.create_dataset("runs/0/trials/steps", shape=steps.shape, dtype=steps.dtype,
                             external=[(trap, 0, steps.nbytes)])
            return
        with h5py.File(trap, "w") as t:
            t["steps"] = steps
        if kind == "link":
            f["runs/0/trials/steps"] = h5py.ExternalLink(trap, "/steps")
        else:
            layout = h5py.VirtualLayout(shape=steps.shape, dtype=steps.dtype)
            layout[:] = h5py.VirtualSource(trap, "steps", shape=steps.shape)
            f["runs/0/trials"].create_virtual_dataset("steps", layout)

    return _h5(damage)


PACKED = {
    "deleted runs/0/trials": _h5(lambda f: f.__delitem__("runs/0/trials")),
    "deleted runs/0/trials/steps": _h5(lambda f: f.__delitem__("runs/0/trials/steps")),
    "short steps": _h5(lambda f: _put(f, "runs/0/trials/steps", _steps(f)[:-1])),
    "negative steps": _h5(lambda f: _put(f, "runs/0/trials/steps", -_steps(f))),
    "NaN steps": _h5(lambda f: _put(f, "runs/0/trials/steps", np.where(np.arange(20) == 3, np.nan, _steps(f)))),
    "float steps": _h5(lambda f: _put(f, "runs/0/trials/steps", _steps(f) + 0.5)),
    "an extra runs/7": _h5(lambda f: f.copy(f["runs/1"], "runs/7")),
    "runs/1 copied over runs/0": _h5(_swap),
    "steps an external link to another file": _outside("link"),
    "steps in external storage": _outside("storage"),
    "steps a virtual dataset of another file": _outside("virtual"),
}


def _seg(partial: Path, run: int, first: int) -> Path:
    return partial / "runs" / str(run) / f"seg-{first:09d}.npz"


def _overlap(partial):
    with np.load(_seg(partial, 0, 5)) as data:
        arrays = dict(data)
    arrays["_segment"] = np.array([3, 8, arrays["_segment"][2]], dtype=np.int64)
    np.savez(_seg(partial, 0, 3), **arrays)


def _replace_by(make):
    def damage(partial):
        _seg(partial, 0, 5).unlink()
        make(partial, _seg(partial, 0, 5))

    return damage


def _linked_out(partial, seg):
    outside = partial.parent / f"{partial.name}-outside.npz"
    shutil.copy(_seg(partial, 0, 0), outside)
    os.symlink(outside, seg)


PARTIAL = {
    "missing middle segment": lambda p: _seg(p, 0, 5).unlink(),
    "overlapping segments": _overlap,
    "segment copied from another run": lambda p: shutil.copy(_seg(p, 1, 5), _seg(p, 0, 5)),
    "end.json on an unfinished run": lambda p: _seg(p, 0, 15).unlink(),
    "an extra runs/7": lambda p: shutil.copytree(p / "runs" / "1", p / "runs" / "7"),
    "runs/0 a file": lambda p: (shutil.rmtree(p / "runs" / "0"), (p / "runs" / "0").write_text("x")),
    "a FIFO segment": _replace_by(lambda p, seg: os.mkfifo(seg)),
    "a segment linked out of the folder": _replace_by(_linked_out),
    "a segment linked to /dev/zero": _replace_by(lambda p, seg: os.symlink("/dev/zero", seg)),
}


def cases(folder: Path):
    folder = Path(folder)
    out = []
    partial, packed = _write(folder, "woods1.toml", SMALL, "woods")
    trap = folder / "elsewhere" / "trap"
    trap.parent.mkdir()
    trap.with_suffix(".txt").write_text((REPO / "ncs_des" / "worlds" / "grid" / "maps" / "woods1.txt").read_text())
    for label, name in (("absolute", str(trap)), ("../", "../" * 40 + str(trap).lstrip("/"))):
        path = Path(shutil.copy(packed, folder / f"map-{len(out)}.h5"))
        _resolved(path, lambda w, name=name: w.update(map=name, map_text=None))
        out += [(f"map path {label} in the history x {cmd}", [cmd, str(path)], folder) for cmd in ("cells", "rules")]
    _, lake = _write(folder, "frozenlake.toml", LAKE, "lake")
    for embedded in (True, False):
        module = f"probe_trap_{int(embedded)}"
        (folder / f"{module}.py").write_text(f"open({str(folder / (module + '.imported'))!r}, 'w').close()\n")
        path = Path(shutil.copy(lake, folder / f"gym-{int(embedded)}.h5"))

        def crafted(w, module=module, embedded=embedded):
            w["id"] = f"{module}:FrozenLake-v1"
            if not embedded:
                w.pop("spaces", None)

        _resolved(path, crafted)
        label = f"gymnasium id {module}:FrozenLake-v1, spaces {'embedded' if embedded else 'absent'}"
        out += [(f"{label} x {cmd}", [cmd, str(path)], folder, {"PYTHONPATH": str(folder)})
                for cmd in ("cells", "rules")]
    for label, damage in PACKED.items():
        path = Path(shutil.copy(packed, folder / f"packed-{len(out)}.h5"))
        damage(path)
        out.append((f"file: {label} x summary", ["summary", str(path)], folder))
    for label, damage in PARTIAL.items():
        path = Path(shutil.copytree(partial, folder / f"partial-{len(out)}.h5.partial", symlinks=True))
        damage(path)
        readers = READERS if ("FIFO" in label or "linked" in label or "a file" in label) else ("summary",)
        for cmd in readers:
            argv = [cmd, str(path), *(["-o", str(folder / "png")] if cmd == "plot" else [])]
            out.append((f"partial: {label} x {cmd}", argv, folder))
    return out
