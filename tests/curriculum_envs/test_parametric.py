"""ParametricWrapper: declaring a task space on an existing Gymnasium env (classic control)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from curriculum_envs import Axis, CurriculumEnv, InvalidTaskError, ParametricWrapper, TaskSpace, task_space_of

POLE = TaskSpace([Axis("pole_length", 0.25, 1.5, description="half pole length (m)")], solved_threshold=475.0)
GRAVITY = TaskSpace([Axis("g", 2.0, 12.0, description="gravity (m/s²)")], solved_threshold=-200.0)


def set_pole(env: gym.Env, task: dict) -> None:
    cartpole = env.unwrapped
    cartpole.length = task["pole_length"]
    cartpole.polemass_length = cartpole.masspole * cartpole.length


def test_apply_mode_sets_the_physics_and_echoes_the_task():
    env = ParametricWrapper(gym.make("CartPole-v1"), POLE, apply=set_pole)
    _, info = env.reset(seed=0, options={"task": {"pole_length": 1.25}})
    assert env.unwrapped.length == 1.25
    assert env.unwrapped.polemass_length == pytest.approx(0.125)
    np.testing.assert_array_equal(info["task"], [1.25])
    _, info = env.reset()  # no task: the target θ_t = max
    assert env.unwrapped.length == 1.5 and info["task"].tolist() == [1.5]
    assert task_space_of(env) is POLE


def test_task_changes_the_dynamics():
    """A longer pole falls more slowly: same seed and actions, different trajectories."""
    angles = {}
    for length in (0.25, 1.5):
        env = ParametricWrapper(gym.make("CartPole-v1"), POLE, apply=set_pole)
        env.reset(options={"task": [length], "level_seed": 3})
        for _ in range(5):
            obs, _, terminated, *_ = env.step(1)
            assert not terminated
        angles[length] = abs(obs[2])
    assert angles[0.25] > angles[1.5]


def test_rebuild_mode_constructs_from_kwargs_only_when_the_task_changes():
    built = []

    def pendulum(task):
        built.append(task["g"])
        return gym.make("Pendulum-v1", g=task["g"])

    env = ParametricWrapper(pendulum(GRAVITY.as_mapping([10.0])), GRAVITY, rebuild=pendulum)
    env.reset(options={"task": [4.0]})
    assert env.unwrapped.g == 4.0
    env.reset(options={"task": [4.0]})
    env.reset(options={"task": [9.5]})
    assert env.unwrapped.g == 9.5
    assert built == [10.0, 4.0, 9.5]


def test_level_seed_pins_the_initial_state():
    env = ParametricWrapper(gym.make("CartPole-v1"), POLE, apply=set_pole)
    a, _ = env.reset(options={"task": [0.5], "level_seed": 7})
    env.reset(options={"task": [0.5], "level_seed": 8})
    b, info = env.reset(seed=123, options={"task": [0.5], "level_seed": 7})
    np.testing.assert_array_equal(a, b)
    assert info["level_seed"] == 7


def test_errors():
    env = ParametricWrapper(gym.make("CartPole-v1"), POLE, apply=set_pole)
    with pytest.raises(InvalidTaskError, match=r"'pole_length' got 3.*\[0.25, 1.5\]"):
        env.reset(options={"task": [3.0]})
    with pytest.raises(InvalidTaskError, match="level_seed must be a non-negative integer below 2\\*\\*63"):
        env.reset(options={"task": [1.0], "level_seed": -4})
    with pytest.raises(InvalidTaskError, match="got 18446744073709551617"):  # 2**64 + 1 would alias seed 1
        env.reset(options={"task": [1.0], "level_seed": 2**64 + 1})
    with pytest.raises(TypeError, match="exactly one of apply= or rebuild="):
        ParametricWrapper(gym.make("CartPole-v1"), POLE)
    with pytest.raises(TypeError, match="declares no task space"):
        task_space_of(gym.make("CartPole-v1"))
    bad = ParametricWrapper(gym.make("CartPole-v1"), POLE, rebuild=lambda task: gym.make("Pendulum-v1"))
    with pytest.raises(ValueError, match="different spaces"):
        bad.reset()
    # a misspelt key would go to CartPole, which ignores it, and θ_t would be played silently
    for typo, meant in (("tsk", "task"), ("Task", "task"), ("level_sed", "level_seed")):
        with pytest.raises(InvalidTaskError, match=f"reset option '{typo}' looks like a misspelt '{meant}'"):
            env.reset(options={typo: [0.5]})


def test_other_reset_options_reach_the_wrapped_env():
    seen = []

    class Recording(gym.Wrapper):
        def reset(self, *, seed=None, options=None):
            seen.append(options)
            return self.env.reset(seed=seed)

    env = ParametricWrapper(Recording(gym.make("CartPole-v1")), POLE, apply=set_pole)
    env.reset(options={"task": [0.5], "level_seed": 2, "difficulty_bonus": 1})
    env.reset(options={"task": [0.5]})
    assert seen == [{"difficulty_bonus": 1}, None]


@pytest.mark.filterwarnings("ignore:.*infinity:UserWarning")
@pytest.mark.filterwarnings("ignore:.*different from the unwrapped:UserWarning")
def test_wrapped_env_passes_the_env_checker_and_takes_a_curriculum():
    env = ParametricWrapper(gym.make("CartPole-v1").unwrapped, POLE, apply=set_pole)
    check_env(env, skip_render_check=True)
    curriculum = CurriculumEnv(env, "dr", seed=0)
    tasks = set()
    for _ in range(6):
        _, info = curriculum.reset()
        tasks.add(float(info["task"][0]))
        done = False
        while not done:
            *_, term, trunc, info = curriculum.step(curriculum.action_space.sample())
            done = term or trunc
    assert len(tasks) == 6 and all(0.25 <= t <= 1.5 for t in tasks)
    assert curriculum.teacher.episodes_observed == 6
