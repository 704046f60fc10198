"""Preparing the partial folder a run writes into, under the output's lock.

:func:`prepare` makes it afresh (its root file and marker written under a
temporary name, then renamed: it appears whole or not at all), or checks the
one ``--resume`` continues; :func:`remove` deletes one in a single step.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np

from ..config.loading import Loaded
from ..errors import OutputError
from ..history.atomic import TMP_SUFFIX, fsync_path
from ..history.schema import partial_path
from ..history.segments import world_attrs, write_root
from ..plugins.registry import select as select_plugins
from ..worlds.registry import make_world
from .initial import init_from_attrs
from .inputs import digests, input_files
from .partial import check_ours, mark
from .resume import check_resumable, resume_state
from .signals import pause_at


def prepare(out: Path, loaded: Loaded, force: bool, resume: bool, say=None, root: dict | None = None) -> Path | None:
    """Under the output's lock: the partial folder to write (made afresh, or
    checked for resuming); None when ``resume`` finds the history complete
    already (``say(text)`` is told which: complete, or complete beside the
    partial folder a stop left while finishing, which is then removed).
    ``root``: the fresh world's attributes for the root file, taken when the
    scenario was checked (:attr:`.validation.Checked.root`); None: a world is
    built for them."""
    out = Path(out)
    partial = partial_path(out)
    for left in out.parent.glob(f".{out.name}.*{TMP_SUFFIX}"):  # a killed packing's or start's (we hold the lock)
        if left.is_dir():
            shutil.rmtree(left)
        else:
            left.unlink()
    if os.path.lexists(partial):  # again, under the lock: the folder may have changed since check_output
        check_ours(partial, input_files(loaded), "continue" if resume else "discard")
    state = resume_state(out, loaded) if resume else None
    if state == "continue":
        check_resumable(partial, loaded)
        return partial
    if state == "finished":
        remove(partial)
        if say is not None:
            say(f"{out}: complete already (a stop came while it was put in place); removed {partial.name}")
        return None
    if state == "complete":
        if say is not None:
            say(f"{out}: complete already; nothing to resume")
        return None
    if os.path.lexists(partial):  # --force, on a folder check_output accepted as ncs-des's
        remove(partial)
    # made under another name and renamed: the folder appears with its root file and marker, or not at all
    fresh = partial.with_name(f".{partial.name}.{os.getpid()}{TMP_SUFFIX}")
    if root is None:
        root = world_attrs(make_world(loaded.config.world, loaded.base_dir, np.random.default_rng(0)))
    try:
        fresh.mkdir()
        mark(fresh)
        write_root(fresh, loaded, loaded.config.run.runs, None, select_plugins(loaded.config), digests(loaded),
                   attrs={**root, **init_from_attrs(loaded)})
        pause_at("prepare")
        os.rename(fresh, partial)
        fsync_path(partial.parent)
    except OSError as exc:
        raise OutputError(f"{partial}: cannot write: {exc.strerror or exc}") from None
    finally:
        if fresh.exists():
            shutil.rmtree(fresh)
    return partial


def remove(partial: Path) -> None:
    """Delete a partial folder: renamed away first (one step), so a stop or a
    kill while it is deleted leaves a temporary name the next run removes,
    not a half-deleted partial history."""
    gone = partial.with_name(f".{partial.name}.{os.getpid()}{TMP_SUFFIX}")
    if os.path.lexists(gone):
        shutil.rmtree(gone)
    os.rename(partial, gone)
    fsync_path(partial.parent)
    shutil.rmtree(gone)
