"""Procgen suite envs: registration, the native vector env's teacher contract, play, rewards.

What is checked here (the level-generation and codec properties live in
``test_procgen_levels.py`` / ``test_procgen_codec.py``):

* the four ids are registered; ``gymnasium.make`` / ``make_vec`` build the right envs in both
  distribution modes, with the task-space bounds of Tables 5-6;
* the native vector env reports the info keys of CurriculumVectorEnv and follows its Teacher
  interface (sample_level, is_replay_level, observe with episode ids, report_scores, abandon);
* a slot of the vector env plays a (θ, level seed) exactly like the single env does, and a
  teacher that pins a level seed gets the same level back;
* random play on every θ corner, θ = (0, 0) Leaper solved by walking up, terminal rewards,
  determinism by seed, the Fig. 10 render.
"""

from __future__ import annotations

import doctest
import importlib
import itertools

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

pytest.importorskip("procgen")

import curriculum_envs  # noqa: E402,F401  (registers the ids)
from curriculum_envs.procgen_suite import LEAPER, MAZE, codec, validation  # noqa: E402
from curriculum_envs.procgen_suite.games.leaper import vanilla_lane_counts  # noqa: E402
from curriculum_envs.procgen_suite.single import ParametricProcgenEnv  # noqa: E402
from curriculum_envs.procgen_suite.terminal import TerminalReward, TerminalRewardVector  # noqa: E402
from curriculum_envs.procgen_suite.vector import ProcgenCurriculumVectorEnv  # noqa: E402
from curriculum_envs.errors import InvalidTaskError  # noqa: E402
from curriculum_envs.teachers import Episode, Teacher  # noqa: E402

UP = 5  # Procgen's action combos: index 5 is ("UP",)
IDS = ["ParametricLeaper-v0", "CurriculumLeaper-v0", "ParametricMaze-v0", "CurriculumMaze-v0"]
BOUNDS = {("Leaper", "easy"): [3, 3], ("Leaper", "hard"): [5, 5], ("Maze", "easy"): [6], ("Maze", "hard"): [11]}


class RecordingTeacher(Teacher):
    """Uniform tasks, or one fixed task; optionally replays (task, level 7) every other episode.

    Records what it observes, what is abandoned and the learner scores it gets (a real teacher,
    not a mock)."""

    name = "recording"

    def __init__(self, space, seed=None, *, fixed=None, replay_every_other=False):
        super().__init__(space, seed=seed)
        self.fixed = None if fixed is None else space.validate(fixed)
        self.replay_every_other = replay_every_other
        self.count = 0
        self.observed: list[Episode] = []
        self.abandoned: list[np.ndarray] = []
        self.scores: list[tuple[int, float]] = []

    def sample(self):
        return self.fixed.copy() if self.fixed is not None else self.space.sample(self.rng)

    def sample_level(self):
        self.count += 1
        if self.replay_every_other and self.count % 2 == 0:
            return self.space.high.copy(), 7
        return self.sample(), None

    def is_replay_level(self, level_seed):
        return self.replay_every_other and level_seed == 7

    def observe(self, episode):
        super().observe(episode)
        self.observed.append(episode)

    def abandon(self, task, level_seed=None):
        self.abandoned.append(np.asarray(task).copy())

    def observe_score(self, episode, score):
        self.scores.append((episode.episode_id, score))


def _run(envs, steps, seed=0):
    """Random actions; yields (obs, rewards, terminated, truncated, infos) per step."""
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        yield envs.step(rng.integers(0, envs.single_action_space.n, size=envs.num_envs))


# ------------------------------------------------------------------------- registration
def test_ids_are_registered_and_listed():
    for env_id in IDS:
        assert env_id in gym.registry, env_id
        assert env_id in curriculum_envs.curriculum_ids()
    assert gym.registry["CurriculumLeaper-v0"].vector_entry_point.endswith("make_procgen_curriculum_vector_env")


@pytest.mark.parametrize("game, mode", list(BOUNDS))
def test_make_and_make_vec_in_both_modes(game, mode):
    env = gym.make(f"Curriculum{game}-v0", teacher="curate", distribution_mode=mode)
    space = env.unwrapped.metadata["task_space"]
    assert space.high.tolist() == BOUNDS[(game, mode)] and space.low.tolist() == [0] * space.dim
    assert env.observation_space == gym.spaces.Box(0, 255, (64, 64, 3), np.uint8)
    assert env.action_space == gym.spaces.Discrete(15)
    obs, info = env.reset(seed=0)
    assert obs.shape == (64, 64, 3) and obs.dtype == np.uint8
    assert np.array_equal(info["measured_task"], info["task"]) and info["level_seed"] >= 0
    assert {"episode_id", "replay"} <= set(info)
    for _ in range(5):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert "prev_level_complete" in info
        if terminated or truncated:  # a size-0 maze can be solved in a few random steps
            assert info["episode_task"].tolist() == info["task"].tolist()
            break
    env.close()

    envs = gym.make_vec(f"Curriculum{game}-v0", num_envs=8, teacher="curate", distribution_mode=mode, seed=0)
    assert isinstance(envs, ProcgenCurriculumVectorEnv)
    assert envs.num_envs == 8 and envs.observation_space.shape == (8, 64, 64, 3)
    assert envs.task_space.high.tolist() == BOUNDS[(game, mode)]
    assert envs.teacher.name == "curate"
    obs, infos = envs.reset(seed=0)
    assert obs.shape == (8, 64, 64, 3)
    np.testing.assert_array_equal(infos["measured_task"], infos["task"])
    envs.close()


@pytest.mark.parametrize("env_id", ["ParametricLeaper-v0", "ParametricMaze-v0"])
def test_parametric_envs_pass_gymnasium_env_checker(env_id):
    from gymnasium.utils.env_checker import check_env

    env = gym.make(env_id)
    check_env(env.unwrapped, skip_render_check=True)  # seeded resets must repeat the same level
    env.close()


def test_bad_arguments_raise_clear_errors():
    with pytest.raises(ValueError, match="no task space for distribution_mode='extreme'"):
        gym.make("ParametricLeaper-v0", distribution_mode="extreme")
    with pytest.raises(TypeError, match="num_levels"):
        gym.make_vec("CurriculumMaze-v0", num_envs=2, teacher="dr", num_levels=10)
    with pytest.raises(ValueError, match="NEXT_STEP|SAME_STEP"):
        ProcgenCurriculumVectorEnv("Maze", 2, "dr", autoreset_mode=AutoresetMode.NEXT_STEP)
    with pytest.raises(ValueError, match="unknown Procgen curriculum game"):
        ProcgenCurriculumVectorEnv("Pong", 2, "dr")
    with pytest.raises(ValueError, match=r"num_envs=10000000 would need about 9766 GiB for Procgen's slots"):
        gym.make_vec("CurriculumMaze-v0", num_envs=10**7, teacher="dr")  # no longer killed by the kernel
    single = gym.make("ParametricMaze-v0")
    with pytest.raises(InvalidTaskError, match=r"unknown reset options \['taks'\]"):
        single.reset(options={"taks": [2]})  # a typo must not silently play θ_t
    single.reset(seed=0)
    for action in (-1, 15):  # Procgen would read −1 as "force a reset"
        with pytest.raises(ValueError, match=f"action {action} is outside Procgen's 15 actions"):
            single.step(action)
    single.close()
    envs = ProcgenCurriculumVectorEnv("Maze", 2, "dr", seed=0)
    envs.reset(seed=0)
    with pytest.raises(ValueError, match="step got 3 actions for 2 slots"):
        envs.step(np.zeros(3, dtype=np.int64))
    with pytest.raises(ValueError, match="action -1 is outside Procgen's 15 actions"):
        envs.step(np.array([0, -1]))
    envs.step(np.array([0, 14]))
    envs.step(np.array([1.0, 2.0]))  # whole numbers of a float dtype are actions too
    with pytest.raises(ValueError, match=r"action 1.7 is not a whole number"):
        envs.step(np.array([1.7, 0.2]))  # Procgen would silently play 1 and 0
    with pytest.raises(TypeError, match="Procgen actions are integers"):
        envs.step(np.array(["up", "up"]))
    with pytest.raises(ValueError, match="reset seed must be a non-negative integer"):
        envs.reset(seed=-1)
    envs.close()
    for step in (lambda: envs.step(np.zeros(2, dtype=np.int64)), lambda: envs.reset()):
        with pytest.raises(RuntimeError, match=r"ProcgenCurriculumVectorEnv\(Maze-easy.*is closed"):
            step()
    with pytest.raises(TypeError, match=r"Procgen options are True or False, got \{'use_backgrounds': 'yes'\}"):
        ProcgenCurriculumVectorEnv("Maze", 2, "dr", use_backgrounds="yes")
    with pytest.raises(
        ValueError, match=r"CurriculumMaze-v0: asynchronous=True does not apply.*Procgen's own C\+\+ threads"
    ):
        gym.make_vec("CurriculumMaze-v0", num_envs=2, teacher="dr", asynchronous=True)

    single = gym.make("ParametricMaze-v0")
    single.reset(seed=0)
    with pytest.raises(ValueError, match="step got 2 actions for 1 slot;"):
        single.step(np.array([1, 2]))
    with pytest.raises(ValueError, match="action 2.7 is not a whole number"):
        single.step(2.7)
    single.step(np.int64(3))
    single.close()
    with pytest.raises(RuntimeError, match=r"ParametricProcgenEnv\(Maze\) is closed"):
        single.unwrapped.step(0)
    with pytest.raises(RuntimeError, match="is closed"):
        single.unwrapped.reset()


def test_gymnasiums_own_vectorization_of_a_procgen_id_warns_with_the_native_fix():
    from curriculum_envs.registry import IndependentCurriculaWarning

    with pytest.warns(IndependentCurriculaWarning, match="one native Procgen env then steps all N slots"):
        envs = gym.make_vec("CurriculumMaze-v0", num_envs=2, teacher="dr", vectorization_mode="sync")
    envs.close()


# ------------------------------------------------------------ the teacher contract
def _info_keys_of_curriculum_vector_env() -> tuple[set[str], set[str]]:
    """The info keys CurriculumVectorEnv (SAME_STEP) reports on ordinary and on finishing steps."""
    envs = gym.make_vec("CurriculumMultiRoom-v0", num_envs=2, teacher="dr", autoreset_mode=AutoresetMode.SAME_STEP)
    _, infos = envs.reset(seed=0)
    every, finishing = set(infos), set()
    for _, _, term, trunc, infos in _run(envs, 400):
        if (term | trunc).any():
            finishing = set(infos)
            break
    envs.close()
    assert finishing, "MultiRoom episodes (80 steps) should finish within 400 steps"
    # MultiRoom's own info entries (e.g. "rooms") are not part of the wrapper's contract
    single = gym.make("ParametricMultiRoom-v0")
    own = set(single.reset(seed=0)[1]) | set(single.step(0)[4])
    single.close()
    own -= {"task", "level_seed"}
    own |= {f"_{key}" for key in own}
    return every - own, finishing - own


def test_native_vector_env_reports_the_info_keys_of_curriculum_vector_env():
    every, finishing = _info_keys_of_curriculum_vector_env()
    envs = ProcgenCurriculumVectorEnv("Leaper", 8, "dr", seed=0)
    _, infos = envs.reset(seed=0)
    assert every <= set(infos), every - set(infos)
    for _, _, term, trunc, infos in _run(envs, 400):
        if (term | trunc).any():
            # Procgen never shows an episode's last frame: no final_obs (documented), the rest matches
            assert finishing - {"final_obs", "_final_obs"} <= set(infos), finishing - set(infos)
            final = infos["final_info"]
            done = term | trunc
            np.testing.assert_array_equal(final["_task"], done)
            np.testing.assert_array_equal(final["task"][done], infos["episode_task"][done])
            np.testing.assert_array_equal(final["episode_id"][done], infos["finished_episode_id"][done])
            break
    else:
        pytest.fail("no Leaper episode finished in 400 random steps of 8 slots")
    envs.close()


def test_every_episode_reaches_the_teacher_with_its_task_and_level():
    teacher = RecordingTeacher(LEAPER.task_space("easy"), seed=0)
    envs = ProcgenCurriculumVectorEnv("Leaper", 6, teacher, seed=0)
    _, infos = envs.reset(seed=0)
    task, seed, ids = infos["task"].copy(), infos["level_seed"].copy(), infos["episode_id"].copy()
    returns = np.zeros(6)
    finished = []
    for _, rewards, term, trunc, infos in _run(envs, 600):
        returns += rewards
        for i in np.flatnonzero(term | trunc):
            finished.append((task[i].tolist(), int(seed[i]), int(ids[i]), returns[i]))
            assert infos["episode_task"][i].tolist() == task[i].tolist()
            assert infos["episode_level_seed"][i] == seed[i]
            assert infos["finished_episode_id"][i] == ids[i]
            assert infos["episode_return"][i] == returns[i]
            returns[i] = 0.0
        np.testing.assert_array_equal(infos["measured_task"], infos["task"])
        task, seed, ids = infos["task"].copy(), infos["level_seed"].copy(), infos["episode_id"].copy()
    assert len(finished) >= 10
    observed = [(e.task.tolist(), e.level_seed, e.episode_id, e.episode_return) for e in teacher.observed]
    assert observed == finished
    assert len({e.episode_id for e in teacher.observed}) == len(teacher.observed)
    assert envs.episodes_finished == len(finished)
    # a full reset hands the running episodes (and the prefetched levels) back
    abandoned_before = len(teacher.abandoned)
    envs.reset(seed=1)
    assert len(teacher.abandoned) - abandoned_before >= 6
    envs.close()


def test_replayed_levels_are_flagged_scored_and_identical():
    """A teacher pinning (θ, level 7) gets the same level every time; replay and scores flow."""
    space = LEAPER.task_space("easy")
    teacher = RecordingTeacher(space, seed=0, replay_every_other=True)
    envs = ProcgenCurriculumVectorEnv("Leaper", 4, teacher, seed=0, prefetch=1)
    obs, infos = envs.reset(seed=0)
    first_frames = {}  # (θ, seed) -> first observation of that level
    finished_ids = []

    def record(obs, infos, starting):
        for i in np.flatnonzero(starting):
            key = (tuple(infos["task"][i]), int(infos["level_seed"][i]))
            if key in first_frames:
                assert np.array_equal(first_frames[key], obs[i]), f"level {key} changed between visits"
            first_frames[key] = obs[i].copy()

    record(obs, infos, np.ones(4, bool))
    np.testing.assert_array_equal(infos["replay"], infos["level_seed"] == 7)
    for obs, _, term, trunc, infos in _run(envs, 500):
        done = term | trunc
        np.testing.assert_array_equal(infos["replay"], infos["level_seed"] == 7)
        finished_ids += [int(infos["finished_episode_id"][i]) for i in np.flatnonzero(done)]
        record(obs, infos, done)
    envs.close()
    replays = [e for e in teacher.observed if e.level_seed == 7]
    assert len(replays) >= 2, "the pinned level should have been played several times"
    assert len(set(finished_ids)) == len(finished_ids) == len(teacher.observed)
    # a bad score anywhere in the call: nothing is applied (the scores below still all match)
    with pytest.raises(ValueError, match="must be a finite number, got nan; no score was applied"):
        envs.report_scores(finished_ids[:2], [0.1, float("nan")])
    assert teacher.scores == []
    matched = envs.report_scores(finished_ids + [10**9], [0.5] * len(finished_ids) + [1.0])
    assert matched == len(finished_ids)
    assert [i for i, _ in teacher.scores] == finished_ids


@pytest.mark.parametrize("game", ["Leaper", "Maze"])
def test_robust_plr_replays_give_the_same_levels(game):
    """The real Robust PLR teacher: every (θ, level seed) it replays starts from the same frame
    (Leaper's fresh levels come from the slots' own resets, its replays from the generator)."""
    envs = gym.make_vec(f"Curriculum{game}-v0", num_envs=4, teacher="robust_plr", seed=0,
                        teacher_kwargs={"replay_prob": 0.9, "buffer_size": 4, "score_function": "maxmc"})  # fmt: skip
    obs, infos = envs.reset(seed=0)
    frames: dict[tuple, np.ndarray] = {}
    revisits = 0
    starting = np.ones(4, bool)
    for obs_infos in itertools.chain([(obs, None, None, None, infos)], _run(envs, 1000)):
        obs, _, term, trunc, infos = obs_infos
        if term is not None:
            starting = term | trunc
        for i in np.flatnonzero(starting):
            key = (tuple(infos["task"][i]), int(infos["level_seed"][i]))
            if key in frames:
                revisits += 1
                assert np.array_equal(frames[key], obs[i]), f"level {key} changed between visits"
            frames[key] = obs[i].copy()
    envs.close()
    assert revisits >= 1, "Robust PLR should have replayed at least one level"


def test_vector_slot_plays_a_level_exactly_like_the_single_env():
    space = LEAPER.task_space("easy")
    teacher = RecordingTeacher(space, seed=0, fixed=[2, 1])
    envs = ProcgenCurriculumVectorEnv("Leaper", 3, teacher, seed=4, num_threads=0)
    obs, infos = envs.reset(seed=4)
    single = ParametricProcgenEnv("Leaper")
    rng = np.random.default_rng(0)
    for slot in range(3):
        first, info = single.reset(options={"task": [2, 1], "level_seed": int(infos["level_seed"][slot])})
        assert np.array_equal(first, obs[slot])
    one, _ = single.reset(options={"task": [2, 1], "level_seed": int(infos["level_seed"][0])})
    compared = 0
    for step in range(80):  # mostly waiting at the start (cars keep moving), some random moves
        actions = rng.integers(0, 15, size=3) if step % 4 == 0 else np.full(3, 4)
        vobs, vrew, vterm, vtrunc, vinfos = envs.step(actions)
        sobs, srew, sterm, strunc, _ = single.step(actions[0])
        assert vrew[0] == srew and vterm[0] == sterm and vtrunc[0] == strunc
        if sterm or strunc:
            break
        assert np.array_equal(vobs[0], sobs), f"frame {step} differs"
        compared += 1
    assert compared >= 20
    single.close()
    envs.close()


def test_fresh_levels_from_slot_resets_are_the_generators_levels():
    """With adopt_resets a fresh level is built from the vanilla level Procgen reset the slot
    to; it must be the generator's level of the same (θ, level seed), frame for frame, and the
    slots must get distinct seeds."""
    space = LEAPER.task_space("hard")
    envs = ProcgenCurriculumVectorEnv("Leaper", 6, RecordingTeacher(space, seed=2), distribution_mode="hard", seed=2)
    assert envs.adopt_resets
    single = ParametricProcgenEnv("Leaper", "hard")
    envs.reset(seed=2)
    seen, checked = set(), 0
    for obs, _, term, trunc, infos in _run(envs, 400, seed=2):
        for i in np.flatnonzero(term | trunc):
            key = (tuple(infos["task"][i]), int(infos["level_seed"][i]))
            assert key[1] not in {k[1] for k in seen}, "a fresh level seed came back"
            seen.add(key)
            state = codec.decode(envs.env.get_state()[i])  # built on its level seed's lane-free base
            assert state.header.current_level_seed == envs.generator.base_seed(key[1])
            next_reset = state.header.level_seed_low  # where Procgen will reset the slot next
            assert state.header.level_seed_high == next_reset + 1
            assert next_reset == envs.generator.base_seed(int(envs._reset_level_seeds[i]))
            assert vanilla_lane_counts(next_reset, "hard") == (0, 0)
            if checked < 6:
                first, info = single.reset(options={"task": list(key[0]), "level_seed": key[1]})
                assert np.array_equal(first, obs[i]), f"level {key} differs from the generator's"
                checked += 1
    assert checked == 6 and len(seen) >= 10
    assert envs.generator.jumps < 6 + len(seen) // 2, "fresh levels should not need seed jumps"
    single.close()
    envs.close()


def test_robust_plrs_new_levels_take_the_resets_seeds_and_need_no_seed_jump():
    """Robust PLR pins a seed on every new level; the env offers it the seed a slot's natural
    reset already went to (Teacher.offer_fresh_seed), so its new Leaper levels are edits of
    those resets too: no seed jump after the reset, and each is the generator's level."""
    envs = ProcgenCurriculumVectorEnv("Leaper", 8, "robust_plr", seed=5)
    single = ParametricProcgenEnv("Leaper")
    envs.reset(seed=5)
    jumps = envs.generator.jumps
    finished, checked = 0, 0
    for obs, _, term, trunc, infos in _run(envs, 400, seed=5):
        for i in np.flatnonzero(term | trunc):
            finished += 1
            if checked < 4:
                first, _ = single.reset(
                    options={"task": infos["task"][i].tolist(), "level_seed": int(infos["level_seed"][i])}
                )
                assert np.array_equal(first, obs[i]), "a PLR level built from a reset differs from the generator's"
                checked += 1
    assert finished >= 20 and checked == 4
    assert envs.teacher.describe()["new_levels"] >= finished
    assert envs.generator.jumps == jumps, "PLR's new levels should be edits of the slots' resets"
    single.close()
    envs.close()


def test_fresh_levels_are_edited_while_procgen_steps():
    """A finished slot gets a level already built from an earlier slot's reset (its own reset
    becomes the spare for the next one), so the edit is off the step's critical path; the levels
    are still the generator's, and a burst of more ends than queued levels falls back to the
    slots' own resets."""
    space = LEAPER.task_space("easy")
    envs = ProcgenCurriculumVectorEnv("Leaper", 16, RecordingTeacher(space, seed=3), seed=3, prefetch=1)
    single = ParametricProcgenEnv("Leaper")
    jumps_before = envs.generator.jumps
    envs.reset(seed=3)
    jumps_after_reset = envs.generator.jumps
    assert jumps_after_reset - jumps_before == 16 + 1, "a full reset jumps for every slot and the queued levels"
    loaded, ahead, checked = envs.levels_loaded, envs.levels_built_ahead, 0
    most_ends = 0
    for obs, _, term, trunc, infos in _run(envs, 500, seed=3):
        ended = np.flatnonzero(term | trunc)
        most_ends = max(most_ends, len(ended))
        assert len(envs._spare_resets) <= envs.prefetch
        for i in ended[:1]:
            if checked < 5:
                first, _ = single.reset(
                    options={"task": infos["task"][i].tolist(), "level_seed": int(infos["level_seed"][i])}
                )
                assert np.array_equal(first, obs[i]), "a level edited from a spare reset differs from the generator's"
                checked += 1
    fresh, built_ahead = envs.levels_loaded - loaded, envs.levels_built_ahead - ahead
    assert fresh >= 40 and checked == 5
    assert envs.generator.jumps == jumps_after_reset, "fresh levels should need no seed jump"
    assert most_ends > envs.prefetch, "the run should include a burst of ends (the fallback path)"
    assert 0.6 * fresh <= built_ahead < fresh, (built_ahead, fresh)
    single.close()
    envs.close()


def test_discarded_resets_of_seed_conditioned_slots_go_to_the_easiest_level():
    """A Maze slot's natural reset is overwritten by the next level's set_state, so Procgen is
    pointed at θ_e's level for it (the cheapest to build); the slots still play their own levels."""
    space = MAZE.task_space("easy")
    envs = ProcgenCurriculumVectorEnv("Maze", 8, RecordingTeacher(space, seed=4), seed=4)
    assert not envs.adopt_resets
    cheap = envs.generator.make(space.low, 0).procgen_seed
    assert envs._discarded_reset_seed == cheap
    assert MAZE.measure(envs.generator.jumper.vanilla(cheap)).tolist() == space.low.tolist()
    single = ParametricProcgenEnv("Maze")
    envs.reset(seed=4)
    ends, checked = 0, 0
    for obs, _, term, trunc, infos in _run(envs, 400, seed=4):
        for i in np.flatnonzero(term | trunc):
            ends += 1
            state = codec.decode(envs.env.get_state()[i])
            assert (state.header.level_seed_low, state.header.level_seed_high) == (cheap, cheap + 1)
            assert MAZE.measure(state).tolist() == infos["task"][i].tolist(), "the slot kept the discarded reset"
            if checked < 4:
                first, _ = single.reset(
                    options={"task": infos["task"][i].tolist(), "level_seed": int(infos["level_seed"][i])}
                )
                assert np.array_equal(first, obs[i])
                checked += 1
    assert ends >= 4 and checked == 4
    leaper = ProcgenCurriculumVectorEnv("Leaper", 2, "dr", seed=0)
    assert leaper.adopt_resets and leaper._discarded_reset_seed is None, "adopted resets keep distinct seeds"
    leaper.close()
    single.close()
    envs.close()


def test_disabled_autoreset_holds_finished_slots_until_masked_reset():
    envs = ProcgenCurriculumVectorEnv("Leaper", 4, "dr", seed=0, autoreset_mode=AutoresetMode.DISABLED)
    envs.reset(seed=0)
    for _, _, term, trunc, infos in _run(envs, 600):
        done = term | trunc
        if done.any():
            break
    with pytest.raises(RuntimeError, match="reset_mask"):
        envs.step(np.zeros(4, dtype=np.int64))
    before = infos["episode_id"].copy()
    _, infos = envs.reset(options={"reset_mask": done})
    assert np.all(infos["episode_id"][done] > before.max()) and np.array_equal(
        infos["episode_id"][~done], before[~done]
    )
    envs.step(np.zeros(4, dtype=np.int64))
    envs.close()


# ------------------------------------------------------------------------------ play
def _corners(space):
    return [list(c) for c in itertools.product(*[(a.low, a.high) for a in space.axes])]


@pytest.mark.parametrize("game, mode", list(BOUNDS))
def test_random_play_on_every_corner(game, mode):
    """≥ 2000 random steps per θ corner; every slot stays a valid state of the requested θ."""
    from curriculum_envs.procgen_suite.vector import resolve_spec

    spec = resolve_spec(game)
    space = spec.task_space(mode)
    for corner in _corners(space):
        teacher = RecordingTeacher(space, seed=0, fixed=corner)
        envs = ProcgenCurriculumVectorEnv(game, 8, teacher, distribution_mode=mode, seed=1)
        envs.reset(seed=1)
        finished = 0
        for step, (obs, rewards, term, trunc, infos) in enumerate(_run(envs, 260, seed=step_seed(corner))):
            assert obs.shape == (8, 64, 64, 3) and obs.dtype == np.uint8
            assert set(np.unique(rewards)) <= {0.0, 10.0}
            np.testing.assert_array_equal(infos["measured_task"], np.tile(corner, (8, 1)))
            finished += int((term | trunc).sum())
            if step % 65 == 64:  # the game's own evolution of our edited levels stays valid
                for raw in envs.env.get_state():
                    state = validation.validate(codec.decode(raw), game=spec.game)
                    if game == "Leaper":
                        assert spec.measure(state).tolist() == corner
        assert finished == len(teacher.observed)
        envs.close()


def step_seed(corner) -> int:
    return int(sum(v * 7**k for k, v in enumerate(corner)))


@pytest.mark.parametrize("mode", ["easy", "hard"])
def test_leaper_without_lanes_is_solved_by_walking_up(mode):
    env = gym.make("ParametricLeaper-v0", distribution_mode=mode)

    def success_rate(task, seeds=range(20)):
        solved = 0
        for seed in seeds:
            env.reset(options={"task": task, "level_seed": seed})
            for _ in range(500):
                _, reward, terminated, truncated, info = env.step(UP)
                if terminated or truncated:
                    solved += int(info["prev_level_complete"] and reward == 10.0)
                    break
        return solved / len(seeds)

    easy_rate = success_rate([0, 0])
    assert easy_rate >= 0.95, f"walking up solved only {easy_rate:.0%} of θ=(0,0) levels"
    hardest = success_rate(env.unwrapped.task_space.high.tolist())
    assert hardest < easy_rate, "lanes should make walking up fail sometimes"
    env.close()


# -------------------------------------------------------------------- terminal rewards
class RawProcgen(gym.Env):
    """A bare ``num=1`` Procgen env as a gymnasium env reporting ``prev_level_complete``."""

    observation_space = gym.spaces.Box(0, 255, (64, 64, 3), np.uint8)
    action_space = gym.spaces.Discrete(15)

    def __init__(self, game: str) -> None:
        from procgen import ProcgenGym3Env

        self.env = ProcgenGym3Env(
            num=1, env_name=game, distribution_mode="easy", start_level=0, num_levels=1, num_threads=0
        )

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return self.env.observe()[1]["rgb"][0], {"prev_level_complete": False}

    def step(self, action):
        self.env.act(np.array([action], dtype=np.int32))
        reward, obs, first = self.env.observe()
        complete = bool(self.env.get_info()[0]["prev_level_complete"])
        return obs["rgb"][0], float(reward[0]), bool(first[0]), False, {"prev_level_complete": complete}


def test_terminal_reward_pays_only_the_completion_bonus_on_the_done_step():
    # BigFish pays +1 per fish eaten: dense rewards that terminal mode must remove.
    env = TerminalReward(RawProcgen("bigfish"))
    env.reset()
    rng = np.random.default_rng(0)
    dense_seen = False
    for _ in range(3000):
        _, reward, terminated, truncated, info = env.step(int(rng.integers(0, 15)))
        done = terminated or truncated
        dense_seen |= 0 < info["dense_reward"] < 10
        expected = 10.0 if (done and info["prev_level_complete"]) else 0.0
        assert reward == expected, (reward, info)
    assert dense_seen, "random BigFish play should eat some fish"
    cartpole = TerminalReward(gym.make("CartPole-v1"))
    cartpole.reset(seed=0)
    with pytest.raises(KeyError, match="prev_level_complete"):
        cartpole.step(0)

    # Leaper θ = (0, 0), walking up: the bonus arrives exactly once per episode, on its last step.
    leaper = TerminalReward(gym.make("ParametricLeaper-v0"))
    for seed in range(3):
        leaper.reset(options={"task": [0, 0], "level_seed": seed})
        rewards = []
        while True:
            _, reward, terminated, truncated, info = leaper.step(UP)
            rewards.append(reward)
            if terminated or truncated:
                break
        assert rewards[-1] == 10.0 and sum(rewards) == 10.0 and info["prev_level_complete"]
    leaper.close()


def test_terminal_mode_of_the_vector_env_and_its_wrapper_agree():
    space = LEAPER.task_space("easy")
    envs = ProcgenCurriculumVectorEnv("Leaper", 2, RecordingTeacher(space, fixed=[0, 0]), seed=0, terminal_reward=True)
    # the wrapper over plain Parametric envs (no teacher), on the same task and level seeds
    plain = TerminalRewardVector(gym.vector.SyncVectorEnv([lambda: gym.make("ParametricLeaper-v0")] * 2))
    _, infos = envs.reset(seed=0)
    plain.reset(options={"task": [0, 0], "level_seed": int(infos["level_seed"][0])})
    completed, first_episode = 0, True
    for _ in range(60):
        _, r1, t1, u1, i1 = envs.step(np.full(2, UP))
        _, r2, t2, u2, i2 = plain.step(np.full(2, UP))
        for rewards, done, info in ((r1, t1 | u1, i1), (r2, t2 | u2, i2)):
            np.testing.assert_array_equal(rewards, np.where(done & info["prev_level_complete"], 10.0, 0.0))
        if first_episode:  # slot 0 starts the same level in both (later levels differ)
            assert (r1[0], t1[0] | u1[0]) == (r2[0], t2[0] | u2[0])
            first_episode = not (t1[0] | u1[0])
        completed += int((r1 == 10).sum())
    assert not first_episode
    assert completed >= 4
    assert all(e.episode_return in (0.0, 10.0) for e in envs.teacher.observed)
    envs.close()
    plain.close()


def test_terminal_wrappers_refuse_a_curriculum_env_and_name_the_fix():
    """Under the wrapper the agent would see terminal rewards while the teacher learned from dense
    returns: the two would optimise different objectives without a word."""
    vector = gym.make_vec("CurriculumLeaper-v0", num_envs=2, teacher="dr", seed=0)
    with pytest.raises(ValueError, match=r"terminal_reward=True"):
        TerminalRewardVector(vector)
    vector.close()
    single = gym.make("CurriculumBigFish-v0", teacher="dr")
    with pytest.raises(ValueError, match=r"CurriculumBigFish-v0 \(domain_randomization\).*Terminal-v0"):
        TerminalReward(single)
    single.close()
    terminal = gym.make("CurriculumBigFishTerminal-v0", teacher="dr")  # the rule under the teacher: fine
    terminal.reset(seed=0)
    terminal.close()


# ------------------------------------------------------------------------ determinism
def test_same_seed_gives_the_same_tasks_levels_and_frames():
    def trajectory(warm_up=0, teacher="curate"):
        envs = gym.make_vec("CurriculumLeaper-v0", num_envs=4, teacher=teacher, seed=3)
        if warm_up:
            envs.reset(seed=11)
            for _ in _run(envs, warm_up, seed=11):
                pass
        obs, infos = envs.reset(seed=3)
        frames, tasks, seeds = [obs.copy()], [infos["task"].copy()], [infos["level_seed"].copy()]
        for obs, rewards, _, _, infos in _run(envs, 200, seed=3):
            frames.append(obs.copy())
            tasks.append(infos["task"].copy())
            seeds.append(infos["level_seed"].copy())
        states = envs.env.get_state()
        envs.close()
        return np.stack(frames), np.stack(tasks), np.stack(seeds), states

    a, b = trajectory(), trajectory()
    assert np.array_equal(a[1], b[1]) and np.array_equal(a[2], b[2])
    assert np.array_equal(a[0], b[0])
    assert a[3] == b[3], "the slots' Procgen states differ between two runs with one seed"
    assert len(np.unique(a[2])) > 4, "levels should change as episodes finish"
    # an env used before: reset(seed=3) restarts the levels and frames (a stateless teacher, since
    # a reseed does not make a learning teacher such as CURATE forget what it learned)
    c, d = trajectory(teacher="dr"), trajectory(warm_up=150, teacher="dr")
    assert np.array_equal(c[1], d[1]) and np.array_equal(c[2], d[2]) and np.array_equal(c[0], d[0])


# --------------------------------------------------------------------------- render
def test_fig10_leaper_grid_renders_to_a_png(tmp_path):
    from PIL import Image

    from curriculum_envs.procgen_suite.render_levels import main, render_level_grid

    frames, thetas = render_level_grid("Leaper", hires=False)
    assert frames.shape == (4, 4, 64, 64, 3) and thetas == list(itertools.product(range(4), range(4)))
    flat = frames.reshape(16, -1)
    assert len({row.tobytes() for row in flat}) == 16, "every θ should look different"
    out = tmp_path / "leaper.png"
    assert main(["--small", "--out", str(out)]) == 0
    image = np.asarray(Image.open(out).convert("RGB"))
    assert image.shape[0] > 300 and image.shape[1] > 300
    assert image.std() > 20, "the figure should not be blank"


def test_render_levels_max_is_the_largest_value_drawn_not_a_count_above_low():
    """StarPilot's axes start at 1: --max 3 draws the values 1 … 3 (the help's "largest value")."""
    from curriculum_envs.procgen_suite.render_levels import render_level_grid

    frames, thetas = render_level_grid("StarPilot", hires=False, max_value=3)
    assert frames.shape[:2] == (3, 3) and thetas == list(itertools.product(range(1, 4), range(1, 4)))
    frames, thetas = render_level_grid("StarPilot", hires=False, max_value=0)  # below low: low alone
    assert thetas == [(1, 1)]


# --------------------------------------------------------------------------- doctests
@pytest.mark.parametrize(
    "module", ["levels", "vector", "single", "terminal", "registry", "hooks", "games.fruitbot_terminal"]
)
def test_docstring_examples_run(module):
    mod = importlib.import_module(f"curriculum_envs.procgen_suite.{module}")
    result = doctest.testmod(mod, optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0


def test_every_game_declares_table_2_teacher_defaults():
    """CURATE's Procgen column of Table 2 and Robust PLR's Procgen settings on every suite space."""
    from curriculum_envs.procgen_suite.games import GAME_SPECS
    from curriculum_envs.teachers import make_teacher

    for spec in GAME_SPECS.values():
        for mode, space in spec.task_spaces.items():
            curate = space.teacher_defaults["curate"]
            assert (curate["samples_per_round"], curate["sync_frames"]) == (16, 4194304), (spec.name, mode)
            plr = make_teacher("robust_plr", space, seed=0)
            assert (plr.config.score_function, plr.config.temperature, plr.config.staleness_coef) == (
                "l1_value_loss", 0.1, 0.1), (spec.name, mode)  # fmt: skip
    leaper = GAME_SPECS["Leaper"].task_spaces["easy"].teacher_defaults
    assert leaper["curate"]["window_frames"] == leaper["incremental"]["window_frames"] == 64 * 512


def test_reset_with_a_seed_repeats_a_fresh_curate_teachers_levels_and_flags_finished_replays():
    fresh = ProcgenCurriculumVectorEnv("Maze", 8, "curate", seed=0)
    expected = fresh.reset(seed=0)[1]
    fresh.close()
    envs = ProcgenCurriculumVectorEnv("Maze", 8, "curate", seed=0)
    for seed in (0, 0, 1, 0):
        infos = envs.reset(seed=seed)[1]
        if seed == 0:
            np.testing.assert_array_equal(infos["task"], expected["task"])
            np.testing.assert_array_equal(infos["level_seed"], expected["level_seed"])
    envs.close()
    space = LEAPER.task_space("easy")
    envs = ProcgenCurriculumVectorEnv("Leaper", 6, RecordingTeacher(space, seed=5, replay_every_other=True), seed=5)
    started = envs.reset(seed=5)[1]["replay"].copy()
    checked = 0
    for _, _, term, trunc, infos in _run(envs, 300, seed=5):
        done = term | trunc
        if done.any():
            np.testing.assert_array_equal(infos["episode_replay"][done], started[done])
            checked += int(done.sum())
        started = np.where(done, infos["replay"], started)
    assert checked >= 6
    envs.close()


def test_torchrl_gym_env_builds_and_checks_the_procgen_ids():
    """TorchRL's GymEnv passes Atari's ``frameskip`` and drops it only on Python's own wording
    of the refusal; the single env words it so, and both ids pass ``check_env_specs``."""
    pytest.importorskip("torchrl")
    from torchrl.envs import GymEnv
    from torchrl.envs.utils import check_env_specs

    with pytest.raises(TypeError, match="unexpected keyword argument 'frameskip'"):
        ParametricProcgenEnv("Leaper", frameskip=1)
    for env_id in ("CurriculumLeaper-v0", "ParametricMaze-v0"):
        env = GymEnv(env_id)
        try:
            check_env_specs(env)
            rollout = env.rollout(6)  # stops early where the episode ends
            assert rollout["pixels"].shape[1:] == (64, 64, 3) and 1 <= rollout.batch_size[0] <= 6
        finally:
            env.close()


def test_procgen_envs_refuse_pickling_and_copying_clearly():
    import copy
    import pickle

    env = gym.make("CurriculumMaze-v0", teacher="dr")
    single = env.unwrapped if isinstance(env.unwrapped, ParametricProcgenEnv) else ParametricProcgenEnv("Maze")
    try:
        for attempt in (pickle.dumps, copy.deepcopy, copy.copy):
            with pytest.raises(TypeError, match=r"ParametricProcgenEnv\(Maze\) cannot be pickled or copied"):
                attempt(single)
        with pytest.raises(TypeError, match="cannot be pickled or copied"):
            pickle.dumps(env)
    finally:
        env.close()
        single.close()
