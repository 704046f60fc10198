"""checkpoints: --resume of a partial history whose run 0 checkpoint was tampered with (issue 25, section 1)

Each case copies one small stopped run (woods1, 5 trials, checkpointed after
trial 3), edits ``runs/0/checkpoint.npz`` and resumes it.  Every case but the
untouched one must be one clean line (status 2); the pickle payloads would
create ``RAN`` in the case's folder if they were ever unpickled.
"""

from __future__ import annotations

import json
import pickle
import shutil
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[3]
SET = ["run.trials=5", "run.runs=1", "run.exploit_trials=0"]


class _Payload:
    def __init__(self, marker: str):
        self.marker = marker

    def __reduce__(self):
        return (open, (self.marker, "w"))


def _stopped(folder: Path) -> None:
    from ncs_des.config.loading import load
    from ncs_des.history.writer import write_root
    from ncs_des.plugins.registry import select
    from ncs_des.runs.keeper import record_run
    from ncs_des.worlds.registry import make_world

    folder.mkdir()
    shutil.copy(REPO / "scenarios" / "woods1.toml", folder / "w.toml")
    loaded = load(folder / "w.toml", SET)
    partial = folder / "out.h5.partial"
    partial.mkdir()
    write_root(partial, loaded, 1, make_world(loaded.config.world, loaded.base_dir, np.random.default_rng(0)),
               select(loaded.config))
    calls = []
    record_run(loaded, 0, partial, stop_requested=lambda: calls.append(1) or len(calls) >= 3)


def _json(key, **change):
    def edit(a):
        value = json.loads(str(a[key]))
        value.update(change)
        return {**a, key: np.array(json.dumps(value))}

    return edit


def _edits(marker: str) -> dict:
    payload = np.empty(1, dtype=object)
    payload[0] = _Payload(marker)
    pickled = np.frombuffer(pickle.dumps(_Payload(marker)), dtype=np.uint8)
    return {
        "untouched (resumes)": lambda a: a,
        "an object array holding a pickle payload": lambda a: {**a, "learner/pop/fitness": payload},
        "an old checkpoint: world.pickle and plugins.pickle payloads": lambda a: {
            **{k: v for k, v in a.items() if k not in ("world.json", "plugins.json")}, "world.pickle": pickled,
            "plugins.pickle": pickled},
        "run.json not JSON": lambda a: {**a, "run.json": np.array("{oops")},
        "run.json missing": lambda a: {k: v for k, v in a.items() if k != "run.json"},
        "run.json format 1": _json("run.json", format=1),
        "run.json done = -1": _json("run.json", done=-1),
        "learner.json covers = 1.5": _json("learner.json", covers=1.5),
        "learner/pop/fitness float32": lambda a: {**a,
                                                  "learner/pop/fitness": a["learner/pop/fitness"].astype(np.float32)},
        "learner/pop/fitness one row short": lambda a: {**a, "learner/pop/fitness": a["learner/pop/fitness"][:-1]},
        "the world's grid one row short": lambda a: {**a, "world/0": a["world/0"][:-1]},
        "the world's cell off the map": _json("world.json", pos=[99, 99]),
        "a state of a plugin the run lacks": lambda a: {**a, "plugins.json": np.array('{"ghost": 1}')},
        "truncated to half": None,
        "not a zip file": None,
    }


def cases(folder: Path) -> list:
    base = folder / "base"
    _stopped(base)
    out = []
    for n, (label, edit) in enumerate(_edits("RAN").items()):
        case = folder / f"c{n}"
        shutil.copytree(base, case)
        ckpt = case / "out.h5.partial/runs/0/checkpoint.npz"
        if label == "truncated to half":
            ckpt.write_bytes(ckpt.read_bytes()[: ckpt.stat().st_size // 2])
        elif label == "not a zip file":
            ckpt.write_bytes(b"not a zip file")
        elif label != "untouched (resumes)":
            with np.load(ckpt, allow_pickle=False) as data:
                arrays = {k: data[k] for k in data.files}
            with open(ckpt, "wb") as fh:
                np.savez(fh, **edit(arrays))
        argv = ["run", "w.toml", "-o", "out.h5", "--resume", "--no-progress"] + [a for s in SET for a in ("--set", s)]
        out.append((f"checkpoint: {label}", argv, case))
    return out
