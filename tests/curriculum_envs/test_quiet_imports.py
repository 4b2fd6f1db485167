"""The old gym's import notice is removed from what our imports print, and nothing else is."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from curriculum_envs.quiet_imports import gym_notice

pytest.importorskip("gym", reason="the old gym comes with the procgen extra")
NOTICE = gym_notice()
pytestmark = pytest.mark.skipif(NOTICE is None, reason="this gym version prints no notice")


def _stderr_of(code: str, pythonpath: Path | None = None) -> str:
    env = dict(os.environ)
    if pythonpath is not None:
        env["PYTHONPATH"] = f"{pythonpath}{os.pathsep}{env.get('PYTHONPATH', '')}"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    assert done.returncode == 0, done.stderr
    return done.stderr


def test_plain_gym_import_prints_the_notice():  # the control: otherwise the tests below prove nothing
    assert NOTICE in _stderr_of("import gym")


def test_procgen_envs_and_the_trainer_import_without_the_notice():
    stderr = _stderr_of(
        "import agents_torchrl.envs\n"
        "from curriculum_envs.procgen_suite.levels import make_procgen_env\n"
        "make_procgen_env('leaper', 1, 'easy').close()\n"
    )
    assert "unmaintained" not in stderr


def test_only_the_notice_is_dropped(tmp_path: Path):
    # a stand-in gym that prints the real notice and one more line, as a noisy import would
    (tmp_path / "gym").mkdir()
    (tmp_path / "gym" / "__init__.py").write_text(
        f"import sys\nprint({NOTICE!r}, file=sys.stderr)\nprint('another warning', file=sys.stderr)\n"
    )
    stderr = _stderr_of(
        "from curriculum_envs.quiet_imports import silence_gym_notice\nsilence_gym_notice()\nimport gym\n",
        pythonpath=tmp_path,
    )
    assert "another warning" in stderr and "unmaintained" not in stderr


def test_a_gym_that_fails_to_import_does_not_break_ours(tmp_path: Path):
    (tmp_path / "gym").mkdir()
    (tmp_path / "gym" / "__init__.py").write_text(
        "import sys\nprint('half a notice', file=sys.stderr)\nraise ImportError('broken gym')\n"
    )
    stderr = _stderr_of(
        "import sys\nfrom curriculum_envs.quiet_imports import silence_gym_notice\nsilence_gym_notice()\n"
        "assert 'gym' not in sys.modules\n",
        pythonpath=tmp_path,
    )
    assert "half a notice" in stderr  # what it printed is passed on
