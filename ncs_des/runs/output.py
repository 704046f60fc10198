"""Which output a run may write: refused, in one line, before anything is written.

:func:`check_output` refuses an input of the run, a folder, an existing history
without ``--force``, a partial history without ``--resume`` or ``--force``, a
folder named like the partial history that ncs-des did not write
(:mod:`.partial`), a missing or unwritable folder.
"""

from __future__ import annotations

import os
from pathlib import Path

from ..config.loading import Loaded
from ..errors import OutputError
from ..history.assemble import is_partial
from ..history.schema import ROOT_FILE, partial_path
from .inputs import input_files
from .lock import lock_path, refuse_if_held
from .partial import check_ours
from .resume import resume_state


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def check_output(out: Path, force: bool = False, resume: bool = False, loaded: Loaded | None = None,
                 start_if_none: bool = True) -> None:
    """Refuse, before anything is written, an output the run may not write:
    an input of the run, a folder, an existing history (without ``--force``),
    a partial history (without ``--resume`` or ``--force``), a folder named
    like the partial history that ncs-des did not write (:mod:`.partial`), a
    missing or unwritable folder; and ``--resume`` with nothing to resume
    unless ``start_if_none`` (a sweep's points start when they are new)."""
    out = Path(out)
    partial = partial_path(out)
    refuse_if_held(out)
    inputs = input_files(loaded) if loaded is not None else []
    if loaded is not None:
        for source in inputs:
            for target in (out, partial, lock_path(out)):
                if _same_file(target, Path(source)) or Path(os.path.abspath(target)) == Path(os.path.abspath(source)):
                    raise OutputError(f"{out}: {target.name} would overwrite {source}, an input of "
                                      "this run; choose another -o")
    if out.is_dir():
        raise OutputError(f"{out}: is a folder, not a history file; name a file with -o")
    if out.exists() and not out.is_file():
        raise OutputError(f"{out}: is not a regular file (a device, a pipe or a socket); name a history file with -o")
    if force and resume:
        raise OutputError(f"{out}: --force discards what --resume would continue; give one of them")
    if out.exists() and not force and not resume:
        raise OutputError(f"{out}: exists; pass --force to replace it (it is kept until the new run finishes)")
    if os.path.lexists(partial):
        check_ours(partial, inputs, "continue" if resume else "discard" if force else "touch")
    if resume:
        resume_state(out, loaded, start_if_none)
    elif os.path.lexists(partial) and not force:
        if not is_partial(partial):
            raise OutputError(f"{partial}: is not a whole partial history (it has no {ROOT_FILE}); "
                              "pass --force to discard it")
        raise OutputError(
            f"{partial}: a partial history from an unfinished run is there; "
            f"pass --resume to continue it or --force to discard it"
        )
    if out.parent.exists() and not out.parent.is_dir():
        raise OutputError(f"{out}: {str(out.parent)!r} is a file, not a folder")
    if not out.parent.is_dir():
        raise OutputError(f"{out}: folder {str(out.parent)!r} does not exist")
    if not os.access(out.parent, os.W_OK):
        raise OutputError(f"{out}: folder {str(out.parent)!r} is not writable")
