"""Bad input to teachers and settings: a named error, raised before any state changes."""

from __future__ import annotations

import json

import numpy as np
import pytest

from curriculum_envs.errors import CheckpointError
from curriculum_envs.multiroom import MULTIROOM_TASK_SPACE
from curriculum_envs.teachers import make_teacher
from curriculum_envs.teachers.base import Episode


@pytest.mark.parametrize("name", ["robust_plr", "accel"])
@pytest.mark.parametrize("seed", [-5, 2**70, "x", 1.5, True])
def test_a_bad_level_seed_is_refused_and_changes_nothing(name, seed):
    teacher = make_teacher(name, MULTIROOM_TASK_SPACE, seed=0)
    teacher.observe(Episode(np.array([2.0]), 0.5, 10, level_seed=3))
    before = json.dumps(teacher.state_dict(), sort_keys=True)
    with pytest.raises(ValueError, match=r"level_seed must be None or an integer in \[0, 2\*\*63\), got"):
        teacher.observe(Episode(np.array([2.0]), 0.5, 10, level_seed=seed))
    assert json.dumps(teacher.state_dict(), sort_keys=True) == before
    teacher.observe(Episode(np.array([2.0]), 0.5, 10, level_seed=np.int64(7)))  # numpy integers are seeds


@pytest.mark.parametrize("name", ["alp_gmm", "robust_plr", "curate", "dr"])
def test_a_return_that_would_overflow_the_statistics_is_refused(name):
    teacher = make_teacher(name, MULTIROOM_TASK_SPACE, seed=0)
    before = json.dumps(teacher.state_dict(), sort_keys=True, default=str)
    with pytest.raises(ValueError, match="magnitude above 1e\\+100"):
        teacher.observe(Episode(np.array([2.0]), 1e155, 10, level_seed=1))
    assert json.dumps(teacher.state_dict(), sort_keys=True, default=str) == before


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"components": 0}, r"alp_gmm: components must be a non-empty list of integers ≥ 1, got 0"),
        ({"components": [0]}, r"every entry of components must be an integer ≥ 1"),
        ({"reward_range": 5}, r"alp_gmm: reward_range must be \(low, high\) with low < high, got 5"),
        ({"reg_covar": float("nan")}, r"alp_gmm: reg_covar must be a finite number > 0"),
    ],
)
def test_alp_gmm_settings_are_named(kwargs, message):
    with pytest.raises(ValueError, match=message):
        make_teacher("alp_gmm", MULTIROOM_TASK_SPACE, **kwargs)


def test_an_absurd_curate_mean_in_a_checkpoint_is_refused():
    teacher = make_teacher("curate", MULTIROOM_TASK_SPACE, seed=0)
    state = json.loads(json.dumps(teacher.state_dict()))
    for value, message in ((1e30, "lies outside the task space"), (10**400, "is not numeric")):
        broken = json.loads(json.dumps(state))
        broken["curate"]["mean"] = [value]
        with pytest.raises(CheckpointError, match=f"curate: state entry 'mean' .*{message}"):
            teacher.load_state_dict(broken)


@pytest.mark.parametrize(
    "override, message",
    [
        ({"clip_epsilon": float("nan")}, "clip_epsilon must be a finite number"),
        ({"entropy_coef": float("nan")}, "entropy_coef must be a finite number"),
        ({"max_grad_norm": -1.0}, "max_grad_norm must be positive"),
    ],
)
def test_ppo_settings_that_cannot_train_are_refused(override, message):
    pytest.importorskip("torch")
    from agents_torchrl.presets import get_preset

    with pytest.raises(ValueError, match=message):
        get_preset("multiroom").ppo.with_overrides(override)


@pytest.mark.parametrize(
    "changes, message",
    [({"max_updates": -1}, "max_updates must be a non-negative integer"),
     ({"solved_threshold": float("nan")}, "solved_threshold must be a finite number")],
)
def test_run_settings_that_cannot_be_meant_are_refused(changes, message):
    pytest.importorskip("torch")
    from agents_torchrl.config import TrainConfig

    with pytest.raises(ValueError, match=message):
        TrainConfig.from_dict({"env": "CurriculumMultiRoom-v0", **changes}).validate()
