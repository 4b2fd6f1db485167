"""Stable-Baselines3: PPO trains on a curriculum env and the teacher receives every episode SB3 saw."""

from __future__ import annotations

import doctest
import warnings

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium.vector import AutoresetMode

pytest.importorskip("stable_baselines3")

from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.callbacks import BaseCallback  # noqa: E402
from stable_baselines3.common.monitor import Monitor  # noqa: E402
from stable_baselines3.common.vec_env import VecMonitor  # noqa: E402

import curriculum_envs  # noqa: E402,F401
from curriculum_envs import CurriculumVectorEnv  # noqa: E402
from curriculum_envs.context import VectorTaskContextObservation  # noqa: E402
from curriculum_envs.integrations import sb3  # noqa: E402
from curriculum_envs.integrations.sb3 import CurriculumSB3VecEnv, MiniGridExtractor, make_sb3_vec_env  # noqa: E402
from tests.toy_envs import TaskEchoEnv, echo_return  # noqa: E402


class EpisodeCounter(BaseCallback):
    """What SB3 itself saw: every finished sub-env episode, with its info."""

    def __init__(self) -> None:
        super().__init__()
        self.finished: list[dict] = []

    def _on_step(self) -> bool:
        for done, info in zip(self.locals["dones"], self.locals["infos"]):
            if done:
                self.finished.append(info)
        return True


@pytest.fixture(autouse=True)
def one_torch_thread():
    """2 shared cores: torch's default thread pool only adds contention to tiny networks."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


def test_module_doctests():
    failures, tried = doctest.testmod(sb3)
    assert tried > 0 and failures == 0


def test_ppo_on_multiroom_with_curate_feeds_the_teacher(monkeypatch, tmp_path):
    monkeypatch.setenv("SB3_LOGDIR", str(tmp_path))  # SB3's logger folder, not the shared temp dir
    env = make_sb3_vec_env("CurriculumMultiRoom-v0", num_envs=4, teacher="curate")
    model = PPO(
        "MultiInputPolicy",
        env,
        n_steps=128,
        batch_size=256,
        n_epochs=2,
        policy_kwargs={"features_extractor_class": MiniGridExtractor, "normalize_images": False},
        seed=0,
        device="cpu",
    )
    counter = EpisodeCounter()
    model.learn(total_timesteps=2048, callback=counter)
    teacher = env.teacher
    assert model.num_timesteps >= 2048
    assert len(counter.finished) > 0
    assert teacher.episodes_observed == len(counter.finished)
    assert teacher.frames_observed == sum(info["episode"]["l"] for info in counter.finished)
    for info in counter.finished:
        assert info["episode"]["r"] == pytest.approx(info["episode_return"], abs=1e-6)
        assert set(info["terminal_observation"]) == {"image", "direction"}
        assert info["terminal_observation"]["image"].shape == (3, 7, 7)  # after SB3's VecTransposeImage
        assert info["episode_task"].shape == (1,) and 1 <= info["episode_task"][0] <= 4
        # MultiRoom's only ending besides the goal is the 80-step limit (a goal on step 80 is a success)
        assert info["TimeLimit.truncated"] == (info["episode"]["l"] == 80 and info["episode"]["r"] == 0)
    assert len(model.ep_info_buffer) > 0  # SB3 logs ep_rew_mean without a VecMonitor
    env.close()


def test_returns_and_terminal_observations_are_attributed_to_their_task():
    venv = CurriculumVectorEnv([TaskEchoEnv] * 3, teacher="dr", autoreset_mode=AutoresetMode.SAME_STEP, seed=0)
    env = CurriculumSB3VecEnv(venv)
    env.seed(5)
    obs = env.reset()
    assert obs.shape == (3, 1) and [info["level_seed"] >= 0 for info in env.reset_infos] == [True] * 3
    finished = 0
    for _ in range(40):
        tasks_before = np.stack([info["task"] for info in env.reset_infos])
        obs, rewards, dones, infos = env.step(np.zeros(3, dtype=np.int64))
        assert rewards.dtype == np.float32 and dones.dtype == bool and len(infos) == 3
        for i in np.flatnonzero(dones):
            info = infos[i]
            assert info["episode_return"] == echo_return(info["episode_task"]) == info["episode"]["r"]
            np.testing.assert_array_equal(info["episode_task"], tasks_before[i])
            assert info["terminal_observation"].shape == (1,) and info["terminal_observation"][0] >= 2
            assert obs[i, 0] == 0.0  # the new episode's first observation
            assert info["task"].tolist() == env.reset_infos[i]["task"].tolist()
            finished += 1
        for i in np.flatnonzero(~dones):
            assert "terminal_observation" not in infos[i] and "episode_return" not in infos[i]
            env.reset_infos[i]["task"] = infos[i]["task"]
    assert finished > 10 and env.teacher.episodes_observed == finished
    env.close()


def test_seeded_reset_reproduces_the_curriculum():
    def tasks(seed: int) -> list[list[float]]:
        env = CurriculumSB3VecEnv(
            CurriculumVectorEnv([TaskEchoEnv] * 2, teacher="dr", autoreset_mode=AutoresetMode.SAME_STEP)
        )
        env.seed(seed)
        env.reset()
        seen = []
        for _ in range(20):
            _, _, dones, infos = env.step(np.zeros(2, dtype=np.int64))
            seen += [infos[i]["episode_task"].tolist() for i in np.flatnonzero(dones)]
        env.close()
        return seen

    assert tasks(3) == tasks(3)
    assert tasks(3) != tasks(4)


def test_sub_env_access_sync_and_async():
    for asynchronous in (False, True):
        venv = CurriculumVectorEnv(
            [TaskEchoEnv, lambda: Monitor(TaskEchoEnv())] if not asynchronous else [TaskEchoEnv] * 2,
            teacher="dr",
            autoreset_mode=AutoresetMode.SAME_STEP,
            asynchronous=asynchronous,
        )
        env = CurriculumSB3VecEnv(venv)
        env.reset()
        assert env.get_attr("render_mode") == [None, None]
        env.set_attr("probe", 7, indices=1)
        assert env.get_attr("probe", indices=[1]) == [7]
        assert [s.name for s in env.env_method("get_wrapper_attr", "task_space")] == ["TaskEcho"] * 2
        if not asynchronous:
            assert env.env_is_wrapped(Monitor) == [False, True]
        env.close()


def test_sb3_wrappers_and_context_compose():
    venv = VectorTaskContextObservation(
        gym.make_vec("CurriculumMultiRoom-v0", num_envs=2, teacher="dr", autoreset_mode=AutoresetMode.SAME_STEP)
    )
    env = VecMonitor(CurriculumSB3VecEnv(venv))
    obs = env.reset()
    assert set(obs) == {"image", "direction", "task"}
    assert env.teacher.name == "domain_randomization"  # reached through SB3's wrapper
    for _ in range(85):  # past MultiRoom's 80-step horizon: every sub-env finished once
        obs, _, dones, infos = env.step(np.array([env.action_space.sample() for _ in range(2)]))
        for i in np.flatnonzero(dones):
            assert "task" in infos[i]["terminal_observation"]
    assert env.teacher.episodes_observed >= 2
    env.close()


def test_other_autoreset_modes_are_refused_with_the_fix():
    venv = gym.make_vec("CurriculumMultiRoom-v0", num_envs=2, teacher="dr")
    with pytest.raises(ValueError, match="SAME_STEP"):
        CurriculumSB3VecEnv(venv)
    venv.close()
    with pytest.raises(TypeError, match="VectorEnv"):
        CurriculumSB3VecEnv(gym.make("CartPole-v1"))
    with pytest.raises(TypeError, match=r"'CartPole-v1' is not one of this package's ids.*CurriculumSB3VecEnv"):
        make_sb3_vec_env("CartPole-v1", num_envs=2)


def test_finished_infos_carry_the_finished_episodes_replay_flag():
    venv = CurriculumVectorEnv(
        [TaskEchoEnv] * 3,
        teacher="robust_plr",
        teacher_kwargs={"buffer_size": 8, "replay_prob": 0.5},
        autoreset_mode=AutoresetMode.SAME_STEP,
        seed=0,
    )
    env = CurriculumSB3VecEnv(venv)
    env.seed(2)
    env.reset()
    started = [bool(info["replay"]) for info in env.reset_infos]
    replays = 0
    for _ in range(120):
        _, _, dones, infos = env.step(np.zeros(3, dtype=np.int64))
        for i in range(3):
            if dones[i]:
                assert bool(infos[i]["episode_replay"]) == started[i]
                replays += started[i]
                started[i] = bool(infos[i]["replay"])  # the next episode's, as the returned observation
            else:
                assert "episode_replay" not in infos[i]
    assert replays > 0
    env.close()


def test_ppo_cnn_policy_trains_on_a_procgen_curriculum_env(monkeypatch, tmp_path):
    """Procgen has no last frame to give: SB3's own VecTransposeImage (which PPO adds for
    channels-last images) must not meet a ``terminal_observation`` of None at an episode end."""
    pytest.importorskip("procgen")
    monkeypatch.setenv("SB3_LOGDIR", str(tmp_path))
    env = make_sb3_vec_env("CurriculumMaze-v0", num_envs=8, teacher="ic", seed=0)  # IC starts at 3×3 mazes
    seen = EpisodeCounter()
    model = PPO("CnnPolicy", env, n_steps=32, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(512, callback=seen)
    assert len(seen.finished) >= 8  # random play ends the smallest mazes within a few dozen steps
    for info in seen.finished:
        assert "terminal_observation" not in info
        assert info["episode"]["r"] == info["episode_return"] and info["episode"]["l"] == info["episode_length"]
        # the finished episode's own θ, and the new episode's (each read back from its level)
        np.testing.assert_array_equal(info["episode_measured_task"], info["episode_task"])
        np.testing.assert_array_equal(info["measured_task"], info["task"])
    assert env.teacher.episodes_observed == len(seen.finished)
    env.close()


def _independent_curricula_warnings(build) -> list:
    from curriculum_envs.registry import IndependentCurriculaWarning

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("default")  # Python's own filter: one warning per code location
        envs = build()
    envs.close()
    return [w for w in caught if issubclass(w.category, IndependentCurriculaWarning)]


def test_sb3_vectorizers_over_single_curriculum_envs_warn_once_at_the_callers_line():
    """DummyVecEnv / make_vec_env over a Curriculum id build one teacher per sub-env, as
    gymnasium's sync vectorization does: one warning, pointing at the line that built them, with
    the one-teacher fix. One sub-env is one teacher, as it should be: no warning."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv

    def single():
        return gym.make("CurriculumMultiRoom-v0", teacher="dr")

    for build in (
        lambda: DummyVecEnv([single] * 3),
        lambda: make_vec_env("CurriculumMultiRoom-v0", n_envs=3, env_kwargs={"teacher": "dr"}),
    ):
        (warning,) = _independent_curricula_warnings(build)
        assert warning.filename == __file__, "the warning should point at the DummyVecEnv / make_vec_env call"
        assert "own independent teacher" in str(warning.message) and "make_sb3_vec_env" in str(warning.message)
    assert _independent_curricula_warnings(lambda: DummyVecEnv([single])) == []
    assert (
        _independent_curricula_warnings(lambda: make_sb3_vec_env("CurriculumMultiRoom-v0", num_envs=3, teacher="dr"))
        == []
    )
