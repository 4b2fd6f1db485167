"""Tests of ParametricMultiRoom on real minigrid: layout, horizon, reward, seeding, validation."""

from __future__ import annotations

import math
from collections import deque

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from minigrid.core.constants import DIR_TO_VEC

from curriculum_envs.errors import InvalidActionError, InvalidTaskError
from curriculum_envs.multiroom import (
    MAX_ROOM_SIZE,
    MIN_ROOM_SIZE,
    MULTIROOM_TASK_SPACE,
    ParametricMultiRoom,
)
from curriculum_envs.parametric import task_space_of

LEFT, RIGHT, FORWARD, TOGGLE, DONE = 0, 1, 2, 5, 6


@pytest.fixture
def env() -> ParametricMultiRoom:
    environment = ParametricMultiRoom()
    yield environment
    environment.close()


def layout(env: ParametricMultiRoom) -> tuple[bytes, tuple[int, int], int]:
    """Everything that defines an initial state: the encoded grid and the agent's pose."""
    base = env.unwrapped
    return base.grid.encode().tobytes(), tuple(int(v) for v in base.agent_pos), int(base.agent_dir)


def shortest_plan(env: ParametricMultiRoom) -> list[int]:
    """BFS over (x, y, direction) with left/right/forward; doors count as passable.

    Closed doors are opened on the way by :func:`follow`, so the plan itself only turns and moves.
    """
    base = env.unwrapped
    start = (*(int(v) for v in base.agent_pos), int(base.agent_dir))
    parents: dict[tuple[int, int, int], tuple[tuple[int, int, int], int] | None] = {start: None}
    queue = deque([start])
    while queue:
        state = queue.popleft()
        x, y, d = state
        cell = base.grid.get(x, y)
        if cell is not None and cell.type == "goal":
            plan = []
            while parents[state] is not None:
                state, action = parents[state]
                plan.append(action)
            return plan[::-1]
        dx, dy = DIR_TO_VEC[d]
        front = base.grid.get(x + dx, y + dy)
        successors = [((x, y, (d - 1) % 4), LEFT), ((x, y, (d + 1) % 4), RIGHT)]
        if front is None or front.type in ("goal", "door"):
            successors.append(((x + dx, y + dy, d), FORWARD))
        for nxt, action in successors:
            if nxt not in parents:
                parents[nxt] = (state, action)
                queue.append(nxt)
    raise AssertionError("no path to the goal")


def follow(env: ParametricMultiRoom, plan: list[int]) -> tuple[float, bool, bool, int]:
    """Execute ``plan``, toggling closed doors open first; return (reward, terminated, truncated, steps)."""
    base = env.unwrapped
    steps = 0
    for action in plan:
        front = base.grid.get(*base.front_pos)
        if action == FORWARD and front is not None and front.type == "door" and not front.is_open:
            _, reward, terminated, truncated, _ = env.step(TOGGLE)
            steps += 1
            assert reward == 0 and not terminated
        _, reward, terminated, truncated, _ = env.step(action)
        steps += 1
        if terminated or truncated:
            return float(reward), terminated, truncated, steps
        assert reward == 0
    return float(reward), terminated, truncated, steps


def test_gymnasium_env_checker_passes() -> None:
    env = ParametricMultiRoom()
    check_env(env, skip_render_check=True)
    env.close()


def test_spaces_and_observation_keys(env: ParametricMultiRoom) -> None:
    assert set(env.observation_space.spaces) == {"image", "direction"}
    assert env.observation_space["image"].shape == (7, 7, 3)
    assert env.observation_space["image"].dtype == np.uint8
    assert env.observation_space["direction"] == gym.spaces.Discrete(4)
    assert env.action_space == gym.spaces.Discrete(7)
    obs, _ = env.reset(seed=1)
    assert set(obs) == {"image", "direction"}
    assert obs in env.observation_space
    obs, *_ = env.step(FORWARD)
    assert set(obs) == {"image", "direction"}
    assert obs in env.observation_space


@pytest.mark.parametrize("rooms", [1, 2, 3, 4])
def test_exactly_theta_rooms_of_size_4_to_7_on_13x13(env: ParametricMultiRoom, rooms: int) -> None:
    for level_seed in range(20):
        _, info = env.reset(options={"task": [rooms], "level_seed": level_seed})
        base = env.unwrapped
        assert len(base.rooms) == rooms == info["rooms"]
        assert (base.grid.width, base.grid.height) == (13, 13)
        for room in base.rooms:
            assert all(MIN_ROOM_SIZE <= side <= MAX_ROOM_SIZE for side in room.size), room.size
            assert room.top[0] >= 0 and room.top[1] >= 0
            assert room.top[0] + room.size[0] <= 13 and room.top[1] + room.size[1] <= 13
        np.testing.assert_array_equal(info["task"], [float(rooms)])
        assert info["task"].dtype == np.float64
        assert info["level_seed"] == level_seed


def test_room_sizes_reach_both_bounds(env: ParametricMultiRoom) -> None:
    """maxRoomSize is inclusive in minigrid: sides 4 and 7 both occur."""
    sides = set()
    for level_seed in range(30):
        env.reset(options={"task": {"rooms": 1}, "level_seed": level_seed})
        sides.update(env.unwrapped.rooms[0].size)
    assert sides == {4, 5, 6, 7}


def test_task_forms_and_default_target(env: ParametricMultiRoom) -> None:
    for task in ([2], np.array([2.0]), {"rooms": 2}, 2):
        _, info = env.reset(options={"task": task, "level_seed": 0})
        assert info["rooms"] == 2
    _, info = env.reset(seed=3)
    assert info["rooms"] == 4
    np.testing.assert_array_equal(info["task"], [4.0])
    assert info["level_seed"] == -1


@pytest.mark.parametrize("rooms", [1, 2, 3, 4])
def test_max_steps_fixed_at_80_and_noop_episode_truncates_there(env: ParametricMultiRoom, rooms: int) -> None:
    env.reset(options={"task": [rooms], "level_seed": 5})
    assert env.unwrapped.max_steps == 80
    for step in range(1, 81):
        _, reward, terminated, truncated, _ = env.step(DONE)
        assert reward == 0 and not terminated
        assert truncated == (step == 80)


def test_custom_max_steps_is_respected() -> None:
    env = ParametricMultiRoom(max_steps=10)
    env.reset(options={"task": [4], "level_seed": 0})
    assert env.unwrapped.max_steps == 10
    truncated = [env.step(DONE)[3] for _ in range(10)]
    assert truncated == [False] * 9 + [True]


@pytest.mark.parametrize("rooms", [1, 2, 3])
def test_goal_reward_is_time_discounted(env: ParametricMultiRoom, rooms: int) -> None:
    checked = 0
    for level_seed in range(6):
        env.reset(options={"task": [rooms], "level_seed": level_seed})
        plan = shortest_plan(env)
        if len(plan) + rooms - 1 > 80:  # one toggle per door
            continue
        reward, terminated, truncated, steps = follow(env, plan)
        assert terminated and not truncated
        assert math.isclose(reward, 1 - 0.9 * steps / 80, abs_tol=1e-6)
        checked += 1
    assert checked >= 3


def test_same_level_seed_gives_same_initial_state(env: ParametricMultiRoom) -> None:
    for rooms in (1, 4):
        options = {"task": [rooms], "level_seed": 42}
        env.reset(seed=0, options=options)
        first = layout(env)
        env.step(FORWARD)
        env.reset(seed=123)  # intervening episode of another level
        env.reset(seed=999, options=options)  # the level seed, not `seed`, pins the level
        assert layout(env) == first
        other = ParametricMultiRoom()
        other.reset(options=options)
        assert layout(other) == first


def test_different_level_seeds_give_different_layouts(env: ParametricMultiRoom) -> None:
    layouts = set()
    for level_seed in range(10):
        env.reset(options={"task": [3], "level_seed": level_seed})
        layouts.add(layout(env))
    assert len(layouts) >= 8


@pytest.mark.parametrize(
    ("task", "pattern"),
    [
        ([0], r"'rooms'.*\b0\b.*\[1, 4\]"),
        ([5], r"'rooms'.*\b5\b.*\[1, 4\]"),
        ({"rooms": 5}, r"'rooms'.*\b5\b"),
        ([2.5], r"'rooms'.*2\.5"),
        ([float("nan")], r"'rooms'.*nan"),
        ([1, 2], r"\(2,\).*'rooms'"),
        ({"doors": 2}, r"'doors'.*'rooms'"),
        ("four", r"four"),
    ],
)
def test_invalid_tasks_raise_naming_axis_and_value(env: ParametricMultiRoom, task: object, pattern: str) -> None:
    with pytest.raises(InvalidTaskError, match=pattern):
        env.reset(options={"task": task})


def test_task_space_declaration() -> None:
    env = ParametricMultiRoom()
    assert task_space_of(env) is MULTIROOM_TASK_SPACE
    assert env.metadata["task_space"] is MULTIROOM_TASK_SPACE
    assert "rgb_array" in env.metadata["render_modes"] and "render_fps" in env.metadata
    space = MULTIROOM_TASK_SPACE
    assert space.names == ("rooms",) and space.axes[0].is_integer
    np.testing.assert_array_equal(space.easiest, [1.0])
    np.testing.assert_array_equal(space.target_task, [4.0])
    assert space.solved_threshold == 0.7
    curate = space.teacher_defaults["curate"]
    assert curate["samples_per_round"] == 8
    assert curate["sync_frames"] == 1048576
    assert curate["window_frames"] == 32 * 256


def test_rgb_array_render() -> None:
    env = ParametricMultiRoom(render_mode="rgb_array")
    env.reset(options={"task": [2], "level_seed": 1})
    frame = env.render()
    assert isinstance(frame, np.ndarray) and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.dtype == np.uint8
    env.close()


def test_setting_arguments_cannot_be_overridden() -> None:
    with pytest.raises(TypeError, match="maxNumRooms"):
        ParametricMultiRoom(maxNumRooms=6)
    with pytest.raises(TypeError, match="width"):
        ParametricMultiRoom(width=25)
    with pytest.raises(ValueError, match="max_steps"):
        ParametricMultiRoom(max_steps=0)


@pytest.mark.parametrize(
    "action, shown",
    [
        (7, "7"),
        (-1, "-1"),
        ([2, 1], r"\[2, 1\]"),
        (np.array([2, 1]), r"array\(\[2, 1\]\)"),
        (2.5, "2.5"),
        ("left", "'left'"),
        (True, "True"),
        (None, "None"),
    ],
)
def test_a_bad_action_is_refused_by_name_and_uses_no_step(env: ParametricMultiRoom, action, shown: str) -> None:
    env.reset(options={"task": [2], "level_seed": 3})
    before = layout(env), env.unwrapped.step_count
    with pytest.raises(
        InvalidActionError,
        match=rf"action {shown} is not an action of Discrete\(7\): expected one "
        r"integer in 0\.\.6 \(0 left, 1 right, 2 forward, .*6 done\)",
    ):
        env.step(action)
    assert (layout(env), env.unwrapped.step_count) == before  # minigrid counts a step before it reads the action


def test_every_form_of_an_action_number_is_taken(env: ParametricMultiRoom) -> None:
    env.reset(options={"task": [1], "level_seed": 0})
    for action in (LEFT, np.int64(RIGHT), np.array(LEFT), np.array([RIGHT]), float(LEFT)):
        env.step(action)
    assert env.unwrapped.step_count == 5
