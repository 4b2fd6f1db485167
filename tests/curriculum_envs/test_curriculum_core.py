"""The curriculum core (episodes.py, slots.py): what every curriculum env shares."""

from __future__ import annotations

import json
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

from curriculum_envs import CurriculumEnv, CurriculumVectorEnv, InvalidTaskError
from curriculum_envs.episodes import RefusedEpisodeWarning, resolve_teacher
from curriculum_envs.multiroom import MULTIROOM_TASK_SPACE
from curriculum_envs.registry import register_domain
from curriculum_envs.slots import SlotVectorEnv, VectorSlots
from curriculum_envs.teachers import Teacher
from curriculum_envs.teachers.curate import Curate
from tests.toy_envs import ECHO_SPACE, SUCCESS_SPACE, NaNReturnEnv, SuccessLengthEnv, TaskEchoEnv, echo_return


class Recording(Teacher):
    name = "recording_core"

    def __init__(self, space, seed=None):
        super().__init__(space, seed=seed)
        self.observed = []

    def sample(self):
        return self.space.sample(self.rng)

    def observe(self, episode):
        super().observe(episode)
        self.observed.append(episode)


def test_a_time_limit_given_to_make_is_inside_the_curriculum_layer():
    teacher = Recording(MULTIROOM_TASK_SPACE, seed=0)
    env = gym.make("CurriculumMultiRoom-v0", teacher=teacher, max_episode_steps=5)
    env.reset(seed=0)
    truncated_episodes = 0
    for _ in range(50):
        *_, terminated, truncated, info = env.step(6)  # "done": does nothing in MultiRoom
        if terminated or truncated:
            truncated_episodes += truncated
            assert info["episode_length"] == 5
            env.reset()
    assert truncated_episodes == 10
    assert len(teacher.observed) == 10 and all(e.length == 5 for e in teacher.observed)


def test_task_and_level_seed_are_reported_on_every_step_and_reach_final_info():
    env = CurriculumEnv(TaskEchoEnv(), "dr", seed=0)
    _, info = env.reset(seed=0)
    seed = info["level_seed"]
    for _ in range(4):
        *_, info = env.step(0)
        assert info["level_seed"] == seed >= 0 and info["task"].shape == (1,)
    envs = CurriculumVectorEnv([TaskEchoEnv] * 3, "dr", seed=0, autoreset_mode=AutoresetMode.SAME_STEP)
    _, infos = envs.reset(seed=0)
    running = infos["task"].copy(), infos["level_seed"].copy()
    finals = 0
    for _ in range(20):
        *_, term, trunc, infos = envs.step(np.zeros(3, dtype=np.int64))
        done = term | trunc
        assert infos["_task"].all() and infos["_level_seed"].all()
        if done.any():
            final = infos["final_info"]
            np.testing.assert_array_equal(final["task"][done], running[0][done])
            np.testing.assert_array_equal(final["level_seed"][done], running[1][done])
            np.testing.assert_array_equal(final["_task"], done)
            np.testing.assert_array_equal(infos["episode_level_seed"][done], running[1][done])
            finals += int(done.sum())
        running = infos["task"].copy(), infos["level_seed"].copy()
    envs.close()
    assert finals >= 6


class SampleTracking(Curate):
    """CURATE that remembers which episode was started for each of its round samples."""

    name = "curate_tracking"

    def __init__(self, space, **kwargs):
        super().__init__(space, **kwargs)
        self.sample_episodes: list[int] = []
        self.rounds: list[list[float]] = []
        self._was_sample = False

    def sample(self):
        update = self._update
        before = None if update is None else update.handed_out
        task = super().sample()
        update = self._update
        self._was_sample = update is not None and before is not None and update.handed_out == before + 1
        if update is not None and before is None:  # the initial update began inside this call
            self._was_sample = update.handed_out == 1
        return task

    def assign_episode(self, episode_id):
        if self._was_sample:
            self.sample_episodes.append(episode_id)
        super().assign_episode(episode_id)

    def _finish_round(self, returns):
        self.rounds.append(list(returns))
        super()._finish_round(returns)


def test_agent_ignorant_curate_uses_the_return_of_the_episode_started_for_each_sample():
    """Solved levels end after one step: with first come, first served matching, episodes of an
    equal task drawn later (from π_c) but solved quickly fill R_j first."""
    teacher = SampleTracking(SUCCESS_SPACE, seed=0, samples_per_round=4, initial_rounds=2, rounds=1)
    envs = CurriculumVectorEnv([SuccessLengthEnv] * 8, teacher, seed=1)
    envs.reset(seed=1)
    returns = {}
    for _ in range(150):
        *_, term, trunc, infos = envs.step(np.zeros(8, dtype=np.int64))
        for i in np.flatnonzero(term | trunc):
            returns[int(infos["finished_episode_id"][i])] = float(infos["episode_return"][i])
    envs.close()
    assert len(teacher.rounds) >= 2
    n = 4
    for k, round_returns in enumerate(teacher.rounds):
        ids = teacher.sample_episodes[k * n : (k + 1) * n]
        assert sorted(round_returns) == sorted(returns[i] for i in ids)
    sampled = [r for round_returns in teacher.rounds for r in round_returns]
    assert 0.0 in sampled  # failed samples count: the R_j are not the quick successes' alone


def test_a_nan_return_is_refused_alone_and_the_other_episodes_reach_the_teacher():
    teacher = Recording(ECHO_SPACE, seed=0)
    envs = CurriculumVectorEnv([NaNReturnEnv] * 3, teacher, seed=0)
    envs.reset(seed=0)
    finished = refused = 0
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for _ in range(120):
            *_, term, trunc, infos = envs.step(np.zeros(3, dtype=np.int64))
            done = term | trunc
            finished += int(done.sum())
            refused += int(np.isnan(infos.get("episode_return", np.zeros(3))[done]).sum())
    envs.close()
    assert refused >= 2 and [w for w in caught if issubclass(w.category, RefusedEpisodeWarning)]
    assert len(teacher.observed) == finished - refused > 20
    assert all(e.episode_return == echo_return(e.task) for e in teacher.observed)
    assert envs.curriculum.episodes_refused == refused


def test_single_env_honours_a_level_seed_given_at_reset_and_refuses_a_bad_one():
    teacher = Recording(ECHO_SPACE, seed=0)
    env = CurriculumEnv(TaskEchoEnv(), teacher, seed=0)
    _, info = env.reset(options={"level_seed": 1234})
    assert info["level_seed"] == 1234
    done = False
    while not done:
        *_, term, trunc, info = env.step(0)
        done = term or trunc
    assert teacher.observed[-1].level_seed == 1234
    draws = env.curriculum.next_id
    for bad in (-5, "x", 2**70):
        with pytest.raises(InvalidTaskError, match="level_seed"):
            env.reset(options={"level_seed": bad})
    assert env.curriculum.next_id == draws and len(teacher.observed) == 1  # nothing changed


def test_resolve_teacher_takes_names_classes_and_instances_alike():
    by_name = resolve_teacher("ic", MULTIROOM_TASK_SPACE, seed=0)
    by_class = resolve_teacher(type(by_name), MULTIROOM_TASK_SPACE, seed=0)
    assert type(by_class) is type(by_name) and by_class.sample().tolist() == by_name.sample().tolist()
    assert resolve_teacher(by_name, MULTIROOM_TASK_SPACE) is by_name
    with pytest.raises(TypeError, match="teacher_kwargs must be a mapping"):
        resolve_teacher("dr", MULTIROOM_TASK_SPACE, teacher_kwargs=[1])


class CountingPipe:
    def __init__(self, pipe, sent):
        self.pipe, self.sent = pipe, sent

    def send(self, message):
        self.sent.append(message[0])
        self.pipe.send(message)

    def __getattr__(self, name):
        return getattr(self.pipe, name)


def test_async_slots_message_only_the_workers_they_start_or_step():
    """Starting one slot must not wait on every worker (gymnasium's masked reset sends all N)."""
    slots = VectorSlots([TaskEchoEnv] * 3, asynchronous=True)
    try:
        assert isinstance(slots, SlotVectorEnv)
        slots.start_slots(np.arange(3), np.array([[1.0], [2.0], [3.0]]), np.array([5, 6, 7]))
        sent = [[], [], []]
        slots.env.parent_pipes = [CountingPipe(p, s) for p, s in zip(slots.env.parent_pipes, sent)]
        obs, infos = slots.start_slots(np.array([1]), np.array([[4.0]]), np.array([9]))
        assert sent == [[], ["reset"], []] and infos["task"][1].tolist() == [4.0] and obs.shape == (1, 1)
        slots.step_slots(np.zeros(3, dtype=np.int64), active=np.array([True, False, True]))
        assert sent == [["step"], ["reset"], ["step"]]
    finally:
        slots.close()


def test_make_vec_runs_the_curriculum_over_a_domains_own_slot_env():
    register_domain("SlotEcho", "tests.toy_envs:TaskEchoEnv", vector_entry_point="tests.toy_envs:make_echo_slots")
    envs = gym.make_vec("CurriculumSlotEcho-v0", num_envs=3, teacher="dr", seed=0)
    try:
        assert isinstance(envs, CurriculumVectorEnv) and isinstance(envs.env, VectorSlots) and envs.num_envs == 3
        _, infos = envs.reset(seed=0)
        assert infos["task"].shape == (3, 1)
        for _ in range(10):
            envs.step(np.zeros(3, dtype=np.int64))
        assert envs.episodes_finished > 0
    finally:
        envs.close()


def test_every_registered_id_serializes_and_importing_loads_no_game_module():
    from curriculum_envs.env_ids import env_ids

    # the package's own ids (a test's register_domain may add ids with callable entry points)
    for env_id in env_ids():
        json.loads(gym.spec(env_id).to_json())
    code = "import sys, curriculum_envs\nprint(sorted(m for m in sys.modules if '.games' in m or 'bipedal' in m or 'multiroom' in m))"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]", done.stdout


def test_the_registration_data_names_every_game_and_zero_shot_env():
    from curriculum_envs import env_ids
    from curriculum_envs.bipedal import BIPEDAL_SOLVED_RETURN, MAX_EPISODE_STEPS, ZERO_SHOT_SUITE
    from curriculum_envs.procgen_suite.games import GAME_SPECS
    from curriculum_envs.procgen_suite.games.terminal_ids import TERMINAL_GAMES

    assert env_ids.PROCGEN_GAMES == tuple(GAME_SPECS) and env_ids.PROCGEN_TERMINAL_GAMES == TERMINAL_GAMES
    assert env_ids.BIPEDAL_ZERO_SHOT_IDS == {k: v.env_id for k, v in ZERO_SHOT_SUITE.items() if v.task is not None}
    assert (env_ids.BIPEDAL_MAX_EPISODE_STEPS, env_ids.BIPEDAL_SOLVED_RETURN) == (
        MAX_EPISODE_STEPS,
        BIPEDAL_SOLVED_RETURN,
    )
