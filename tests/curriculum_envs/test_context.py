"""Context in observations: θ normalized to [0, 1] per axis, as a Dict entry or concatenated."""

from __future__ import annotations

import doctest
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode

import curriculum_envs  # noqa: F401
from curriculum_envs import Axis, CurriculumEnv, CurriculumVectorEnv, ParametricWrapper, TaskSpace
from curriculum_envs import context
from curriculum_envs.context import TaskContextObservation, VectorTaskContextObservation
from curriculum_envs.multiroom import MULTIROOM_TASK_SPACE, ParametricMultiRoom
from tests.toy_envs import ECHO_SPACE, TaskEchoEnv

POLE_SPACE = TaskSpace([Axis("pole_length", 0.25, 1.5, description="half pole length (m)")], solved_threshold=475.0)


def set_pole(env, task):
    cartpole = env.unwrapped
    cartpole.length = task["pole_length"]
    cartpole.polemass_length = cartpole.masspole * cartpole.length


def parametric_cartpole() -> ParametricWrapper:
    return ParametricWrapper(gym.make("CartPole-v1"), POLE_SPACE, apply=set_pole)


def checked(env: gym.Env) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "different from the unwrapped version", infinite bounds
        check_env(env, skip_render_check=True)


def test_module_doctests():
    failures, tried = doctest.testmod(context)
    assert tried > 0 and failures == 0


def test_dict_mode_on_multiroom_follows_the_teacher():
    env = TaskContextObservation(gym.make("CurriculumMultiRoom-v0", teacher="dr"))
    assert env.observation_space["task"] == gym.spaces.Box(0.0, 1.0, (1,), np.float32)
    assert set(env.observation_space.spaces) == {"image", "direction", "task"}
    seen = set()
    for episode in range(12):
        obs, info = env.reset(seed=episode)
        expected = MULTIROOM_TASK_SPACE.normalize(info["task"]).astype(np.float32)
        seen.add(float(expected[0]))
        assert env.observation_space.contains(obs)
        np.testing.assert_array_equal(obs["task"], expected)
        for _ in range(3):
            obs, *_ = env.step(env.action_space.sample())
            np.testing.assert_array_equal(obs["task"], expected)
    assert seen <= {float(np.float32(v)) for v in (0.0, 1 / 3, 2 / 3, 1.0)} and len(seen) > 1
    checked(TaskContextObservation(ParametricMultiRoom()))
    checked(TaskContextObservation(CurriculumEnv(ParametricMultiRoom(), teacher="dr")))


def test_concat_mode_on_a_box_env():
    env = TaskContextObservation(parametric_cartpole(), mode="concat")
    assert env.observation_space.shape == (5,)
    assert env.observation_space.low[-1] == 0.0 and env.observation_space.high[-1] == 1.0
    for length, expected in [(0.25, 0.0), (1.5, 1.0), (0.875, 0.5)]:
        obs, info = env.reset(seed=0, options={"task": {"pole_length": length}})
        assert obs.dtype == np.float32 and obs.shape == (5,)
        assert obs[-1] == pytest.approx(expected)
        obs, *_ = env.step(0)
        assert obs[-1] == pytest.approx(expected) and env.observation_space.contains(obs)
    checked(env)
    curriculum = TaskContextObservation(CurriculumEnv(parametric_cartpole(), teacher="dr"), mode="concat")
    obs, info = curriculum.reset(seed=3)
    assert obs[-1] == pytest.approx(POLE_SPACE.normalize(info["task"])[0])


def test_dict_mode_over_a_box_observation_and_custom_key():
    env = TaskContextObservation(parametric_cartpole(), key="theta")
    assert set(env.observation_space.spaces) == {"obs", "theta"}
    obs, _ = env.reset(options={"task": [1.5]})
    assert obs["obs"].shape == (4,) and obs["theta"].tolist() == [1.0]
    checked(env)


def test_bad_arguments_name_the_fix():
    with pytest.raises(ValueError, match="mode='dict'"):
        TaskContextObservation(ParametricMultiRoom(), mode="concat")
    with pytest.raises(ValueError, match="already has a 'image'"):
        TaskContextObservation(ParametricMultiRoom(), key="image")
    with pytest.raises(ValueError, match="'dict' or 'concat'"):
        TaskContextObservation(ParametricMultiRoom(), mode="append")
    with pytest.raises(TypeError, match="task space"):
        TaskContextObservation(gym.make("CartPole-v1"))


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP, AutoresetMode.DISABLED])
def test_vector_context_is_the_task_of_each_observation(mode):
    envs = VectorTaskContextObservation(
        CurriculumVectorEnv([TaskEchoEnv] * 4, teacher="dr", autoreset_mode=mode, seed=0), mode="concat"
    )
    assert envs.single_observation_space.shape == (2,)
    obs, infos = envs.reset(seed=0)
    finished = 0
    for _ in range(60):
        np.testing.assert_allclose(obs[:, 1], ECHO_SPACE.normalize(infos["task"])[:, 0], rtol=1e-6)
        assert envs.observation_space.contains(obs)
        obs, _, terminated, truncated, infos = envs.step(envs.action_space.sample())
        done = terminated | truncated
        if mode == AutoresetMode.SAME_STEP and done.any():
            for i in np.flatnonzero(done):  # the finished episode's last obs keeps its own task
                final = infos["final_obs"][i]
                assert final[1] == pytest.approx(ECHO_SPACE.normalize(infos["episode_task"][i])[0])
        if mode == AutoresetMode.DISABLED and done.any():
            obs, infos = envs.reset(options={"reset_mask": done})
        finished += int(done.sum())
    assert finished > 10
    envs.close()


def test_vector_dict_mode_on_make_vec():
    envs = VectorTaskContextObservation(gym.make_vec("CurriculumMultiRoom-v0", num_envs=3, teacher="dr"))
    obs, infos = envs.reset(seed=1)
    assert set(obs) == {"image", "direction", "task"} and obs["task"].dtype == np.float32
    np.testing.assert_allclose(obs["task"], MULTIROOM_TASK_SPACE.normalize(infos["task"]))
    obs, *_ = envs.step(envs.action_space.sample())
    assert envs.observation_space.contains(obs)
    assert envs.unwrapped.teacher.name == "domain_randomization"
    envs.close()
