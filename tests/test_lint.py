"""The linter's rules (pyproject.toml [tool.ruff]) hold for every Python file of the project."""
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def test_ruff_finds_nothing():
    ruff = Path(sys.executable).with_name("ruff")
    done = subprocess.run([str(ruff), "check", "--no-cache", "--output-format", "concise", str(REPO)],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr


def test_imports_are_sorted_and_none_is_excused_from_the_top():
    """Import sorting is one of the rules, and no module excuses an import from the top (E402: the matplotlib
    backend is set once, in hetmill.common.plotting, not between imports)."""
    import tomllib

    rules = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["ruff"]["lint"]["select"]
    assert "I" in rules
    tracked = subprocess.run(["git", "ls-files", "*.py"], cwd=REPO, capture_output=True, text=True, check=True)
    marker = "noqa: " + "E402"  # spelled in two parts, so this file does not match itself
    excused = [name for name in tracked.stdout.split() if marker in (REPO / name).read_text()]
    assert not excused, excused
