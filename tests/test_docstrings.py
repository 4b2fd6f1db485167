"""Every docstring example of the two packages runs and prints what it says.

Most test files run their own module's examples; this one runs the rest, so that an example in a
module without a test of its own (the task spaces' first one printed ``space.target`` for the
target task, a field that is None unless declared) cannot go stale unseen.
"""

from __future__ import annotations

import doctest
import importlib
import pkgutil

import pytest

import agents_torchrl
import curriculum_envs

OWN_DOCTEST_TESTS = {  # modules whose examples another test file already runs
    "curriculum_envs.bipedal",
    "curriculum_envs.context",
    "curriculum_envs.integrations.ray_teacher",  # starts a Ray instance: tests/curriculum_envs/integrations/test_ray_teacher.py
    "curriculum_envs.integrations.sb3",
    "curriculum_envs.mutations",
    "curriculum_envs.teachers.accel",
    "curriculum_envs.teachers.alp_gmm",
    "curriculum_envs.teachers.plr",
    "curriculum_envs.teachers.plr_weights",
    *(
        f"curriculum_envs.procgen_suite.{name}"
        for name in ("levels", "vector", "single", "terminal", "registry", "hooks")
    ),
    "curriculum_envs.procgen_suite.games.fruitbot_terminal",
    "curriculum_envs.procgen_suite.games.terminal_ids",
}


def _modules() -> list[str]:
    names = []
    for package in (curriculum_envs, agents_torchrl):
        names += [m.name for m in pkgutil.walk_packages(package.__path__, package.__name__ + ".")]
    return sorted(set(names) - OWN_DOCTEST_TESTS)


def test_the_module_list_is_not_empty_and_skips_only_real_modules():
    listed = {
        m.name
        for package in (curriculum_envs, agents_torchrl)
        for m in pkgutil.walk_packages(package.__path__, package.__name__ + ".")
    }
    assert OWN_DOCTEST_TESTS <= listed, OWN_DOCTEST_TESTS - listed
    assert len(_modules()) > 30


@pytest.mark.parametrize("name", _modules())
def test_docstring_examples_run(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS, report=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples of {name} failed"
