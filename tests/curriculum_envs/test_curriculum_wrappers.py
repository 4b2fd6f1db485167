"""CurriculumVectorEnv / CurriculumEnv: attribution, autoreset modes, determinism, registration."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode

import curriculum_envs
from curriculum_envs.multiroom import MULTIROOM_TASK_SPACE
from curriculum_envs import CurriculumEnv, CurriculumVectorEnv, UnknownNameError
from curriculum_envs.registry import IndependentCurriculaWarning
from curriculum_envs.teachers import Episode, Teacher
from tests.toy_envs import ECHO_SPACE, TaskEchoEnv, echo_return

MODES = [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP, AutoresetMode.DISABLED]


class RecordingTeacher(Teacher):
    """Uniform tasks; remembers every observed episode (a real teacher, not a mock)."""

    name = "recording"

    def __init__(self, space, seed=None):
        super().__init__(space, seed=seed)
        self.observed: list[Episode] = []
        self.abandoned: list[np.ndarray] = []
        self.abandoned_seeds: list[int | None] = []

    def sample(self):
        return self.space.sample(self.rng)

    def observe(self, episode):
        super().observe(episode)
        self.observed.append(episode)

    def abandon(self, task, level_seed=None):
        self.abandoned.append(task)
        self.abandoned_seeds.append(level_seed)


def drive(envs, steps: int, seed: int = 0):
    """Random actions; resets masked sub-envs in DISABLED mode. Yields (infos, done) per step."""
    rng = np.random.default_rng(seed)
    disabled = envs.metadata["autoreset_mode"] == AutoresetMode.DISABLED
    for _ in range(steps):
        obs, rewards, term, trunc, infos = envs.step(envs.action_space.sample() * 0 + rng.integers(0, 2, envs.num_envs))
        done = term | trunc
        yield infos, done
        if disabled and done.any():
            envs.reset(options={"reset_mask": done})


@pytest.mark.parametrize("asynchronous", [False, True])
@pytest.mark.parametrize("mode", MODES)
def test_every_episode_is_attributed_to_the_task_it_played(mode, asynchronous):
    teacher = RecordingTeacher(ECHO_SPACE)
    envs = CurriculumVectorEnv([TaskEchoEnv] * 4, teacher, asynchronous=asynchronous, autoreset_mode=mode)
    envs.reset(seed=3)
    reported = []
    for infos, done in drive(envs, 60):
        for i in np.flatnonzero(done):
            reported.append((infos["episode_task"][i].copy(), infos["episode_return"][i], infos["episode_length"][i]))
        assert (infos.get("episode_length", np.zeros(4))[~done] == 0).all()
    envs.close()
    assert len(teacher.observed) == len(reported) >= 30
    for episode, (task, ret, length) in zip(teacher.observed, reported):
        # the return is 10·θ of the task really played: attribution is right
        assert episode.episode_return == pytest.approx(echo_return(episode.task))
        np.testing.assert_array_equal(episode.task, task)
        assert ret == pytest.approx(episode.episode_return)
        assert length == episode.length > 0
        assert episode.level_seed is not None
    tasks = {float(e.task[0]) for e in teacher.observed}
    assert len(tasks) >= 4  # many different tasks were really handed out


@pytest.mark.parametrize("mode", MODES)
def test_async_multiroom_attribution_matches_rooms_placed(mode):
    """Real MiniGrid in worker processes: the teacher hears each episode with the room count the
    sub-env actually built for it."""
    teacher = RecordingTeacher(MULTIROOM_TASK_SPACE)
    envs = gym.make_vec(
        "CurriculumMultiRoom-v0", num_envs=3, teacher=teacher, asynchronous=True, autoreset_mode=mode, max_steps=12
    )
    obs, infos = envs.reset(seed=0)
    rooms = infos["rooms"].astype(float).copy()
    rng = np.random.default_rng(0)
    finished = []
    for _ in range(70):
        obs, rew, term, trunc, infos = envs.step(rng.integers(0, 7, 3))
        done = term | trunc
        if mode == AutoresetMode.NEXT_STEP and "_rooms" in infos:
            rooms[infos["_rooms"] & ~done] = infos["rooms"][infos["_rooms"] & ~done]
        for i in np.flatnonzero(done):
            finished.append(rooms[i])
            assert infos["episode_task"][i][0] == rooms[i]
        if mode == AutoresetMode.SAME_STEP and done.any():
            rooms[done] = infos["rooms"][done]
        if mode == AutoresetMode.DISABLED and done.any():
            _, reset_infos = envs.reset(options={"reset_mask": done})
            rooms[done] = reset_infos["rooms"][done]
    envs.close()
    assert len(finished) >= 12
    assert [e.task[0] for e in teacher.observed] == finished


def _sequence(asynchronous: bool, mode: AutoresetMode, backend: str = "minigrid"):
    envs = gym.make_vec(
        "CurriculumMultiRoom-v0",
        num_envs=3,
        teacher="dr",
        asynchronous=asynchronous,
        autoreset_mode=mode,
        max_steps=10,
        **({} if asynchronous else {"backend": backend}),
    )
    envs.reset(seed=11)
    seq = []
    for infos, done in drive(envs, 40, seed=5):
        for i in np.flatnonzero(done):
            seq.append(
                (
                    i,
                    float(infos["episode_task"][i][0]),
                    float(infos["episode_return"][i]),
                    int(infos["level_seed"][i]) if mode != AutoresetMode.SAME_STEP else None,
                )
            )
    grids = envs.call("grid")
    envs.close()
    return seq, [g.encode().tobytes() for g in grids]


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.DISABLED])
def test_seeded_runs_are_deterministic_in_sync_and_async(mode):
    sync_a, grids_a = _sequence(False, mode)
    sync_b, grids_b = _sequence(False, mode)
    async_a, grids_c = _sequence(True, mode)
    assert len(sync_a) >= 9
    assert sync_a == sync_b == async_a
    assert grids_a == grids_b == grids_c  # the same levels, not only the same tasks


@pytest.mark.parametrize("mode", MODES)
def test_the_batched_default_plays_the_episodes_of_minigrid_envs(mode):
    """make_vec's default (the batched MultiRoom) and backend="minigrid" give the teacher the same
    episodes: slots, tasks, returns, level seeds, and the same levels left in every slot."""
    batched, grids_batched = _sequence(False, mode, backend="batched")
    minigrid, grids_minigrid = _sequence(False, mode, backend="minigrid")
    assert len(batched) >= 9
    assert batched == minigrid
    assert grids_batched == grids_minigrid


def test_make_vec_runs_multiroom_on_the_batched_env_unless_asked_otherwise():
    from curriculum_envs.multiroom_batched import BatchedMultiRoom

    default = gym.make_vec("CurriculumMultiRoom-v0", num_envs=2, teacher="dr")
    assert isinstance(default.env, BatchedMultiRoom)
    for kwargs in ({"backend": "minigrid"}, {"asynchronous": True}, {"max_episode_steps": 30}):
        envs = gym.make_vec("CurriculumMultiRoom-v0", num_envs=2, teacher="dr", **kwargs)
        assert not isinstance(envs.env, BatchedMultiRoom), kwargs
        envs.close()
    default.close()
    with pytest.raises(ValueError, match=r"backend must be one of 'batched', 'minigrid', got 'numpy'"):
        gym.make_vec("CurriculumMultiRoom-v0", num_envs=2, backend="numpy")
    with pytest.raises(ValueError, match=r"backend='batched'.*asynchronous=True does not apply.*backend='minigrid'"):
        gym.make_vec("CurriculumMultiRoom-v0", num_envs=2, backend="batched", asynchronous=True)


def test_disabled_mode_requires_reset_and_assigns_only_masked_envs():
    teacher = RecordingTeacher(ECHO_SPACE, seed=0)
    envs = CurriculumVectorEnv([TaskEchoEnv] * 3, teacher, autoreset_mode=AutoresetMode.DISABLED)
    _, infos = envs.reset(seed=0)
    before = infos["task"].copy()
    done = np.zeros(3, bool)
    while not done.any():
        *_, term, trunc, infos = envs.step(np.zeros(3, dtype=np.int64))
        done = term | trunc
    with pytest.raises(RuntimeError, match="reset_mask"):
        envs.step(np.zeros(3, dtype=np.int64))
    _, infos = envs.reset(options={"reset_mask": done})
    np.testing.assert_array_equal(infos["task"][~done], before[~done])
    sampled_for_reset = teacher.episodes_observed
    assert sampled_for_reset == int(done.sum())
    envs.close()


def test_full_reset_hands_unfinished_tasks_back():
    teacher = RecordingTeacher(ECHO_SPACE, seed=0)
    envs = CurriculumVectorEnv([TaskEchoEnv] * 2, teacher)
    _, infos = envs.reset(seed=0)
    running = infos["task"].copy()
    envs.reset()
    assert len(teacher.abandoned) == 2  # newest first: slot 1's task was drawn after slot 0's
    np.testing.assert_array_equal(np.stack(teacher.abandoned), running[::-1])
    assert teacher.abandoned_seeds == [int(s) for s in infos["level_seed"]][::-1]  # the levels they played
    assert teacher.observed == []  # cut-short episodes never reach observe()


def test_make_vec_builds_one_teacher_for_all_sub_envs():
    envs = gym.make_vec("CurriculumMultiRoom-v0", num_envs=4, teacher="incremental")
    assert isinstance(envs, CurriculumVectorEnv)
    assert envs.teacher.name == "incremental"
    obs, infos = envs.reset(seed=0)
    assert obs["image"].shape == (4, 7, 7, 3)
    np.testing.assert_array_equal(infos["task"], np.ones((4, 1)))
    envs.close()


def test_explicit_sync_vectorization_warns_about_independent_teachers():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("default")  # Python's own filter: one warning per code location
        envs = gym.make_vec("CurriculumMultiRoom-v0", num_envs=3, vectorization_mode="sync", teacher="dr")
    ours = [w for w in caught if issubclass(w.category, IndependentCurriculaWarning)]
    assert len(ours) == 1 and "independent teacher" in str(ours[0].message), [str(w.message) for w in caught]
    assert ours[0].filename == __file__, "the warning should point at the make_vec call"
    envs.close()


def test_vector_env_names_a_wrong_number_of_actions_or_scores():
    envs = gym.make_vec("CurriculumMultiRoom-v0", num_envs=2, teacher="dr")
    envs.reset(seed=0)
    with pytest.raises(ValueError, match="step got 3 actions for 2 sub-envs"):
        envs.step(np.zeros(3, dtype=np.int64))
    with pytest.raises(ValueError, match="report_scores got 2 episode ids and 1 scores"):
        envs.report_scores(np.array([0, 1]), np.array([0.1]))
    envs.close()


def test_teacher_instance_or_name_and_clear_errors():
    teacher = RecordingTeacher(MULTIROOM_TASK_SPACE)
    env = gym.make("CurriculumMultiRoom-v0", teacher=teacher)
    assert env.unwrapped is not None and env.get_wrapper_attr("teacher") is teacher
    with pytest.raises(UnknownNameError, match="unknown teacher 'curriculum_magic'.*curate"):
        gym.make("CurriculumMultiRoom-v0", teacher="curriculum_magic")
    with pytest.raises(TypeError, match="teacher 'curate' has no setting.*'samples_per_rund'.*samples_per_round"):
        gym.make("CurriculumMultiRoom-v0", teacher="curate", teacher_kwargs={"samples_per_rund": 8})
    with pytest.raises(gym.error.Error):
        gym.make("CurriculumNoSuchDomain-v0")
    with pytest.raises(TypeError, match="ParametricEnv"):
        CurriculumVectorEnv([lambda: gym.make("CartPole-v1")], "dr")


def test_single_env_reports_to_teacher_and_explicit_task_is_evaluation():
    teacher = RecordingTeacher(ECHO_SPACE, seed=1)
    env = CurriculumEnv(TaskEchoEnv(), teacher)
    for _ in range(5):
        _, info = env.reset()
        done = False
        while not done:
            *_, term, trunc, info = env.step(0)
            done = term or trunc
        assert info["episode_return"] == pytest.approx(echo_return(info["episode_task"]))
        assert info["episode_length"] == teacher.observed[-1].length > 0
    assert len(teacher.observed) == 5
    env.reset(options={"task": [5]})
    done = False
    while not done:
        *_, term, trunc, info = env.step(0)
        done = term or trunc
    assert len(teacher.observed) == 5  # evaluation episode kept away from the teacher
    np.testing.assert_array_equal(info["episode_task"], [5.0])


def test_parametric_multiroom_passes_gymnasium_env_checker():
    check_env(gym.make("ParametricMultiRoom-v0").unwrapped, skip_render_check=True)


@pytest.mark.filterwarnings("ignore:.*different from the unwrapped:UserWarning")
@pytest.mark.parametrize("teacher", ["curate", "incremental", "dr", "nc"])
def test_curriculum_multiroom_passes_gymnasium_env_checker(teacher):
    """check_env resets twice with the same seed and expects the same observation: a seeded reset
    re-seeds the curriculum, and CURATE re-offers the evaluation sample a reset cut short."""
    env = gym.make("CurriculumMultiRoom-v0", teacher=teacher)
    with warnings.catch_warnings():
        warnings.simplefilter("error", IndependentCurriculaWarning)
        check_env(env, skip_render_check=True)


class ReplayEveryOtherTeacher(RecordingTeacher):
    """Replays level 7 of task [2] every other episode; records learner scores."""

    name = "replay_every_other"

    def __init__(self, space, seed=None):
        super().__init__(space, seed=seed)
        self.count = 0
        self.scores: list[tuple[int, float]] = []

    def sample_level(self):
        self.count += 1
        if self.count % 2 == 0:
            return np.array([2.0]), 7
        return self.sample(), None

    def is_replay_level(self, level_seed):
        return level_seed == 7

    def observe_score(self, episode, score):
        self.scores.append((episode.episode_id, score))


@pytest.mark.parametrize("asynchronous", [False, True])
def test_replay_flags_and_learner_scores_reach_the_teacher(asynchronous):
    teacher = ReplayEveryOtherTeacher(ECHO_SPACE, seed=0)
    envs = CurriculumVectorEnv([TaskEchoEnv] * 2, teacher, asynchronous=asynchronous)
    _, infos = envs.reset(seed=0)
    finished_ids = []
    for infos, done in drive(envs, 30):
        replay = infos["replay"]
        # a replayed level is level 7 of task 2, and only those are flagged
        np.testing.assert_array_equal(replay, infos["level_seed"] == 7)
        for i in np.flatnonzero(done):
            finished_ids.append(int(infos["finished_episode_id"][i]))
    envs.close()
    assert any(teacher.is_replay_level(e.level_seed) for e in teacher.observed)
    assert len(set(finished_ids)) == len(finished_ids) == len(teacher.observed)
    # a bad score anywhere in the call: nothing is applied (the scores below still all match)
    with pytest.raises(ValueError, match="must be a finite number, got nan; no score was applied"):
        envs.report_scores(finished_ids[:2], [0.1, float("nan")])
    assert teacher.scores == []
    matched = envs.report_scores(finished_ids + [10**9], [0.5] * len(finished_ids) + [1.0])
    assert matched == len(finished_ids)  # the unknown id is ignored
    assert [i for i, _ in teacher.scores] == finished_ids


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_reset_with_a_seed_repeats_a_fresh_curate_teachers_tasks(mode):
    """reset(seed=0) again, or after reset(seed=1), gives a fresh env's tasks: the running tasks
    go back newest first, and a CURATE that has learned nothing redraws its round."""
    fresh = gym.make_vec("CurriculumMultiRoom-v0", num_envs=8, teacher="curate", autoreset_mode=mode)
    expected = fresh.reset(seed=0)[1]["task"]
    fresh.close()
    envs = gym.make_vec("CurriculumMultiRoom-v0", num_envs=8, teacher="curate", autoreset_mode=mode)
    for seed in (0, 0, 1, 0):
        tasks = envs.reset(seed=seed)[1]["task"]
        if seed == 0:
            np.testing.assert_array_equal(tasks, expected)
    assert len(np.unique(expected)) > 1, "the check needs tasks that differ between slots"
    envs.close()


def test_episode_replay_is_the_finished_episodes_flag_in_same_step_mode():
    envs = CurriculumVectorEnv(
        [TaskEchoEnv] * 4,
        teacher="robust_plr",
        teacher_kwargs={"buffer_size": 8, "replay_prob": 0.5},
        autoreset_mode=AutoresetMode.SAME_STEP,
        seed=0,
    )
    _, infos = envs.reset(seed=0)
    started = infos["replay"].copy()
    checked = differs = 0
    for _ in range(120):
        _, _, term, trunc, infos = envs.step(np.zeros(4, dtype=np.int64))
        done = term | trunc
        if done.any():
            np.testing.assert_array_equal(infos["episode_replay"][done], started[done])
            checked += int(done.sum())
            differs += int((infos["replay"][done] != started[done]).sum())
        started = np.where(done, infos["replay"], started)
    assert checked > 40 and differs > 0, (checked, differs)  # info["replay"] there is the next episode's
    envs.close()


@pytest.mark.parametrize("asynchronous", [False, True])
def test_a_bad_action_is_refused_before_any_sub_env_moves(asynchronous):
    """One bad action among good ones is named with its sub-env, nothing is stepped (in async mode
    no worker is sent it: one that raises ends, and every later call would fail), and the vector
    env goes on with the same tasks, levels and observations as one that never saw it."""
    kwargs = dict(num_envs=3, teacher="dr", max_episode_steps=5)  # episodes end: NEXT_STEP restarts are pending
    envs = gym.make_vec("CurriculumMultiRoom-v0", asynchronous=asynchronous, **kwargs)
    clean = gym.make_vec("CurriculumMultiRoom-v0", **kwargs)
    envs.reset(seed=0)
    clean.reset(seed=0)
    refused = [
        (np.array([2, 7, 1]), r"sub-env 1: action 7 is not an action of Discrete\(7\): expected one integer in 0\.\.6"),
        (np.array([[2, 1], [1, 1], [0, 0]]), r"sub-env 0: action array\(\[2, 1\]\) is not an action"),
        (np.array([1, 1, -3]), r"sub-env 2: action -3 is not an action"),
        ((1, 1), "step got 2 actions for 3 sub-envs; expected one per sub-env"),
        ((1, 1, 1, 1), "step got 4 actions for 3 sub-envs"),
        (2, "step got one action 2 for 3 sub-envs"),
    ]
    rng = np.random.default_rng(0)
    for step in range(14):
        bad, message = refused[step % len(refused)]
        with pytest.raises(curriculum_envs.InvalidActionError, match=message):
            envs.step(bad)
        actions = rng.integers(0, 3, size=3)
        (obs, rewards, terminated, truncated, infos), expected = envs.step(actions), clean.step(actions)
        np.testing.assert_array_equal(obs["image"], expected[0]["image"])
        np.testing.assert_array_equal(infos["task"], expected[4]["task"])
        np.testing.assert_array_equal(infos["level_seed"], expected[4]["level_seed"])
        np.testing.assert_array_equal(rewards, expected[1])
        np.testing.assert_array_equal(terminated, expected[2])
        np.testing.assert_array_equal(truncated, expected[3])
    assert envs.episodes_finished == clean.episodes_finished >= 6
    envs.close()
    clean.close()


def test_tuple_actions_get_the_batch_size_check_on_a_tuple_action_space():
    from gymnasium import spaces

    from curriculum_envs.actions import check_actions

    space = spaces.Tuple((spaces.Discrete(3), spaces.Box(-1, 1, (2,))))
    per_slot = check_actions(space, (np.array([0, 2]), np.zeros((2, 2))), 2)
    assert [int(a[0]) for a in per_slot] == [0, 2] and per_slot[1][1].shape == (2,)
    with pytest.raises(curriculum_envs.InvalidActionError, match="step got 3 actions for 2 sub-envs"):
        check_actions(space, (np.array([0, 2, 1]), np.zeros((2, 2))), 2)
    with pytest.raises(curriculum_envs.InvalidActionError, match="must be a tuple of 2 batches"):
        check_actions(space, np.array([0, 2]), 2)
