"""Tests of the BipedalWalker domain on real Box2D: task space, terrain read back, suite, mutation.

Terrain sizes are checked twice: in the generator's own record (``env.terrain_log``) and in what
Box2D actually holds (the obstacle boxes' vertices and the ground line ``terrain_x/terrain_y``).
"""

from __future__ import annotations

import doctest
import pickle
import re
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.envs.box2d import bipedal_walker as gym_walker
from gymnasium.utils.env_checker import check_env
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import curriculum_envs.bipedal as bipedal
from curriculum_envs.bipedal import (
    BIPEDAL_TASK_SPACE,
    EASY_REGION,
    MAX_EPISODE_STEPS,
    MUTATION_STEPS,
    ZERO_SHOT_SUITE,
    ParametricBipedalWalker,
    TerrainConfig,
    evaluate_zero_shot,
    mutate,
    register_bipedal_envs,
    sample_easy,
)
from curriculum_envs.errors import InvalidActionError, InvalidTaskError
from curriculum_envs.parametric import task_space_of
from curriculum_envs.teachers import make_teacher

STEP = gym_walker.TERRAIN_STEP
EPS = 1e-6
BOX2D_TOL = 1e-4  # Box2D stores vertices as float32


def near(expected):
    """pytest.approx at Box2D's float32 precision."""
    return pytest.approx(expected, abs=BOX2D_TOL)


NAMES = BIPEDAL_TASK_SPACE.names
THETA_E = BIPEDAL_TASK_SPACE.easiest


def task(**values: float) -> np.ndarray:
    """θ_e with some axes changed."""
    return BIPEDAL_TASK_SPACE.validate({**BIPEDAL_TASK_SPACE.as_mapping(THETA_E), **values})


@pytest.fixture(scope="module", autouse=True)
def registered() -> list[str]:
    return register_bipedal_envs()


@pytest.fixture(autouse=True)
def headless(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    monkeypatch.setenv("SDL_AUDIODRIVER", "dummy")
    monkeypatch.delenv("DISPLAY", raising=False)


@pytest.fixture
def env() -> ParametricBipedalWalker:
    environment = ParametricBipedalWalker()
    yield environment
    environment.close()


def generate(env: ParametricBipedalWalker, theta, level_seed: int) -> ParametricBipedalWalker:
    env.reset(options={"task": theta, "level_seed": level_seed})
    return env


def boxes(env: ParametricBipedalWalker) -> list[tuple[str, int, float, float, float, float]]:
    """Every obstacle body as (kind, segment index, x0, x1, y0, y1), read from its Box2D fixture."""
    found = []
    for body in env.terrain:
        if body.userData is None:
            assert type(body.fixtures[0].shape) is not gym_walker.polygonShape, "untagged polygon body"
            continue
        kind, index = body.userData
        (fixture,) = body.fixtures
        xs, ys = np.array([body.transform * v for v in fixture.shape.vertices]).T
        found.append((kind, index, xs.min(), xs.max(), ys.min(), ys.max()))
    return sorted(found, key=lambda b: (b[1], b[2]))


def obstacles(env: ParametricBipedalWalker, kind: str | None = None) -> list:
    return [seg for seg in env.terrain_log if seg.kind != "grass" and (kind is None or seg.kind == kind)]


def terrain_signature(env: ParametricBipedalWalker) -> tuple:
    return (tuple(env.terrain_x), tuple(env.terrain_y), tuple(env.terrain_log), tuple(boxes(env)))


# ------------------------------------------------------------------------------- task space
def test_task_space_declaration() -> None:
    space = BIPEDAL_TASK_SPACE
    assert NAMES == (
        "ground_roughness",
        "pit_gap_low",
        "pit_gap_high",
        "stump_height_low",
        "stump_height_high",
        "stair_height_low",
        "stair_height_high",
        "stair_steps",
    )
    np.testing.assert_array_equal(space.low, [0, 0, 0, 0, 0, 0, 0, 1])
    np.testing.assert_array_equal(space.high, [10, 10, 10, 5, 5, 5, 5, 9])
    np.testing.assert_array_equal(space.target_task, space.high)
    np.testing.assert_array_equal(space.integer_mask, [False] * 7 + [True])
    assert space.solved_threshold == 230.0 and space.effective_train_threshold == 230.0
    assert space.teacher_defaults["curate"]["samples_per_round"] == 16
    # IC's R_D window is CURATE's (one rollout), not IC's own MultiRoom-sized default
    assert make_teacher("ic", space).window_frames == space.teacher_defaults["curate"]["window_frames"] == 32768
    np.testing.assert_array_equal(space.steps, [MUTATION_STEPS[name] for name in NAMES])
    assert task_space_of(ParametricBipedalWalker()) is space
    assert type(space).from_dict(space.to_dict()) == space


def test_terrain_config_sorts_pairs() -> None:
    config = TerrainConfig.from_task([2, 7, 3, 4, 1, 0.5, 0.25, 6])
    assert config.ground_roughness == 2.0 and config.stair_steps == 6
    assert (config.pit_gap, config.stump_height, config.stair_height) == ((3, 7), (1, 4), (0.25, 0.5))
    with pytest.raises(InvalidTaskError, match="stair_steps"):
        TerrainConfig.from_task([0, 0, 0, 0, 0, 0, 0, 1.5])


@pytest.mark.parametrize(
    ("values", "enabled"),
    [
        ({}, ()),
        ({"pit_gap_high": 0.8}, ("pit",)),
        ({"pit_gap_low": 0.8}, ("pit",)),  # sorted first: the high bound is 0.8
        ({"pit_gap_high": 0.79, "pit_gap_low": 0.5}, ()),
        ({"stump_height_high": 0.2}, ("stump",)),
        ({"stump_height_high": 0.19}, ()),
        ({"stair_height_high": 0.2}, ("stairs",)),
        ({"stair_height_high": 0.19, "stair_steps": 9}, ()),
        ({"ground_roughness": 10}, ()),
        ({"pit_gap_high": 1, "stump_height_high": 1, "stair_height_high": 1}, ("pit", "stump", "stairs")),
    ],
)
def test_obstacle_kinds_enabled_by_high_bound(values: dict, enabled: tuple) -> None:
    assert TerrainConfig.from_task(task(**values)).enabled_obstacles == enabled


# --------------------------------------------------------------------------------- terrain
@pytest.mark.parametrize("level_seed", [0, 1, 2])
def test_easiest_task_is_flat_with_no_obstacle(env: ParametricBipedalWalker, level_seed: int) -> None:
    generate(env, THETA_E, level_seed)
    assert len(env.terrain_y) == gym_walker.TERRAIN_LENGTH
    assert set(env.terrain_y) == {gym_walker.TERRAIN_HEIGHT}
    np.testing.assert_allclose(env.terrain_x, np.arange(gym_walker.TERRAIN_LENGTH) * STEP)
    assert obstacles(env) == [] and boxes(env) == []
    assert {type(body.fixtures[0].shape) for body in env.terrain} == {gym_walker.edgeShape}


def test_roughness_scales_the_grass(env: ParametricBipedalWalker) -> None:
    spans = [np.ptp(generate(env, task(ground_roughness=r), 5).terrain_y) for r in (0.0, 1.0, 5.0)]
    assert spans[0] == 0.0 < spans[1] < spans[2]
    np.testing.assert_allclose(spans[2], 5 * spans[1], rtol=1e-9)  # same draws, y += r·velocity
    assert obstacles(env) == []


@pytest.mark.parametrize(
    ("kind", "values", "below"),
    [
        ("pit", {"pit_gap_low": 1, "pit_gap_high": 3}, {"pit_gap_high": 0.7}),
        ("stump", {"stump_height_low": 0.5, "stump_height_high": 2}, {"stump_height_high": 0.15}),
        ("stairs", {"stair_height_low": 0.5, "stair_height_high": 2, "stair_steps": 6}, {"stair_height_high": 0.1}),
    ],
)
def test_each_obstacle_appears_only_when_enabled(env: ParametricBipedalWalker, kind, values, below) -> None:
    for level_seed in range(3):
        generate(env, task(ground_roughness=1, **values), level_seed)
        assert {seg.kind for seg in obstacles(env)} == {kind}
        assert {b[0] for b in boxes(env)} == {kind}
        generate(env, task(ground_roughness=1, **below), level_seed)
        assert obstacles(env) == [] and boxes(env) == []


def test_pit_sizes_read_back(env: ParametricBipedalWalker) -> None:
    low, high = 1.5, 6.0
    gaps = []
    for level_seed in range(4):
        generate(env, task(ground_roughness=2, pit_gap_low=high, pit_gap_high=low), level_seed)  # unsorted pair
        walls = boxes(env)
        for index, seg in enumerate(env.terrain_log):
            if seg.kind != "pit":
                continue
            first, far = [b[2:] for b in walls if b[1] == index]
            ground = env.terrain_y[seg.start]
            opening = (far[0] - first[1]) / STEP
            assert low - EPS <= seg.gap <= high + EPS and opening == near(seg.gap)
            for x0, x1, y0, y1 in (first, far):  # walls one step wide and 4 deep, level with the ground
                assert (x1 - x0, y1 - y0, y1) == near((STEP, 4 * STEP, ground))
            if seg.start + seg.length < gym_walker.TERRAIN_LENGTH:  # not cut by the terrain's end
                floor = env.terrain_y[seg.start + 1 : seg.start + seg.length - 1]
                assert floor == near([ground - 4 * STEP] * (seg.length - 2))
                assert seg.length == int(np.ceil(1 + seg.gap)) + 2
                # the point climbing out meets the far wall: shifted back by the fractional part
                assert env.terrain_x[seg.start + seg.length - 1] == near(far[1])
                assert env.terrain_y[seg.start + seg.length - 1] == ground
            gaps.append(seg.gap)
    assert len(gaps) > 20 and max(gaps) - min(gaps) > 2  # really drawn over the range
    assert np.all(np.diff(env.terrain_x) > 0)


def test_stump_sizes_read_back(env: ParametricBipedalWalker) -> None:
    low, high = 0.5, 3.0
    heights = []
    for level_seed in range(4):
        generate(env, task(ground_roughness=1, stump_height_low=low, stump_height_high=high), level_seed)
        stumps = {b[1]: b[2:] for b in boxes(env)}
        for index, seg in enumerate(env.terrain_log):
            if seg.kind != "stump":
                continue
            x0, x1, y0, y1 = stumps[index]
            assert seg.width == 1 and seg.length == 1 and low <= seg.height <= high
            assert (x0, x1 - x0) == near((seg.start * STEP, STEP))
            assert (y0, (y1 - y0) / STEP) == near((env.terrain_y[seg.start], seg.height))  # float 0
            heights.append(seg.height)
    assert len(heights) > 20 and max(heights) - min(heights) > 1.5


def test_tiny_stumps_are_logged_without_a_degenerate_box(env: ParametricBipedalWalker) -> None:
    generate(env, task(stump_height_low=0.0, stump_height_high=0.2), 0)
    tiny = [seg for seg in obstacles(env, "stump") if seg.height <= bipedal.MIN_BOX_HEIGHT]
    boxed = {b[1] for b in boxes(env)}
    stumps = obstacles(env, "stump")
    assert tiny and len(boxed) == len(stumps) - len(tiny)  # seed 0 draws one below 0.01 steps
    env.step(env.action_space.sample())


def test_stair_sizes_read_back(env: ParametricBipedalWalker) -> None:
    low, high, max_steps = 0.5, 2.5, 6
    slopes, counts = set(), set()
    for level_seed in range(6):
        generate(env, task(stair_height_low=low, stair_height_high=high, stair_steps=max_steps), level_seed)
        stair_boxes = boxes(env)
        for index, seg in enumerate(env.terrain_log):
            if seg.kind != "stairs":
                continue
            assert low <= seg.height <= high and 0 <= seg.steps < max_steps and seg.width == 4
            assert seg.slope in (-1, 1) and seg.length == min(4 * seg.steps, gym_walker.TERRAIN_LENGTH - seg.start)
            slopes.add(seg.slope)
            counts.add(seg.steps)
            mine = [b[2:] for b in stair_boxes if b[1] == index]
            if seg.steps == 0:
                assert mine == []
                continue
            ground = env.terrain_y[seg.start - 1]  # the grass the staircase starts from
            landing = [] if seg.slope > 0 else [mine.pop(0)]
            assert len(mine) == seg.steps
            for s, (x0, x1, _, top) in enumerate(mine):
                assert (x0, x1 - x0) == near(((seg.start + 4 * s) * STEP, 4 * STEP))
                assert (top - ground) / STEP == near(seg.slope * (s + 1) * seg.height)
            for x0, x1, _, top in landing:
                assert (x0, x1, top) == near(((seg.start - 1) * STEP, seg.start * STEP, ground))
            # the ground line never rises above the step it runs under
            for i in range(seg.start, seg.start + seg.length):
                s = (i - seg.start) // 4
                assert env.terrain_y[i] <= mine[s][3] + EPS
    assert slopes == {-1, 1} and len(counts) >= 4 and max(counts) <= max_steps - 1


def test_one_stair_step_means_an_empty_staircase(env: ParametricBipedalWalker) -> None:
    generate(env, task(stair_height_low=1, stair_height_high=2, stair_steps=1), 0)
    stairs = obstacles(env, "stairs")
    assert stairs and all(seg.steps == 0 and seg.length == 0 for seg in stairs)
    assert boxes(env) == [] and set(env.terrain_y) == {gym_walker.TERRAIN_HEIGHT}


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    theta=st.tuples(
        *[st.integers(1, 9) if a.is_integer else st.floats(a.low, a.high) for a in BIPEDAL_TASK_SPACE.axes]
    ),
    level_seed=st.integers(0, 2**31 - 1),
)
def test_any_task_generates_consistent_terrain(env: ParametricBipedalWalker, theta, level_seed) -> None:
    generate(env, list(theta), level_seed)
    config = env.terrain_config
    assert len(env.terrain_x) == gym_walker.TERRAIN_LENGTH and np.all(np.diff(env.terrain_x) > 0)
    position = 0
    for seg in env.terrain_log:  # segments tile the terrain, in order
        assert seg.start == position
        position += seg.length
    assert position == gym_walker.TERRAIN_LENGTH
    assert {seg.kind for seg in obstacles(env)} <= set(config.enabled_obstacles)
    for seg in obstacles(env):
        size, (low, high) = {
            "pit": (seg.gap, config.pit_gap),
            "stump": (seg.height, config.stump_height),
            "stairs": (seg.height, config.stair_height),
        }[seg.kind]
        assert low - EPS <= size <= high + EPS
    assert {b[0] for b in boxes(env)} <= set(config.enabled_obstacles)


# ---------------------------------------------------------------------------- seeding, state
def test_same_task_and_level_seed_give_identical_terrain() -> None:
    theta = task(ground_roughness=3, pit_gap_high=4, stump_height_high=2, stair_height_high=2, stair_steps=5)
    first, second = ParametricBipedalWalker(), ParametricBipedalWalker()
    obs_a, _ = first.reset(options={"task": theta, "level_seed": 11})
    signature = terrain_signature(first)
    second.reset(seed=3)  # some history on the second env first
    second.reset(options={"task": BIPEDAL_TASK_SPACE.target_task, "level_seed": 4})
    obs_b, info = second.reset(options={"task": theta, "level_seed": 11})
    assert terrain_signature(second) == signature and info["level_seed"] == 11
    np.testing.assert_array_equal(obs_a, obs_b)
    first.reset(options={"task": theta, "level_seed": 12})
    assert terrain_signature(first) != signature


def _trajectory(env: ParametricBipedalWalker, theta, level_seed: int, actions: np.ndarray) -> tuple[np.ndarray, ...]:
    obs, _ = env.reset(options={"task": theta, "level_seed": level_seed})
    observations, rewards = [obs], []
    for action in actions:
        obs, reward, terminated, truncated, _ = env.step(action)
        observations.append(obs)
        rewards.append(reward)
        if terminated or truncated:
            break
    return np.array(observations), np.array(rewards)


def test_a_level_replays_identically_after_other_episodes() -> None:
    """The same (θ, level seed) and actions give the same trajectory whatever was played before:
    Robust PLR and ACCEL replay levels, and the Box2D world gymnasium keeps across resets made
    the walker drift apart after a few episodes of other terrain."""
    rng = np.random.default_rng(0)
    theta = task(ground_roughness=4, stump_height_high=1.4, stair_height_high=1.2, stair_steps=4)
    actions = rng.uniform(-1, 1, size=(60, 4))
    env = ParametricBipedalWalker()
    first = _trajectory(env, theta, 7, actions)
    assert len(first[1]) > 40  # long enough for contacts with the ground and obstacles
    for episode in range(24):  # other terrain, other lengths, between the replays
        other = BIPEDAL_TASK_SPACE.sample(rng)
        _trajectory(env, other, int(rng.integers(1000)), rng.uniform(-1, 1, size=(int(rng.integers(1, 40)), 4)))
        if episode % 6 == 5:
            again = _trajectory(env, theta, 7, actions)
            np.testing.assert_array_equal(again[0], first[0], err_msg=f"after {episode + 1} other episodes")
            np.testing.assert_array_equal(again[1], first[1])
    env.close()


@pytest.mark.filterwarnings("ignore:.*different from the unwrapped:UserWarning")
@pytest.mark.parametrize("teacher", ["target", "accel", "curate"])
def test_curriculum_bipedal_walker_passes_gymnasium_env_checker(teacher: str) -> None:
    """check_env steps twice from a reset with seed 123, after resets of its own with other seeds."""
    env = gym.make("CurriculumBipedalWalker-v0", teacher=teacher)
    check_env(env, skip_render_check=True)
    env.close()


def test_bad_actions_are_refused_by_name_and_the_walker_goes_on(env: ParametricBipedalWalker) -> None:
    env.reset(options={"task": THETA_E, "level_seed": 5})
    reference = ParametricBipedalWalker()
    reference.reset(options={"task": THETA_E, "level_seed": 5})
    for bad, message in [
        (np.array([np.nan, 0, 0, 0]), r"holds NaN; expected a float array of shape \(4,\)"),
        (np.zeros(5), r"has shape \(5,\); expected a float array of shape \(4,\)"),
        (np.zeros(3), r"has shape \(3,\); expected a float array of shape \(4,\)"),
        ([[0.0, 0.0], [0.0, 0.0]], r"has shape \(2, 2\)"),
        ("left", r"holds <U4 values"),
    ]:
        with pytest.raises(InvalidActionError, match=message):
            env.step(bad)
    # nothing was stepped: the walker goes on exactly as one that never saw the bad actions
    for action in np.random.default_rng(1).uniform(-1, 1, size=(20, 4)):
        np.testing.assert_array_equal(env.step(action)[0], reference.step(action)[0])
    reference.close()


def test_actions_beyond_the_bounds_play_as_the_bounds(env: ParametricBipedalWalker) -> None:
    """gymnasium's walker reads sign(a) and clip(|a|, 0, 1) only: an action beyond [-1, 1] is its
    clipped value, infinities included, in the observation and in the torque cost alike."""
    clipped = ParametricBipedalWalker()
    for walker in (env, clipped):
        walker.reset(options={"task": THETA_E, "level_seed": 2})
    for action in np.random.default_rng(2).uniform(-4, 4, size=(15, 4)):
        action[0] = np.inf if action[0] > 0 else -np.inf
        big, small = env.step(action), clipped.step(np.clip(action, -1, 1))
        np.testing.assert_array_equal(big[0], small[0])
        assert big[1] == small[1]
    clipped.close()


def test_envs_in_one_process_do_not_interfere() -> None:
    constants = {name: getattr(gym_walker, name) for name in dir(gym_walker) if name.isupper()}
    hard, flat, alone = ParametricBipedalWalker(), ParametricBipedalWalker(), ParametricBipedalWalker()
    for level_seed in range(3):
        hard.reset(options={"task": BIPEDAL_TASK_SPACE.target_task, "level_seed": level_seed})
        flat.reset(options={"task": THETA_E, "level_seed": level_seed})
        alone.reset(options={"task": BIPEDAL_TASK_SPACE.target_task, "level_seed": level_seed})
        assert set(flat.terrain_y) == {gym_walker.TERRAIN_HEIGHT} and obstacles(flat) == []
        assert terrain_signature(hard) == terrain_signature(alone)
        hard.step(hard.action_space.sample())
        flat.step(flat.action_space.sample())
    assert {name: getattr(gym_walker, name) for name in constants} == constants


def test_reset_contract_and_fixed_task() -> None:
    env = ParametricBipedalWalker(fixed_task=ZERO_SHOT_SUITE["Stump"].task)
    _, info = env.reset(seed=0)
    assert info["task"].tolist() == list(ZERO_SHOT_SUITE["Stump"].task) and info["level_seed"] == -1
    assert info["finished"] is False and env.terrain_config.enabled_obstacles == ("stump",)
    _, info = env.reset(options={"task": BIPEDAL_TASK_SPACE.as_mapping(THETA_E), "level_seed": 2})
    assert info["task"].tolist() == THETA_E.tolist() and obstacles(env) == []  # an explicit task wins
    _, info = ParametricBipedalWalker().reset(seed=0)
    np.testing.assert_array_equal(info["task"], BIPEDAL_TASK_SPACE.target_task)  # default θ_t
    with pytest.raises(InvalidTaskError, match="stump_height_high"):
        env.reset(options={"task": task().tolist()[:4] + [6, 0, 0, 1]})
    with pytest.raises(InvalidTaskError):
        ParametricBipedalWalker(fixed_task=[0] * 7)
    restored = pickle.loads(pickle.dumps(env))
    np.testing.assert_array_equal(restored.fixed_task, env.fixed_task)


# ---------------------------------------------------------------------------- episodes, checks
def test_random_policy_runs_full_episodes_on_the_target() -> None:
    env = gym.make("ParametricBipedalWalker-v0")
    env.action_space.seed(0)
    lengths = []
    for episode in range(6):  # with these seeds episodes 0-4 fall, episode 5 runs to the limit
        _, info = env.reset(seed=episode)
        np.testing.assert_array_equal(info["task"], BIPEDAL_TASK_SPACE.target_task)
        for steps in range(1, MAX_EPISODE_STEPS + 1):
            obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
            assert obs.shape == (24,) and np.isfinite(reward) and isinstance(info["finished"], bool)
            if terminated or truncated:
                break
        assert terminated or truncated
        assert truncated == (steps == MAX_EPISODE_STEPS and not terminated)
        lengths.append(steps)
    env.close()
    assert MAX_EPISODE_STEPS in lengths  # at least one episode ran the whole 2000 steps


def test_finished_reports_passing_the_end_of_the_terrain(env: ParametricBipedalWalker) -> None:
    env.reset(options={"task": THETA_E, "level_seed": 0})
    _, _, terminated, _, info = env.step(np.zeros(4))
    assert info["finished"] is False and not terminated
    shift = env.finish_x + 0.5 - env.hull.position[0]
    for body in (env.hull, *env.legs):  # carry the whole walker past the end
        body.position = (body.position[0] + shift, body.position[1])
    _, _, terminated, _, info = env.step(np.zeros(4))
    assert info["finished"] is True and terminated


@pytest.mark.parametrize("env_id", ["ParametricBipedalWalker-v0", "BipedalWalkerMax-v0"])
def test_env_checker_passes(env_id: str) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(gym.make(env_id).unwrapped)


def test_rgb_array_rendering_headless() -> None:
    env = gym.make("BipedalWalkerStairs-v0", render_mode="rgb_array")
    env.reset(seed=0)
    env.step(env.action_space.sample())
    frame = env.render()
    assert frame.shape == (gym_walker.VIEWPORT_H, gym_walker.VIEWPORT_W, 3) and frame.dtype == np.uint8
    assert frame.std() > 10
    env.close()


# ------------------------------------------------------------------------- mutation, easy start
def test_mutation_edits_one_axis_by_its_step() -> None:
    rng = np.random.default_rng(0)
    middle = (BIPEDAL_TASK_SPACE.low + BIPEDAL_TASK_SPACE.high) / 2
    middle[7] = 5
    directions, seeds = set(), set()
    for _ in range(400):
        child, seed = mutate(middle, rng, n_edits=1)
        changed = np.flatnonzero(child != middle)
        assert len(changed) <= 1
        seeds.add(seed)
        if len(changed) == 0:
            directions.add(0)
            continue
        (axis,) = changed
        delta = child[axis] - middle[axis]
        directions.add(int(np.sign(delta)))
        if NAMES[axis] == "ground_roughness":
            assert 0 < abs(delta) <= 0.6
        else:
            assert abs(delta) == pytest.approx(MUTATION_STEPS[NAMES[axis]])
    assert directions == {-1, 0, 1} and len(seeds) == 400


def test_mutation_clips_to_bounds_and_keeps_integers() -> None:
    rng = np.random.default_rng(1)
    for start in (BIPEDAL_TASK_SPACE.low, BIPEDAL_TASK_SPACE.high):
        theta = start
        for _ in range(50):
            theta, _ = mutate(theta, rng, n_edits=3)
            assert BIPEDAL_TASK_SPACE.contains(theta) and theta[7] == round(theta[7])
    child, seed = mutate(THETA_E, np.random.default_rng(2), n_edits=0)
    np.testing.assert_array_equal(child, THETA_E)
    assert isinstance(seed, int)
    a, b = mutate(THETA_E, np.random.default_rng(3)), mutate(THETA_E, np.random.default_rng(3))
    np.testing.assert_array_equal(a[0], b[0])
    assert a[1] == b[1]
    with pytest.raises(ValueError, match="n_edits"):
        mutate(THETA_E, rng, n_edits=-1)
    with pytest.raises(InvalidTaskError):
        mutate([0] * 8, rng)  # stair_steps 0 is outside Θ


@pytest.mark.parametrize("rng", [0, np.random.RandomState(0), None])
def test_mutate_and_sample_easy_need_a_generator(rng) -> None:
    """An int seed (or a legacy RandomState) is refused up front, saying what to pass."""
    with pytest.raises(TypeError, match=r"mutate: rng must be a numpy Generator \(numpy.random.default_rng\(seed\)\)"):
        mutate(THETA_E, rng)
    with pytest.raises(TypeError, match=r"sample_easy: rng must be a numpy Generator .*got " + re.escape(repr(rng))):
        sample_easy(rng)


def test_easy_region_samples() -> None:
    rng = np.random.default_rng(0)
    samples = np.array([sample_easy(rng) for _ in range(300)])
    for column, name in enumerate(NAMES):
        low, high = EASY_REGION[name]
        assert samples[:, column].min() >= low and (samples[:, column].max() < high or low == high)
    assert np.all(samples[:, [1, 3, 5]] <= samples[:, [2, 4, 6]])
    assert all("pit" not in TerrainConfig.from_task(t).enabled_obstacles for t in samples)
    assert np.all(samples[:, 7] == 1)


# ------------------------------------------------------------------------ suite, registration
def test_zero_shot_suite_declaration() -> None:
    assert list(ZERO_SHOT_SUITE) == [
        "BipedalWalker",
        "BipedalWalkerHardcore",
        "PitGap",
        "Roughness",
        "Stairs",
        "Stump",
        "BipedalWalkerMax",
    ]
    tasks = {name: entry.task for name, entry in ZERO_SHOT_SUITE.items()}
    assert tasks["BipedalWalker"] is None and tasks["BipedalWalkerHardcore"] is None
    assert tasks["Stairs"] == (0, 0, 0, 0, 0, 2, 2, 5)
    assert tasks["PitGap"] == (0, 5, 5, 0, 0, 0, 0, 1)
    assert tasks["Stump"] == (0, 0, 0, 2, 2, 0, 0, 1)
    assert tasks["Roughness"] == (5, 0, 0, 0, 0, 0, 0, 1)
    assert tasks["BipedalWalkerMax"] == tuple(BIPEDAL_TASK_SPACE.target_task)
    assert gym.spec(ZERO_SHOT_SUITE["BipedalWalkerHardcore"].env_id).kwargs == {"hardcore": True}
    for name, entry in ZERO_SHOT_SUITE.items():
        env = entry.make()
        _, info = env.reset(seed=0)
        if entry.task is not None:
            assert info["task"].tolist() == list(entry.task)
            assert env.spec.max_episode_steps == MAX_EPISODE_STEPS
        env.close()


def test_evaluate_zero_shot() -> None:
    still = lambda obs: np.zeros((len(obs), 4))  # noqa: E731
    result = evaluate_zero_shot(still, episodes=2, seed=0, max_episode_steps=15)
    assert list(result) == [*ZERO_SHOT_SUITE, "composite"]
    assert result["composite"] == pytest.approx(np.mean([result[name] for name in ZERO_SHOT_SUITE]))
    single = evaluate_zero_shot(lambda obs: np.zeros(4), episodes=2, batched=False, max_episode_steps=15)
    assert single == result
    with pytest.raises(ValueError, match="unknown zero-shot envs"):
        evaluate_zero_shot(still, names=["Hardcore"])
    # one name as a string is that env, not the envs 'S', 't', 'u', ...
    one = evaluate_zero_shot(still, episodes=2, names="Stump", max_episode_steps=15)
    assert one == {"Stump": result["Stump"], "composite": result["Stump"]}
    with pytest.raises(ValueError, match="at least one zero-shot env"):
        evaluate_zero_shot(still, names=[])
    with pytest.raises(ValueError, match="shape"):
        evaluate_zero_shot(lambda obs: np.zeros(4), names=["Stump"], episodes=2, max_episode_steps=2)
    # the unbatched path checks each action's shape too (a (3,) action was an IndexError)
    for action in (np.zeros(3), np.zeros(5), np.zeros((1, 4))):
        with pytest.raises(
            ValueError, match=r"unbatched policy_fn must return shape \(4,\), got " + re.escape(str(action.shape))
        ):
            evaluate_zero_shot(lambda obs, a=action: a, batched=False, names="Stump", episodes=1, max_episode_steps=2)


def test_registration(registered: list[str]) -> None:
    assert register_bipedal_envs() == registered  # idempotent
    assert registered[:2] == ["ParametricBipedalWalker-v0", "CurriculumBipedalWalker-v0"]
    for env_id in registered[2:] + registered[:1]:
        assert gym.spec(env_id).max_episode_steps == MAX_EPISODE_STEPS
    assert gym.spec("CurriculumBipedalWalker-v0").vector_entry_point is not None
    env = gym.make("CurriculumBipedalWalker-v0", teacher="domain_randomization", seed=0)
    _, info = env.reset()
    assert BIPEDAL_TASK_SPACE.contains(info["task"])
    env.close()
    vector = gym.make_vec("CurriculumBipedalWalker-v0", num_envs=2, teacher="curate", seed=0)
    obs, _ = vector.reset(seed=0)
    obs, _, _, _, info = vector.step(vector.action_space.sample())
    assert obs.shape == (2, 24) and info["finished"].shape == (2,)
    vector.close()


def test_module_imports_and_registers_without_box2d() -> None:
    script = """
import sys
sys.modules["Box2D"] = None  # as if gymnasium[box2d] were not installed
import gymnasium as gym
from gymnasium.error import DependencyNotInstalled
import numpy as np
import curriculum_envs.bipedal as bipedal
assert "BipedalWalkerMax-v0" in bipedal.register_bipedal_envs()
bipedal.mutate(bipedal.BIPEDAL_TASK_SPACE.easiest, np.random.default_rng(0))
try:
    gym.make("BipedalWalkerMax-v0")
except DependencyNotInstalled as error:
    assert "curriculum-envs[box2d]" in str(error)
else:
    raise AssertionError("made a Box2D env without Box2D")
"""
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr


def test_module_doctests() -> None:
    failures, tried = doctest.testmod(bipedal)
    assert tried > 10 and failures == 0
