"""Shared by every test folder. The tests are packages (``tests.curriculum_envs...``), so a test
folder named like the package it tests never shadows it, and the toy envs the curriculum tests
drive are one importable module, :mod:`tests.toy_envs`, in worker processes too."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def repo_root() -> Path:
    """The repository's root folder (scripts, examples and the Makefile are read from it)."""
    return REPO_ROOT
