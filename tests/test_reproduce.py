"""The evidence folder reproduce/: every script compiles and answers ``--help``
without starting work, every shell script parses, reproduce/MANIFEST.md names
every file there and only files that exist, and the user documentation
(README.md, docs/*.md) carries no tracker numbers."""

import py_compile
import re
import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
EVIDENCE = REPO / "reproduce"
MANIFEST = EVIDENCE / "MANIFEST.md"


def files(pattern: str) -> list[Path]:
    return sorted(p for p in EVIDENCE.rglob(pattern) if "__pycache__" not in p.parts)


def scripts() -> list[Path]:
    """The Python files run as scripts: all but the modules of a package (the probe's case families)."""
    return [p for p in files("*.py") if not (p.parent / "__init__.py").exists()]


def named_in_manifest() -> set[str]:
    """Every repository path the manifest names in backquotes (reproduce/... and docs/...)."""
    return set(re.findall(r"`((?:reproduce|docs)/[^`\s]+)`", MANIFEST.read_text(encoding="utf-8")))


def test_the_evidence_folder_holds_scripts_and_shell_scripts():
    assert len(scripts()) >= 15 and len(files("*.sh")) >= 12
    assert not (REPO / "benchmarks").exists(), "benchmarks/ moved to reproduce/"
    assert not list((REPO / "docs").glob("*.py")) and not list((REPO / "docs").glob("*.sh"))
    assert not list((REPO / "docs").glob("*.txt")), "numbers files belong in reproduce/"


@pytest.mark.parametrize("path", files("*.py"), ids=lambda p: str(p.relative_to(EVIDENCE)))
def test_every_python_file_compiles(path, tmp_path):
    py_compile.compile(str(path), cfile=str(tmp_path / "out.pyc"), doraise=True)


def help_of(path: Path, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(path), "--help"], cwd=cwd, capture_output=True, text=True, timeout=120)


@pytest.mark.slow  # ~20 s: each script imports numpy, h5py and ncs_des before it parses its arguments
def test_every_script_answers_help_without_starting_work(tmp_path):
    # run from an empty folder: a script that started work would write there or fail on missing input
    with ThreadPoolExecutor(2) as pool:
        answers = dict(zip(scripts(), pool.map(lambda p: help_of(p, tmp_path), scripts()), strict=True))
    for path, proc in answers.items():
        name = path.relative_to(REPO)
        assert proc.returncode == 0, f"{name}: status {proc.returncode}: {proc.stderr[-500:]}"
        assert proc.stdout.startswith("usage: "), f"{name}: {proc.stdout[:200]!r}"
        assert proc.stderr == "", f"{name}: {proc.stderr[-300:]}"
    assert list(tmp_path.iterdir()) == [], "a script wrote files on --help"


@pytest.mark.skipif(shutil.which("bash") is None, reason="no bash")
@pytest.mark.parametrize("path", files("*.sh"), ids=lambda p: str(p.relative_to(EVIDENCE)))
def test_every_shell_script_parses(path):
    proc = subprocess.run(["bash", "-n", str(path)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


def test_every_file_the_manifest_names_exists():
    named = named_in_manifest()
    assert len(named) > 100
    missing = sorted(n for n in named if not (REPO / n).is_file())
    assert missing == []


def test_every_file_in_reproduce_is_in_the_manifest():
    named = named_in_manifest()
    present = {p.relative_to(REPO).as_posix() for p in files("*") if p.is_file() and p != MANIFEST}
    assert sorted(present - named) == []


def test_every_figure_is_in_the_manifest():
    named = named_in_manifest()
    figures = {p.relative_to(REPO).as_posix() for p in (REPO / "docs" / "figures").glob("*.png")}
    assert sorted(figures - named) == []


def test_every_numbers_file_names_its_command():
    """Every output file opens with comment lines, one of them naming the command that wrote it."""
    commands = ("ncs-des ", ".py", ".sh", "pytest")
    for path in files("*.txt"):
        head = path.read_text(encoding="utf-8").splitlines()[:5]
        assert head[0].startswith("#"), f"{path.relative_to(REPO)}: {head[0]!r}"
        comments = [line for line in head if line.startswith("#")]
        assert any(c in line for line in comments for c in commands), f"{path.relative_to(REPO)}: {comments}"


TRACKER = re.compile(r"\bissues? \d+|(?<![\w&])#\d+\b|\bstops? \d+\b", re.IGNORECASE)


@pytest.mark.parametrize(
    "page", ["README.md", *sorted(p.relative_to(REPO).as_posix() for p in (REPO / "docs").glob("*.md"))]
)
def test_user_documentation_cites_no_tracker_numbers(page):
    text = (REPO / page).read_text(encoding="utf-8")
    found = [(text.count("\n", 0, m.start()) + 1, m.group()) for m in TRACKER.finditer(text)]
    assert found == [], f"{page}: tracker numbers mean nothing to a user (line, text): {found}"


def test_relative_links_of_the_docs_and_the_evidence_resolve():
    """Every relative link of README.md, docs/*.md and reproduce/**/*.md names a file or folder that exists."""
    for page in [REPO / "README.md", *(REPO / "docs").glob("*.md"), *EVIDENCE.rglob("*.md")]:
        for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", page.read_text(encoding="utf-8")):
            if "://" not in target and not target.startswith("mailto:"):
                assert (page.parent / target).exists(), f"{page.relative_to(REPO)}: {target}"
