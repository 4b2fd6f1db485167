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
    [
        ({"max_updates": -1}, "max_updates must be a non-negative integer"),
        ({"solved_threshold": float("nan")}, "solved_threshold must be a finite number"),
    ],
)
def test_run_settings_that_cannot_be_meant_are_refused(changes, message):
    pytest.importorskip("torch")
    from agents_torchrl.config import TrainConfig

    with pytest.raises(ValueError, match=message):
        TrainConfig.from_dict({"env": "CurriculumMultiRoom-v0", **changes}).validate()


@pytest.mark.parametrize("increment", ["1", ["1"], [b"1"], True, None, [[1], [1, 2]]])
def test_an_increment_that_is_not_a_number_is_refused(increment):
    """'1' in a config file is text: numpy would read it as 1.0, so it would pass unnoticed."""
    if increment is None:  # None means the space's own steps
        assert make_teacher("incremental", MULTIROOM_TASK_SPACE, increment=None).increment.tolist() == [1.0]
        return
    with pytest.raises(ValueError, match=r"increment Δ_θ must be a number, got "):
        make_teacher("incremental", MULTIROOM_TASK_SPACE, increment=increment)


@pytest.mark.parametrize("task", [["3"], "3", {"rooms": "3"}, np.array(["3"])])
def test_a_task_written_as_text_is_refused(task):
    with pytest.raises(ValueError, match="task (.* holds text|must be an array)"):
        MULTIROOM_TASK_SPACE.validate(task)
    teacher = make_teacher("dr", MULTIROOM_TASK_SPACE, seed=0)
    with pytest.raises(ValueError):
        teacher.observe(Episode(task, 0.5, 10))
    assert teacher.episodes_observed == 0


@pytest.mark.parametrize("name", ["robust_plr", "accel"])
def test_a_learner_score_its_own_loader_would_refuse_is_refused(name):
    """A score of 1e200 was kept, and the teacher's saved state then failed to load."""
    teacher = make_teacher(name, MULTIROOM_TASK_SPACE, seed=0)
    episode = Episode(np.array([2.0]), 0.5, 10, level_seed=3)
    teacher.observe(episode)
    before = json.dumps(teacher.state_dict(), sort_keys=True)
    for score in (1e200, -1e200, 1e101):
        with pytest.raises(ValueError, match=f"{name}: a learner score must have a magnitude of at most 1e\\+100"):
            teacher.observe_score(episode, score)
    assert json.dumps(teacher.state_dict(), sort_keys=True) == before
    teacher.observe_score(episode, 1e99)
    make_teacher(name, MULTIROOM_TASK_SPACE, seed=0).load_state_dict(json.loads(json.dumps(teacher.state_dict())))


def test_a_score_of_absurd_size_reported_through_the_env_applies_none():
    import gymnasium as gym

    import curriculum_envs  # noqa: F401  (the ids)

    envs = gym.make_vec("CurriculumMultiRoom-v0", num_envs=2, teacher="robust_plr", max_episode_steps=2)
    envs.reset(seed=0)
    ids = []
    while len(ids) < 2:
        *_, infos = envs.step(np.zeros(2, dtype=np.int64))
        if "finished_episode_id" in infos:
            ids += infos["finished_episode_id"][infos["_finished_episode_id"]].tolist()
    before = json.dumps(envs.teacher.state_dict(), sort_keys=True)
    with pytest.raises(
        ValueError, match=r"score of episode \d+ must have a magnitude of at most 1e\+100, got 1e\+200; no score"
    ):
        envs.report_scores(ids[:2], [0.5, 1e200])
    assert json.dumps(envs.teacher.state_dict(), sort_keys=True) == before
    assert envs.report_scores(ids[:2], [0.5, 0.25]) == 2
    envs.close()


def _leaves(obj, path=()):
    """The paths of a state's entries (the first two items of each list)."""
    if isinstance(obj, dict):
        for key, value in obj.items():
            yield from _leaves(value, path + (key,))
    elif isinstance(obj, list) and obj:
        for index, value in enumerate(obj[:2]):
            yield from _leaves(value, path + (index,))
    else:
        yield path


@pytest.mark.parametrize("name", ["curate", "incremental", "dr", "robust_plr", "accel", "alp_gmm"])
def test_every_entry_of_a_saved_state_tampered_with_is_a_checkpoint_error(name):
    """10**400 in any entry (the generator's state included) was a bare OverflowError naming
    neither the entry nor the file: a tampered entry is refused as a CheckpointError or ValueError, or loads."""
    teacher = make_teacher(name, MULTIROOM_TASK_SPACE, seed=0)
    for k in range(12):
        teacher.observe(Episode(teacher.sample(), 0.3 + 0.01 * k, 10, level_seed=k))
    state = json.loads(json.dumps(teacher.state_dict()))
    for path in _leaves(state):
        for value in (10**400, "x"):
            broken = json.loads(json.dumps(state))
            entry = broken
            for key in path[:-1]:
                entry = entry[key]
            entry[path[-1]] = value
            try:
                make_teacher(name, MULTIROOM_TASK_SPACE, seed=0).load_state_dict(broken)
            except (CheckpointError, ValueError):
                continue
