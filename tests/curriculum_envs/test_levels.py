"""Pinned levels through the curriculum wrappers: same θ and level seed → the same initial state.

A replay-based teacher hands out (θ, level seed) pairs; the wrappers carry the seed through
reset, and the domain must rebuild exactly the level it was first played on, whatever was played
in between. Each test replays a level with a real Robust PLR teacher (one buffered level, replay
probability 1) and compares the replayed initial state with a fresh env reset directly on that
level. Procgen's levels are tested in tests/curriculum_envs/procgen_suite/test_procgen_levels.py.
"""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

from curriculum_envs import CurriculumEnv, CurriculumVectorEnv
from curriculum_envs.bipedal import BIPEDAL_TASK_SPACE, ParametricBipedalWalker
from curriculum_envs.multiroom import ParametricMultiRoom
from curriculum_envs.teachers import Episode, RobustPLR

needs_box2d = pytest.mark.skipif(
    importlib.util.find_spec("Box2D") is None, reason="BipedalWalker needs gymnasium[box2d]"
)


def replaying_teacher(space, task, level_seed: int) -> RobustPLR:
    """A Robust PLR teacher whose only buffered level is (task, level_seed), replayed every time."""
    teacher = RobustPLR(space, seed=0, buffer_size=1, min_fill=1.0, replay_prob=1.0)
    teacher.observe(Episode(np.asarray(task, dtype=np.float64), 0.0, 1, level_seed=level_seed))
    return teacher


def multiroom_state(env) -> tuple:
    base = env.unwrapped
    return (base.grid.encode().tobytes(), tuple(base.agent_pos), int(base.agent_dir))


def bipedal_state(env, obs) -> tuple:
    base = env.unwrapped
    terrain = (tuple(base.terrain_x), tuple(base.terrain_y), tuple(base.terrain_log))
    return (np.asarray(obs).round(12).tobytes(), terrain, tuple(base.hull.position))


def _play(env, steps: int, seed: int) -> None:
    """Random actions for up to ``steps`` steps (the episode is then cut short by the next reset)."""
    env.action_space.seed(seed)
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            break


# ------------------------------------------------------------------------------------ MultiRoom
@pytest.mark.parametrize("rooms, level_seed", [(4, 123), (2, 7), (3, 2**31 - 2)])
def test_multiroom_replayed_level_is_the_pinned_level(rooms, level_seed):
    direct = ParametricMultiRoom()
    obs, _ = direct.reset(options={"task": [rooms], "level_seed": level_seed})
    expected = (multiroom_state(direct), obs["image"].tobytes(), int(obs["direction"]))

    space = direct.metadata["task_space"]
    env = CurriculumEnv(ParametricMultiRoom(), teacher=replaying_teacher(space, [rooms], level_seed))
    for episode in range(3):
        obs, info = env.reset()
        assert info["replay"] and info["task"].tolist() == [float(rooms)] and info["level_seed"] == level_seed
        assert (multiroom_state(env), obs["image"].tobytes(), int(obs["direction"])) == expected
        _play(env, 20, episode)  # history in between must not change the next replay


def test_multiroom_other_level_seeds_give_other_levels():
    env = ParametricMultiRoom()
    layouts = set()
    for level_seed in range(8):
        env.reset(options={"task": [4], "level_seed": level_seed})
        layouts.add(multiroom_state(env))
    assert len(layouts) == 8


def test_multiroom_vector_env_sub_envs_replay_the_same_level():
    direct = ParametricMultiRoom()
    direct.reset(options={"task": [3], "level_seed": 99})
    expected = multiroom_state(direct)
    teacher = replaying_teacher(direct.metadata["task_space"], [3], 99)
    envs = CurriculumVectorEnv([ParametricMultiRoom] * 2, teacher=teacher, seed=5)
    obs, infos = envs.reset(seed=5)
    assert infos["replay"].tolist() == [True, True] and infos["level_seed"].tolist() == [99, 99]
    for sub_env in envs.env.envs:
        assert multiroom_state(sub_env) == expected
    assert obs["image"][0].tobytes() == obs["image"][1].tobytes()
    envs.close()


# ------------------------------------------------------------------------------ BipedalWalker
@needs_box2d
@pytest.mark.parametrize(
    "task, level_seed",
    [
        (BIPEDAL_TASK_SPACE.target_task, 31),
        ([2.0, 0.5, 3.0, 0.2, 1.5, 0.1, 1.0, 5], 4),
    ],
)
def test_bipedal_replayed_level_is_the_pinned_level(task, level_seed):
    direct = ParametricBipedalWalker()
    obs, _ = direct.reset(options={"task": task, "level_seed": level_seed})
    expected = bipedal_state(direct, obs)

    env = CurriculumEnv(ParametricBipedalWalker(), teacher=replaying_teacher(BIPEDAL_TASK_SPACE, task, level_seed))
    for episode in range(2):
        obs, info = env.reset()
        assert info["replay"] and info["level_seed"] == level_seed
        np.testing.assert_array_equal(info["task"], BIPEDAL_TASK_SPACE.validate(task))
        assert bipedal_state(env, obs) == expected
        _play(env, 30, episode)


@needs_box2d
def test_bipedal_same_level_same_trajectory_and_other_seeds_differ():
    task = [1.0, 0.5, 2.0, 0.2, 1.0, 0.2, 1.0, 4]
    actions = np.random.default_rng(0).uniform(-1, 1, size=(40, 4)).astype(np.float32)

    def rollout(env, level_seed):
        obs, _ = env.reset(options={"task": task, "level_seed": level_seed})
        trajectory = [obs]
        for action in actions:
            trajectory.append(env.step(action)[0])
        return np.stack(trajectory), tuple(env.terrain_y)

    first, second = ParametricBipedalWalker(), ParametricBipedalWalker()
    second.reset(options={"task": BIPEDAL_TASK_SPACE.target_task, "level_seed": 1})  # a different history
    a, b = rollout(first, 8), rollout(second, 8)
    np.testing.assert_array_equal(a[0], b[0])
    assert a[1] == b[1]
    assert rollout(first, 9)[1] != a[1]
