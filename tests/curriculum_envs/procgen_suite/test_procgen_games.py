"""The game modules of the Procgen Curriculum Suite, one parametrized set per game.

For every finished game (``games.OTHER_GAME_SPECS``) and both distribution modes: the θ read back from
a generated level equals the request on every corner of Θ and on random interior tasks; the same
(θ, level seed) gives identical bytes; random play runs on every corner; θ_e is easier than θ_t
for a random policy (the game's own metric); and the "-T" ids pay only the completion bonus.
The per-step hooks (Plunder's juice penalty, FruitBot-T's health) are checked in the single env
and the native vector env, slot against single env.
"""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest

pytest.importorskip("procgen")

import gymnasium as gym  # noqa: E402

from curriculum_envs.procgen_suite import codec, validation  # noqa: E402
from curriculum_envs.procgen_suite.games import GAME_SPECS, OTHER_GAME_SPECS  # noqa: E402
from curriculum_envs.procgen_suite.games.terminal_ids import (  # noqa: E402
    NEEDS_MORE_THAN_THE_BONUS,
    TERMINAL_GAMES,
    register_terminal_envs,
)
from curriculum_envs.procgen_suite.levels import LevelGenerator  # noqa: E402
from curriculum_envs.procgen_suite.registry import register_procgen_envs  # noqa: E402
from curriculum_envs.procgen_suite.single import ParametricProcgenEnv  # noqa: E402
from curriculum_envs.procgen_suite.vector import ProcgenCurriculumVectorEnv  # noqa: E402
from curriculum_envs.teachers import Teacher  # noqa: E402

NAMES = [spec.name for spec in OTHER_GAME_SPECS]
MODES = ("easy", "hard")

# How a random policy shows that θ_e is easier than θ_t: (metric, episodes, step cap).
# "return": mean dense return; "length": mean episode length (survival), both higher at θ_e.
EASIER_AT_LOW = {
    "BigFish": ("return", 20, 600),
    "BossFight": ("return", 40, 600),
    "Chaser": ("length", 10, 600),
    "Dodgeball": ("length", 20, 600),
    "Miner": ("return", 20, 600),
    "StarPilot": ("return", 10, 600),
    "Jumper": ("length", 10, 400),
    "Climber": ("return", 10, 600),
    "CaveFlyer": ("length", 20, 600),
    "FruitBot": ("return", 10, 600),
    "CoinRun": ("return", 10, 600),
    "Ninja": ("return", 10, 600),
    "Heist": ("return", 10, 600),
    "Plunder": ("return", 10, 600),
}

# Games whose θ_t level is the vanilla level of the same seed (up to the θ record), per mode.
VANILLA_AT_TARGET = {"BigFish", "CaveFlyer", "Chaser", "FruitBot", "StarPilot", "Jumper"}


class FixedTeacher(Teacher):
    """Always the same task, fresh level seeds; records what it observes (a real teacher)."""

    name = "fixed"

    def __init__(self, space, task, seed=None):
        super().__init__(space, seed=seed)
        self.task = space.validate(task)
        self.observed = []

    def sample(self):
        return self.task.copy()

    def observe(self, episode):
        super().observe(episode)
        self.observed.append(episode)


def _corners(space) -> list[tuple[int, ...]]:
    return list(itertools.product(*[(int(a.low), int(a.high)) for a in space.axes]))


def _interior(space, rng: np.random.Generator, n: int) -> list[tuple[int, ...]]:
    return [tuple(int(v) for v in rng.integers(space.low.astype(int), space.high.astype(int) + 1)) for _ in range(n)]


@pytest.fixture(scope="module")
def generators():
    gens: dict[tuple[str, str], LevelGenerator] = {}

    def get(name: str, mode: str) -> LevelGenerator:
        if (name, mode) not in gens:
            gens[(name, mode)] = LevelGenerator(GAME_SPECS[name], mode, cache_size=0)
        return gens[(name, mode)]

    yield get
    for gen in gens.values():
        gen.close()


def test_every_finished_game_is_registered():
    ids = set(register_procgen_envs()) | set(register_terminal_envs())
    for name in NAMES:
        assert {f"Parametric{name}-v0", f"Curriculum{name}-v0"} <= ids
        if name in TERMINAL_GAMES:
            assert {f"Parametric{name}Terminal-v0", f"Curriculum{name}Terminal-v0"} <= ids
        else:
            assert f"Parametric{name}Terminal-v0" not in ids


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("name", NAMES)
def test_measured_task_equals_the_request(generators, name, mode):
    gen = generators(name, mode)
    space = gen.task_space
    tasks = _corners(space) + _interior(space, np.random.default_rng(7), 4)
    for theta in tasks:
        for level_seed in (3, 2**33 + 11):
            level = gen.make(theta, level_seed)
            want = [float(v) for v in theta]
            assert level.measured_task.tolist() == want, f"{name}/{mode}: θ={theta} seed={level_seed}"
            state = validation.validate(codec.decode(level.state), game=gen.spec.game)
            assert gen.spec.measure(state).tolist() == want
            assert state.header.done == 1


@pytest.mark.parametrize("name", NAMES)
def test_same_task_and_seed_give_identical_bytes(generators, name):
    gen = generators(name, "easy")
    other = LevelGenerator(gen.spec, "easy", cache_size=0)
    try:
        for theta in (gen.task_space.high, gen.task_space.low):
            a = gen.make(theta, 41)
            gen.make(gen.task_space.high, 42)  # history must not matter
            assert other.make(theta, 41).state == a.state == gen.make(theta, 41).state
    finally:
        other.close()


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("name", NAMES)
def test_random_play_on_every_corner(name, mode):
    env = ParametricProcgenEnv(name, mode)
    rng = np.random.default_rng(0)
    try:
        for theta in _corners(env.metadata["task_space"]):
            obs, info = env.reset(options={"task": theta, "level_seed": 5})
            assert info["measured_task"].tolist() == [float(v) for v in theta]
            for _ in range(150):
                obs, reward, terminated, truncated, info = env.step(int(rng.integers(15)))
                assert obs.shape == (64, 64, 3) and np.isfinite(reward)
                if terminated or truncated:
                    env.reset(options={"task": theta, "level_seed": int(rng.integers(1000))})
    finally:
        env.close()


def _random_policy_metric(env, theta, metric: str, episodes: int, cap: int) -> float:
    rng = np.random.default_rng(1)
    values = []
    for episode in range(episodes):
        env.reset(options={"task": theta, "level_seed": episode})
        total, steps = 0.0, 0
        while steps < cap:
            _, reward, terminated, truncated, _ = env.step(int(rng.integers(15)))
            total, steps = total + reward, steps + 1
            if terminated or truncated:
                break
        values.append(total if metric == "return" else steps)
    return float(np.mean(values))


@pytest.mark.parametrize("name", NAMES)
def test_easiest_task_is_easier_than_the_target_for_a_random_policy(name):
    metric, episodes, cap = EASIER_AT_LOW[name]
    env = ParametricProcgenEnv(name, "easy")
    try:
        space = env.metadata["task_space"]
        easy = _random_policy_metric(env, space.low, metric, episodes, cap)
        hard = _random_policy_metric(env, space.high, metric, episodes, cap)
    finally:
        env.close()
    assert easy > hard, f"{name}: random-policy {metric} at θ_e ({easy:.2f}) not above θ_t ({hard:.2f})"


TERMINAL_NAMES = [n for n in NAMES if n in TERMINAL_GAMES and n not in NEEDS_MORE_THAN_THE_BONUS]


@pytest.mark.parametrize("name", TERMINAL_NAMES)
def test_terminal_variant_pays_only_the_completion_bonus(name):
    register_terminal_envs()
    env = gym.make(f"Parametric{name}Terminal-v0")
    rng = np.random.default_rng(2)
    space = env.unwrapped.metadata["task_space"]
    dense_seen = 0  # steps where the dense game paid otherwise than the terminal variant
    try:
        for episode in range(20):
            theta = space.low if episode % 2 else space.high
            env.reset(options={"task": theta, "level_seed": episode})
            for _ in range(400):
                _, reward, terminated, truncated, info = env.step(int(rng.integers(15)))
                done = terminated or truncated
                assert reward == (10.0 if done and info["prev_level_complete"] else 0.0)
                dense_seen += info["dense_reward"] != reward
                if done:
                    break
    finally:
        env.close()
    if name != "CaveFlyer":  # a random pilot almost never destroys a target (5 hits): nothing to remove
        assert dense_seen > 0, f"{name}: the dense game paid nothing in 20 random episodes; the test shows nothing"


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("name", sorted(VANILLA_AT_TARGET & set(NAMES)))
def test_target_task_is_the_vanilla_level(generators, name, mode):
    """do(θ_t) changes nothing but the θ record: the paper's θ_t is vanilla's hardest setting."""
    gen = generators(name, mode)
    for level_seed in (0, 9):
        level = codec.decode(gen.make(gen.task_space.high, level_seed).state)
        vanilla = gen.jumper.vanilla(level_seed)
        vanilla.header.done = 1
        level.agent().climber_spawn_x = vanilla.agent().climber_spawn_x
        assert codec.encode(level) == codec.encode(vanilla), (
            f"{name}/{mode}: θ_t differs from vanilla seed {level_seed}"
        )


def _spike_cells(state) -> set[tuple[float, float]]:
    return {(e.x, e.y) for e in state.entities if e.type == 2}


def test_jumper_spikes_are_nested_and_thinned_at_the_requested_rate(generators):
    gen = generators("Jumper", "easy")
    kept = {5: 0, 10: 0, 20: 0}
    for level_seed in range(100):
        sets = {p: _spike_cells(codec.decode(gen.make([p], level_seed).state)) for p in (0, 5, 10, 20)}
        assert sets[0] == set() and sets[5] <= sets[10] <= sets[20]
        for p in kept:
            kept[p] += len(sets[p])
    assert kept[20] > 80
    for p in (5, 10):  # binomial thinning of the vanilla spikes with probability p / 20
        rate, sd = kept[p] / kept[20], np.sqrt((p / 20) * (1 - p / 20) / kept[20])
        assert abs(rate - p / 20) < 4 * sd, f"spike rate {rate:.3f} at θ={p}%, expected {p / 20:.3f}"


def test_climber_platform_edits_keep_the_vanilla_chain(generators):
    """Truncation keeps the lowest vanilla platforms; continuation keeps all of them."""
    from curriculum_envs.procgen_suite.games.climber import platform_rows

    gen = generators("Climber", "easy")
    for level_seed in range(12):
        vanilla = platform_rows(gen.jumper.vanilla(level_seed))
        for count in (1, 4, 10):
            state = codec.decode(gen.make([count, 20], level_seed).state)
            rows = platform_rows(state)
            shared = min(count, len(vanilla))
            assert rows[:shared] == vanilla[:shared]
            coins = [e for e in state.entities if e.type == 1]
            assert state.tail.coin_quota == len(coins) >= 1
            assert any(int(c.y) - 1 == rows[-1][0] for c in coins), "the top platform must hold a coin"


@pytest.mark.parametrize("name", NAMES)
def test_native_vector_env_plays_the_requested_tasks(name):
    register_procgen_envs()
    terminal = name in TERMINAL_NAMES
    if terminal:
        register_terminal_envs()
    env_id = f"Curriculum{name}Terminal-v0" if terminal else f"Curriculum{name}-v0"
    envs = gym.make_vec(env_id, num_envs=3, teacher="dr", seed=0)
    try:
        _, info = envs.reset(seed=0)
        assert np.array_equal(info["measured_task"], info["task"])
        rng = np.random.default_rng(3)
        for _ in range(60):
            _, reward, terminated, truncated, info = envs.step(rng.integers(0, 15, size=3))
            assert np.array_equal(info["measured_task"], info["task"])
            if terminal:
                assert set(np.unique(reward)) <= {0.0, 10.0}
    finally:
        envs.close()


def test_coinrun_course_matches_vanilla_on_a_vanilla_cell(generators):
    """On (dif, sections) = (2, 3), a vanilla cell, the rebuilt courses are as long as vanilla's.

    Vanilla seeds of that cell are found from Procgen's generator outputs 4 and 5 (easy: the
    background's two draws and the agent start's two come first), then checked by the course."""
    from curriculum_envs.procgen_suite.games._common import mt_first_outputs
    from curriculum_envs.procgen_suite.games.coinrun import GOAL

    gen = generators("CoinRun", "easy")
    seeds = np.arange(600)
    draws = mt_first_outputs(seeds, 6)
    dif = draws[:, 4] % 3 + 1
    vanilla_seeds = seeds[(dif == 2) & (draws[:, 5] % dif + dif == 3)][:40]

    def goal_x(state) -> int:
        return int(np.argwhere(state.grid.as_array() == GOAL)[0][1])

    vanilla = [goal_x(gen.jumper.vanilla(int(s))) for s in vanilla_seeds]
    ours = [goal_x(codec.decode(gen.make([2, 3], int(s)).state)) for s in range(40)]
    # 3 sections of width U{3..6} after x = 5: mean 18.5, sd of a mean of 40 ≈ 0.3
    assert abs(np.mean(vanilla) - 18.5) < 1.2 and abs(np.mean(ours) - 18.5) < 1.2
    assert min(ours) >= 5 + 3 * 3 and max(ours) <= 5 + 3 * 6


@pytest.mark.parametrize("mode", MODES)
def test_ninja_rules_bound_every_vanilla_course(generators, mode):
    """The consistency bounds of Ninja's measure hold on vanilla levels of known (dif, sections):
    dif and the section count are Procgen's generator outputs 4 and 6 (5 is the wall theme)."""
    from curriculum_envs.procgen_suite.games._common import mt_first_outputs
    from curriculum_envs.procgen_suite.games.ninja import GOAL, course_length_bounds

    gen = generators("Ninja", mode)
    draws = mt_first_outputs(np.arange(60), 7)
    lengths = {}
    for seed in range(60):
        dif = int(draws[seed, 4] % 3 + 1)
        sections = int(draws[seed, 6] % dif + dif)
        goal = next(e for e in gen.jumper.vanilla(seed).entities if e.type == GOAL)
        low, high = course_length_bounds(dif, sections, mode == "hard")
        assert low <= int(goal.x) - 5 <= high, f"vanilla seed {seed}: (dif, sections) = {(dif, sections)}"
        lengths.setdefault((dif, sections), []).append(int(goal.x) - 5)
    ours = [
        int(next(e for e in codec.decode(gen.make([2, 3], s).state).entities if e.type == GOAL).x) - 5
        for s in range(30)
    ]
    assert abs(np.mean(ours) - np.mean(lengths[(2, 3)])) < 3


@pytest.mark.parametrize("mode", MODES)
def test_heist_measure_reads_vanilla_levels_right(generators, mode):
    """On vanilla levels the measure finds the drawn difficulty (Procgen's generator output 4)
    and min(drawn locks, doors placed): the realization and vanilla share one θ ruler."""
    from curriculum_envs.procgen_suite.games._common import mt_first_outputs

    gen = generators("Heist", mode)
    top = int(gen.task_space.high[0])
    draws = mt_first_outputs(np.arange(80), 6)
    for seed in range(80):
        difficulty = int(draws[seed, 4] % (top + 1))
        locks = min(difficulty + int(draws[seed, 5] % 2), 3)
        measured = gen.spec.measure(gen.jumper.vanilla(seed))
        assert measured[0] == difficulty and measured[1] <= locks, (
            f"vanilla seed {seed}: {measured} vs ({difficulty}, ≤{locks})"
        )


def test_terminal_ids_docstring_example_runs():
    import doctest

    from curriculum_envs.procgen_suite.games import terminal_ids

    result = doctest.testmod(terminal_ids, optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0


# ----------------------------------------------------------------------------- FruitBot-T
def test_fruitbot_reward_split_and_health_rule():
    from curriculum_envs.procgen_suite.games.fruitbot_terminal import next_health, split_fruitbot_reward

    assert split_fruitbot_reward(0.0, False) == (0, 0)
    assert split_fruitbot_reward(1.0, False) == (1, 0)
    assert split_fruitbot_reward(-4.0, False) == (0, 1)
    assert split_fruitbot_reward(-7.0, False) == (1, 2)
    assert split_fruitbot_reward(10.0, True) == (0, 0)
    assert split_fruitbot_reward(20.0, True) == (0, 0)  # two presents touched at once
    assert split_fruitbot_reward(7.0, True) == (1, 1)
    with pytest.raises(ValueError):
        split_fruitbot_reward(0.5, False)
    assert next_health(3, fruit=2, bad=0) == 3  # capped at 3
    assert next_health(3, fruit=1, bad=1) == 2  # fruit first, then the bad item
    assert next_health(1, fruit=0, bad=2) == 0


def test_fruitbot_health_pips_are_painted_top_right():
    from curriculum_envs.procgen_suite.games.fruitbot_terminal import paint_health

    frame = np.zeros((64, 64, 3), dtype=np.uint8)
    full, one = paint_health(frame, 3), paint_health(frame, 1)
    assert frame.sum() == 0  # a copy
    assert (full[1:5, 59:63] == [230, 40, 40]).all() and (full[1:5, 49:53] == [230, 40, 40]).all()
    assert (one[1:5, 59:63] == [230, 40, 40]).all() and (one[1:5, 54:58] == [60, 60, 60]).all()
    assert paint_health(np.zeros((512, 512, 3), np.uint8), 2)[8:40, 472:504].max() == 230


def test_fruitbot_terminal_ends_episodes_on_zero_health_and_pays_only_the_bonus():
    register_terminal_envs()
    env = gym.make("ParametricFruitBotTerminal-v0")
    rng = np.random.default_rng(4)
    depleted = 0
    try:
        for episode in range(12):
            obs, info = env.reset(options={"task": [1, 0, 10], "level_seed": episode})
            assert info["health"] == 3 and (obs[1:5, 59:63] == [230, 40, 40]).all()
            while True:
                obs, reward, terminated, truncated, info = env.step(int(rng.integers(15)))
                done = terminated or truncated
                assert reward == (10.0 if done and info["prev_level_complete"] else 0.0)
                if info["health_depleted"]:
                    assert terminated and info["health"] == 0 and reward == 0.0
                    assert (obs[1:5, 59:63] == [60, 60, 60]).all()
                    depleted += 1
                if done:
                    break
            with pytest.raises(RuntimeError):
                env.step(0)
    finally:
        env.close()
    assert depleted > 0, "no random episode on 10+ bad items ran out of health: the rule shows nothing"


def test_fruitbot_terminal_renders_show_the_health_pips():
    register_terminal_envs()
    env = gym.make("ParametricFruitBotTerminal-v0", render_mode="rgb_array")
    try:
        env.reset(options={"task": [1, 0, 10], "level_seed": 0})
        frame = env.render()
        assert frame.shape == (512, 512, 3) and (frame[8:40, 472:504] == [230, 40, 40]).all()
    finally:
        env.close()


def _fruitbot_terminal_vector(mode, **kwargs):
    from curriculum_envs.procgen_suite.games.fruitbot_terminal import FRUITBOT_TERMINAL

    space = FRUITBOT_TERMINAL.task_space("easy")
    register_terminal_envs()
    return gym.make_vec(
        "CurriculumFruitBotTerminal-v0", num_envs=3, teacher=FixedTeacher(space, [1, 0, 10]), seed=0, num_threads=0,
        autoreset_mode=mode, **kwargs,
    )  # fmt: skip


def test_fruitbot_terminal_vector_env_ends_slots_at_zero_health():
    """make_vec of the "-T" id: health 0 ends the slot's episode (terminated, reward 0, reported
    to the teacher), the slot starts the next level with full pips; only the bonus is paid."""
    envs = _fruitbot_terminal_vector("SameStep")
    assert type(envs).__name__ == "ProcgenCurriculumVectorEnv" and envs.terminal_reward
    teacher = envs.teacher
    obs, info = envs.reset(seed=0)
    assert info["health"].tolist() == [3, 3, 3] and (obs[:, 1:5, 49:63] != [60, 60, 60]).any(axis=-1).all()
    rng = np.random.default_rng(4)
    depleted, seen_lower = 0, False
    try:
        for _ in range(1200):
            obs, reward, terminated, truncated, info = envs.step(rng.integers(0, 15, size=3))
            done = terminated | truncated
            assert set(np.unique(reward)) <= {0.0, 10.0}
            assert np.array_equal(reward > 0, done & info["prev_level_complete"])
            seen_lower |= bool((info["health"] < 3).any())
            for i in range(3):  # the frame's pips show the health of the slot's current episode
                for k, x1 in enumerate((63, 58, 53)):  # pip 0 is the rightmost
                    alive = (obs[i, 1:5, x1 - 4 : x1] == [230, 40, 40]).all()
                    assert alive == (k < info["health"][i]), f"slot {i} pip {k} at health {info['health'][i]}"
            if done.any():
                final = info["final_info"]
                for i in np.flatnonzero(final["health_depleted"] & info["_final_info"]):
                    assert terminated[i] and reward[i] == 0.0 and final["health"][i] == 0
                    assert info["health"][i] == 3 and info["episode_length"][i] < 1000
                    depleted += 1
        assert depleted >= 2 and seen_lower
        assert len(teacher.observed) == envs.episodes_finished >= depleted
        assert sum(e.length < 1000 and e.episode_return == 0.0 for e in teacher.observed) >= depleted
    finally:
        envs.close()


def test_fruitbot_terminal_vector_env_with_disabled_autoreset_restarts_depleted_slots():
    """A slot the health rule ended is still inside Procgen's level: the masked reset must start
    the next level by a jump (adopting the slot's state would fail: it was not reset)."""
    envs = _fruitbot_terminal_vector("Disabled")
    envs.reset(seed=0)
    rng = np.random.default_rng(5)
    restarted = 0
    try:
        for _ in range(1500):
            _, _, terminated, truncated, info = envs.step(rng.integers(0, 15, size=3))
            done = terminated | truncated
            if done.any():
                restarted += int((info["final_info"]["health_depleted"] & done).sum())
                obs, info = envs.reset(options={"reset_mask": done})
                assert (info["health"][done] == 3).all()
                assert np.array_equal(info["measured_task"], info["task"])
            if restarted >= 2:
                break
        assert restarted >= 2
    finally:
        envs.close()


def test_rollout_length_is_the_nearest_power_of_two():
    from curriculum_envs.procgen_suite.games._common import axis_step, rollout_length

    assert [rollout_length(t) for t in (500, 1000, 4000, 6000, 6200)] == [512, 1024, 4096, 4096, 8192]
    assert [axis_step(0, 3), axis_step(1, 500), axis_step(0, 80), axis_step(1, 90)] == [1, 50, 8, 9]


@pytest.mark.parametrize("name", NAMES)
def test_task_spaces_declare_r_s_and_teacher_windows_for_the_game_horizon(name):
    from curriculum_envs.procgen_suite.games._common import rollout_length

    spec = GAME_SPECS[name]
    for mode in MODES:
        space = spec.task_space(mode)
        assert space.solved_threshold == 8.0
        window = 64 * rollout_length(spec.max_episode_steps)
        assert space.teacher_defaults["curate"]["window_frames"] == window
        assert space.teacher_defaults["incremental"]["window_frames"] == window
        assert all(a.kind == "int" and a.low < a.high for a in space.axes)


# ------------------------------------------------------------------ Plunder's juice penalty
def test_plunder_friendly_kills_from_the_juice_change():
    from curriculum_envs.procgen_suite.games.plunder import friendly_kills, with_juice

    gen = LevelGenerator(GAME_SPECS["Plunder"], "easy", cache_size=0)
    try:
        base = gen.make([20, 5], 3).state
    finally:
        gen.close()
    before = with_juice(base, 0.5)
    assert codec.decode(before).tail.juice_left == 0.5
    # −0.0015 per step, −0.02 per shot, −0.1 per friendly ship
    assert friendly_kills(before, with_juice(base, 0.5 - 0.0015)) == 0
    assert friendly_kills(before, with_juice(base, 0.5 - 0.0015 - 0.02)) == 0
    assert friendly_kills(before, with_juice(base, 0.5 - 0.0015 - 0.02 - 0.2)) == 2


def _play_plunder(env, penalty: int, steps: int = 3000) -> int:
    env.reset(options={"task": [20, penalty], "level_seed": 1})
    rng = np.random.default_rng(0)
    for t in range(steps):
        _, _, terminated, truncated, _ = env.step(int(rng.choice([1, 4, 7, 9, 10])))  # move and fire
        if terminated or truncated:
            return t
    return steps


def test_plunder_juice_penalty_hook_keeps_the_agent_alive_longer():
    """Same actions, same level: with penalty 1 (0.01 juice) the hook replays the steps that
    destroyed friendly ships and the episode lasts longer than with vanilla's 0.1 penalty (the
    spec without its hook); with penalty 10 the hook never replays and plays vanilla exactly."""
    from curriculum_envs.procgen_suite.games.plunder import PLUNDER

    vanilla = dataclasses.replace(PLUNDER, step_hook=None)
    hooked, plain = ParametricProcgenEnv(PLUNDER), ParametricProcgenEnv(vanilla)
    try:
        assert _play_plunder(hooked, 10) == _play_plunder(plain, 10) and hooked._hook.replays == 0
        assert _play_plunder(hooked, 1) > _play_plunder(plain, 1) and hooked._hook.replays > 0
    finally:
        hooked.close()
        plain.close()


class _FullStateJuicePenalty:
    """The juice penalty as a rule over whole states, the reference the hook must match: it
    reads every hooked slot's state after every step, counts the friendly kills from the juice
    change (a probe replay where that cannot tell) and replays the corrected step."""

    def __init__(self, num_slots, distribution_mode, **procgen_options):
        from curriculum_envs.procgen_suite.hooks import ScratchStepper

        self.penalty = np.full(num_slots, 0.1)
        self.before = [None] * num_slots
        self.stepper = ScratchStepper("plunder", distribution_mode, **procgen_options)

    def start(self, slot, measured_task, state):
        self.penalty[slot] = 0.01 * int(measured_task[1])
        self.before[slot] = None if int(measured_task[1]) == 10 else state

    def kills_by_probe(self, before, action):
        from curriculum_envs.procgen_suite.games.plunder import friendly_kills, with_juice

        probe = with_juice(before, 0.5)
        after, _, done, _ = self.stepper.step(probe, action)
        return 0 if done else (friendly_kills(probe, after) or 0)

    def after_step(self, env, outcome):
        from curriculum_envs.procgen_suite.games.plunder import friendly_kills, juice_left, with_juice

        for i, before in enumerate(self.before):
            if before is None:
                continue
            action, after = int(outcome.actions[i]), None
            if outcome.done[i]:
                kills = self.kills_by_probe(before, action)
            else:
                after = self.stepper.read(env, i)
                kills = friendly_kills(before, after)
                if kills is None:
                    kills = self.kills_by_probe(before, action)
            if kills > 0:
                corrected = with_juice(before, juice_left(before) + (0.1 - self.penalty[i]) * kills)
                after = self.stepper.replace_step(env, i, corrected, action, outcome)
            self.before[i] = None if outcome.done[i] else after

    def info(self):
        return {}

    def paint(self, frames, slots):
        pass

    def close(self):
        self.stepper.close()


@pytest.mark.parametrize("mode", MODES)
def test_plunder_hook_plays_exactly_like_the_full_state_rule(mode):
    """The hook follows slots through their frames and reads states only now and then, yet over
    long random play (every penalty 1-10, fresh levels as episodes end) its steps are those of
    the rule that reads every state every step: the same rewards, ends, frames and juice."""
    from curriculum_envs.procgen_suite.games.plunder import PLUNDER, juice_left

    reference = dataclasses.replace(PLUNDER, step_hook=_FullStateJuicePenalty)
    num, steps = 4, 800
    envs = [
        ProcgenCurriculumVectorEnv(spec, num, "dr", distribution_mode=mode, seed=5, num_threads=0)
        for spec in (PLUNDER, reference)
    ]
    try:
        first = [env.reset(seed=5) for env in envs]
        assert np.array_equal(first[0][0], first[1][0])
        rng = np.random.default_rng(2)
        ends = 0
        for step in range(steps):
            actions = rng.integers(0, 15, size=num)
            (obs, rew, term, trunc, _), (ref_obs, ref_rew, ref_term, ref_trunc, _) = (env.step(actions) for env in envs)
            assert (
                np.array_equal(rew, ref_rew) and np.array_equal(term, ref_term) and np.array_equal(trunc, ref_trunc)
            ), f"step {step}"
            assert np.array_equal(obs, ref_obs), f"frames of step {step}"
            ends += int((term | trunc).sum())
        juice = [[juice_left(state) for state in env.env.get_state()] for env in envs]
        assert juice[0] == juice[1]
        hook = envs[0]._hook
        assert ends >= 4 and hook.replays >= 4  # kills were corrected, episodes ended
        assert hook.state_reads < num * steps / 5  # ... without reading every state
    finally:
        for env in envs:
            env.close()


@pytest.mark.parametrize("name", ["Plunder", "FruitBotTerminal"])
def test_vector_slot_with_a_step_hook_plays_like_the_single_env(name):
    """The hook is applied alike in both envs: a slot of the native vector env and a single env
    on the same (θ, level seed) give the same rewards, ends and frames (Plunder with penalty 1:
    replays in the slot; FruitBot-T: health pips and the end at zero health)."""
    from curriculum_envs.procgen_suite.games.fruitbot_terminal import FRUITBOT_TERMINAL

    spec, task = (GAME_SPECS["Plunder"], [20, 1]) if name == "Plunder" else (FRUITBOT_TERMINAL, [1, 0, 10])
    envs = ProcgenCurriculumVectorEnv(spec, 2, FixedTeacher(spec.task_space("easy"), task), seed=3, num_threads=0)
    single = ParametricProcgenEnv(spec)
    try:
        obs, infos = envs.reset(seed=3)
        first, _ = single.reset(options={"task": task, "level_seed": int(infos["level_seed"][0])})
        assert np.array_equal(first, obs[0])
        rng = np.random.default_rng(1)
        for step in range(3000):
            action = int(rng.choice([1, 4, 7, 9, 10])) if name == "Plunder" else int(rng.integers(15))
            vobs, vrew, vterm, vtrunc, _ = envs.step(np.array([action, 4]))
            sobs, srew, sterm, strunc, _ = single.step(action)
            assert (vrew[0], vterm[0], vtrunc[0]) == (srew, sterm, strunc), f"step {step}"
            if sterm or strunc:
                break
            assert np.array_equal(vobs[0], sobs), f"frame {step} differs"
        assert sterm or strunc
        if name == "Plunder":
            assert envs._hook.replays > 0
    finally:
        single.close()
        envs.close()


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("name", [s.name for s in OTHER_GAME_SPECS if s.intervene is not None])
def test_level_built_from_a_natural_reset_equals_the_jumped_one(generators, name, mode):
    """The vector env's route (edit the level Procgen just reset a slot to) gives the bytes of
    make(θ, seed): the intervention depends on nothing a natural reset leaves stale."""
    from procgen import ProcgenGym3Env

    gen = generators(name, mode)
    env = ProcgenGym3Env(num=1, env_name=gen.spec.game, distribution_mode=mode, num_threads=0, rand_seed=3)
    try:
        rng = np.random.default_rng(6)
        for theta in (gen.task_space.high, _interior(gen.task_space, rng, 1)[0]):
            env.act(np.array([-1], dtype=np.int32))  # force a reset: Procgen draws a new level seed
            raw = env.get_state()[0]
            level = gen.make_from_reset(raw, theta)
            assert level.measured_task.tolist() == [float(v) for v in theta]
            assert level.state == gen.make(theta, level.level_seed).state
    finally:
        env.close()


def test_render_suite_names_games_in_any_case_and_refuses_unknown_ones(tmp_path, capsys):
    from curriculum_envs.procgen_suite import render_suite

    assert [s.name for s in render_suite.chosen_specs("maze, BigFish,bigfish")] == ["Maze", "BigFish"]
    assert len(render_suite.chosen_specs("")) == 16  # Leaper and Maze too
    with pytest.raises(ValueError, match=r"unknown games \['Foo'\]; the games are Leaper, Maze"):
        render_suite.chosen_specs("Leaper,Foo")
    with pytest.raises(SystemExit) as exit_info:  # the script: an error, not a silent exit 0
        render_suite.main(["--games", "Foo", "--out-dir", str(tmp_path)])
    assert exit_info.value.code == 2 and "unknown games ['Foo']" in capsys.readouterr().err
    assert render_suite.main(["--games", "maze", "--out-dir", str(tmp_path)]) == 0
    assert (tmp_path / "maze.png").stat().st_size > 10_000
