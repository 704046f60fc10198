"""The files a run reads, and their contents' digests.

:func:`input_files` names them (the scenario, the world's own: a maze's
map, and a rule-base file the run starts from); :func:`digests` hashes them, for the root of a partial history, so that
``--resume`` refuses one whose input has changed (:mod:`.resume`).
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from ..config.loading import Loaded
from ..worlds.registry import world_class
from .initial import init_from_path


def input_files(loaded: Loaded) -> list[Path]:
    """The files a run reads: the scenario, the world's own (a maze's map) and
    the rule-base it starts from (``learner.init_from``)."""
    cfg = loaded.config.world
    rules = init_from_path(loaded)
    return [loaded.path, *world_class(cfg.kind).input_files(cfg, loaded.base_dir), *([rules] if rules else [])]


def digests(loaded: Loaded) -> dict:
    """``{path: sha256}`` of the files the run reads (:func:`input_files`) that are files."""
    return {str(p): hashlib.sha256(Path(p).read_bytes()).hexdigest() for p in input_files(loaded) if Path(p).is_file()}
