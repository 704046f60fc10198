"""The README's two commands: what CI runs is the README's test command, and it runs every checker.

The checkers themselves (ruff, lint-imports, mypy) are run by that command before pytest; the tests
here only pin the command to the README, so that the two cannot drift apart.
"""

import re
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def readme_block(after: str) -> str:
    """The first ```bash block of README.md after the line holding ``after``."""
    text = (ROOT / "README.md").read_text()
    rest = text[text.index(after):]
    return re.search(r"```bash\n(.*?)\n```", rest, re.S).group(1).strip()


def test_ci_runs_the_readme_test_command_verbatim():
    command = readme_block("Run the tests")
    lines = (ROOT / ".ci" / "run").read_text().splitlines()
    ci = [line for line in lines if line and not line.startswith(("#", "set ", "cd "))]
    assert ci == [command]


def test_the_test_command_lints_checks_layers_and_types_before_the_suite():
    steps = [step.strip() for step in readme_block("Run the tests").split("&&")]
    checkers = [".venv/bin/ruff check .", ".venv/bin/lint-imports", ".venv/bin/mypy"]
    assert steps[-4:] == [*checkers, ".venv/bin/python -m pytest -q"]


def test_the_checkers_are_pinned_in_the_test_extra():
    extra = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]["test"]
    pinned = {req.split("==")[0] for req in extra if "==" in req}
    assert {"ruff", "import-linter", "mypy"} <= pinned


def test_the_fast_tier_is_named_beside_the_full_suite():
    assert readme_block("the fast tier") == '.venv/bin/python -m pytest -q -m "not slow"'
