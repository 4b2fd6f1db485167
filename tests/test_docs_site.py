"""The documentation site builds in strict mode, has a page for everything it promises, and its code runs.

One strict Sphinx build (``-W -n``: any warning fails it: a broken reference, a public name without
a docstring, a stale level picture, a link to a page that does not exist) into a temporary folder,
with the committed pictures and without the simulated-student run (``make docs`` does both). The
build records every code block of the site; the tests run each Python block, parse each command
of the shell blocks with its own script's argument parser, and parse each TOML / JSON block.
Skipped only when the ``docs`` extra (Sphinx, MyST, furo) is not installed.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shlex
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

pytest.importorskip("sphinx", reason="the docs extra is not installed (pip install -e '.[docs]')")
pytest.importorskip("myst_parser", reason="the docs extra is not installed (pip install -e '.[docs]')")
pytest.importorskip("furo", reason="the docs extra is not installed (pip install -e '.[docs]')")

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"

NOT_RUN = {
    # page, a line of the block → why the test does not execute it (the block is still required to exist)
    (
        "docs/integrations",
        "model.learn(total_timesteps=200_000)",
    ): "trains SB3 for minutes; the README's short SB3 block runs",
    (
        "docs/integrations",
        'ray.init()  # or ray.init(address="auto") on a cluster node, see below',
    ): "starts Ray; the README's Ray block runs",
    ("docs/integrations", 'ray.init(address="auto")'): "needs a running Ray cluster and a policy",
    (
        "docs/integrations",
        'flat = TaskContextObservation(my_box_parametric_env, mode="concat")   # θ appended to a 1-D Box',
    ): "a sketch with your own env",
    (
        "docs/procgen/game-modules",
        "GameSpec(",
    ): "the fields of a GameSpec with placeholders; the games/*.py modules are the real ones (their tests run them)",
}


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("site")
    env = {
        **os.environ,
        "CURRICULUM_DOCS_PICTURES": "cached",
        "CURRICULUM_DOCS_RESULTS": "skip",
        "OMP_NUM_THREADS": "1",
    }
    command = [
        sys.executable,
        "-m",
        "sphinx",
        "-b",
        "html",
        "-c",
        "docs",
        "-W",
        "--keep-going",
        "-n",
        "-q",
        ".",
        str(out),
    ]
    result = subprocess.run(command, cwd=ROOT, env=env, capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, f"strict docs build failed:\n{result.stderr[-6000:]}"
    assert "WARNING" not in result.stderr, result.stderr[-6000:]
    return out


def code_blocks(site: Path) -> list[tuple[str, str, str]]:
    """(page, language, source) of every code block of the built site."""
    pages = json.loads((site / "code_blocks.json").read_text())
    return [(page, block["language"], block["source"]) for page, blocks in sorted(pages.items()) for block in blocks]


def test_the_site_has_a_page_for_every_domain_game_module_and_script(site):
    from curriculum_envs.procgen_suite.games import GAME_SPECS

    for page in (
        "index.html",
        "docs/index.html",
        "README.html",
        "benchmarks/README.html",
        "docs/generated/teachers.html",
        "docs/generated/guarantees.html",
        "docs/generated/cli.html",
        "docs/generated/experiments.html",
    ):
        assert (site / page).is_file(), page
    for slug in ["multiroom", "bipedalwalker", *(name.lower() for name in GAME_SPECS)]:
        page = (site / "docs" / "generated" / "domains" / f"{slug}.html").read_text()
        assert "θ_e" in page and "θ_t" in page and "R_S" in page and "<img" in page, slug
    leaper = (site / "docs/generated/domains/leaper.html").read_text()
    assert "CurriculumLeaper-v0" in leaper and "ParametricLeaper-v0" in leaper and "road_lanes" in leaper
    assert "BipedalWalkerStairs-v0" in (site / "docs/generated/domains/bipedalwalker.html").read_text()
    sys.path.insert(0, str(ROOT / "docs" / "_ext"))
    import site_pages

    for module in site_pages.module_names():
        assert (site / "docs" / "generated" / "api" / f"{module}.html").is_file(), module
    cli = (site / "docs/generated/cli.html").read_text()
    for script in tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]:
        assert script in cli, script


def test_the_api_pages_document_the_public_names(site):
    spaces = (site / "docs/generated/api/curriculum_envs.spaces.html").read_text()
    assert 'id="curriculum_envs.spaces.TaskSpace.from_file"' in spaces
    assert 'id="curriculum_envs.spaces.Axis"' in spaces
    top = (site / "docs/generated/api/curriculum_envs.html").read_text()
    assert (
        "make_teacher" in top
        and 'href="curriculum_envs.teachers.base.html#curriculum_envs.teachers.base.make_teacher"' in top
    )
    config = (site / "docs/generated/api/agents_torchrl.config.html").read_text()
    assert 'id="agents_torchrl.config.TrainConfig"' in config


def _readme_blocks() -> set[str]:
    return {block.strip() for block in re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)}


def test_every_python_block_runs(site, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    already = _readme_blocks()  # tests/test_readme.py runs these
    skipped, ran = set(), 0
    for page, language, source in code_blocks(site):
        if language not in ("python", "py", "python3"):
            continue
        reason = next((key for key in NOT_RUN if key[0] == page and key[1] in source.splitlines()), None)
        if reason is not None:
            skipped.add(reason)
            continue
        if source.strip() in already:
            continue
        exec(compile(source, f"{page}[python block]", "exec"), {"__name__": "__docs__"})
        ran += 1
    assert skipped == set(NOT_RUN), f"NOT_RUN names blocks the site no longer has: {set(NOT_RUN) - skipped}"
    assert ran >= 18  # at least the example of every domain page


class _Parsed(Exception):
    """Raised in place of running a command once its arguments parsed."""


def _parse_only(monkeypatch) -> None:
    original = argparse.ArgumentParser.parse_args

    def parse_args(self, args=None, namespace=None):
        original(self, args, namespace)
        raise _Parsed

    monkeypatch.setattr(argparse.ArgumentParser, "parse_args", parse_args)


def _commands(source: str) -> list[list[str]]:
    """The commands of a shell block: comments dropped, ``\\``-continued lines joined, redirections cut."""
    commands = []
    for line in source.replace("\\\n", " ").splitlines():
        line = line.split(" #")[0].strip()
        if line and not line.startswith("#"):
            commands.append(shlex.split(line.split(">")[0]))
    return commands


def test_every_shell_command_parses(site, monkeypatch):
    """Each ``curate-*`` / ``python -m`` / ``python script.py`` / ``make`` line names something real with valid flags.

    The commands train for minutes to days, so they are not run: each is handed to its own argument
    parser, which stops it right after parsing (an unknown flag or a bad value fails the test).
    """
    import importlib
    import runpy

    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    targets = set(re.findall(r"^([\w-]+):", (ROOT / "Makefile").read_text(), flags=re.M))
    _parse_only(monkeypatch)
    checked = 0
    for page, language, source in code_blocks(site):
        if language not in ("bash", "sh", "shell", "console"):
            continue
        for argv in _commands(source):
            program, args = argv[0], argv[1:]
            if Path(program).name == "python" and program != "python":  # .venv/bin/python
                program = "python"
            if program == "make":
                assert set(args) <= targets, f"{page}: make {args}: no such target"
                checked += 1
                continue
            if program in scripts:
                module_name, function = scripts[program].split(":")
                main = getattr(importlib.import_module(module_name), function)
                run = lambda: main(args)  # noqa: E731
            elif program == "python" and args[:1] == ["-m"]:
                module_name, args = args[1], args[2:]
                run = lambda: runpy.run_module(module_name, run_name="__main__")  # noqa: E731
                monkeypatch.setattr(sys, "argv", [module_name, *args])
            elif program == "python" and args and args[0].endswith(".py"):
                path = ROOT / args[0]
                assert path.is_file(), f"{page}: python {args[0]}: no such file"
                monkeypatch.setattr(sys, "argv", [str(path), *args[1:]])
                run = lambda: runpy.run_path(str(path), run_name="__main__")  # noqa: E731
            else:
                continue  # pip, git, ...: not ours
            try:
                run()
            except _Parsed:
                pass
            except SystemExit as stop:
                assert stop.code in (0, None), f"{page}: {shlex.join(argv)} does not parse (exit {stop.code})"
            else:
                raise AssertionError(f"{page}: {shlex.join(argv)} did not parse its arguments")
            checked += 1
    assert checked >= 20


def test_every_toml_and_json_block_parses(site):
    from curriculum_envs.spaces import TaskSpace

    for page, language, source in code_blocks(site):
        if language == "toml":
            data = tomllib.loads(source)
            if "axes" in data:
                TaskSpace.from_dict(data)  # a task-space declaration is a valid one
        elif language == "json":
            json.loads(source)
