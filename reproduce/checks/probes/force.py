"""--force and --resume on folders ncs-des did not write (issue 25, section 7), and --resume with nothing to resume.

Each case names ``k.h5`` as the output of a small maze scenario, with
``k.h5.partial`` made as the label says; every one should be one clean line
(status 2) with nothing deleted.
"""

from __future__ import annotations

from pathlib import Path

SCENARIO = """\
[world]
kind = "grid"
map = "maze.txt"
[learner]
population = 40
[run]
trials = 20
exploit_trials = 0
runs = 1
"""


def _case(folder: Path, name: str) -> Path:
    case = folder / name
    case.mkdir()
    (case / "maze.txt").write_text("T.T.F\n.....\n", encoding="utf-8")
    (case / "m.toml").write_text(SCENARIO, encoding="utf-8")
    return case


def cases(folder) -> list:
    folder = Path(folder)
    found = []
    run = ["run", "m.toml", "-o", "k.h5", "--no-progress"]
    for flag in ("--force", "--resume"):
        case = _case(folder, f"foreign{flag}")
        (case / "k.h5.partial").mkdir()
        (case / "k.h5.partial" / "notes.txt").write_text("mine\n", encoding="utf-8")
        found.append((f"{flag}: an ordinary folder named k.h5.partial holding notes.txt", [*run, flag], case))

        case = _case(folder, f"input{flag}")
        inner = case / "k.h5.partial"
        inner.mkdir()
        (inner / "maze.txt").write_text("T.T.F\n.....\n", encoding="utf-8")
        (inner / "m.toml").write_text(SCENARIO, encoding="utf-8")
        (inner / "ncs-des-partial.json").write_text("{}", encoding="utf-8")
        found.append((f"{flag}: k.h5.partial holds the run's own scenario (and the marker)",
                      ["run", "m.toml", "-o", "../k.h5", "--no-progress", flag], inner))  # fmt: skip

        case = _case(folder, f"symlink{flag}")
        (case / "elsewhere").mkdir()
        (case / "elsewhere" / "keep.txt").write_text("x", encoding="utf-8")
        (case / "k.h5.partial").symlink_to(case / "elsewhere", target_is_directory=True)
        found.append((f"{flag}: k.h5.partial a symbolic link to a folder", [*run, flag], case))

        case = _case(folder, f"file{flag}")
        (case / "k.h5.partial").write_text("not a folder", encoding="utf-8")
        found.append((f"{flag}: k.h5.partial a regular file", [*run, flag], case))
    case = _case(folder, "nothing")
    found.append(("--resume with nothing to resume", [*run, "--resume"], case))
    return found
