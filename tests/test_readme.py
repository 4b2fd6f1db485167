"""Every ```python block of the README runs as written (a README that lies is a bug), and its first
screen is the two commands and where the documentation site is."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parent.parent / "README.md"
BLOCKS = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)


def test_readme_has_examples():
    assert len(BLOCKS) >= 4


@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_readme_block_runs(index, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    exec(compile(BLOCKS[index], f"README.md[python block {index}]", "exec"), {"__name__": "__readme__"})


def test_readme_first_screen_is_the_two_commands_and_the_site():
    """What a visitor sees before scrolling (up to the first rule): the two commands in one block,
    nothing else to run, and how to build and open the documentation site."""
    first_screen = README.read_text().split("\n---\n")[0]
    assert len(first_screen.splitlines()) <= 25
    commands = re.findall(r"```bash\n(.*?)```", first_screen, flags=re.S)
    assert len(commands) == 1
    assert [line.split("#")[0].strip() for line in commands[0].strip().splitlines()] == ["make demo", "make test"]
    assert "make docs" in first_screen and "build/site/index.html" in first_screen
