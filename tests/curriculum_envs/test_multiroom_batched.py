"""BatchedMultiRoom plays exactly MiniGrid's MultiRoom (ParametricMultiRoom), for every slot at once.

The lockstep tests drive both envs with the same tasks, level seeds and actions (random, and a
scripted agent that opens doors and reaches goals); benchmarks/multiroom_lockstep.py runs the
same driver over thousands of episodes.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from minigrid.core.grid import Grid
from minigrid.core.world_object import Door, Wall

from curriculum_envs.errors import InvalidTaskError
from curriculum_envs.multiroom import ParametricMultiRoom
from curriculum_envs.multiroom_batched import _PAD, _SIDE, BatchedMultiRoom, _views, visibility_table
from curriculum_envs.multiroom_levels import (
    CELL_TRANSPARENT,
    EMPTY,
    WALL,
    ExactIntegers,
    MultiRoomLevels,
    decode_cells,
    door_code,
)
from curriculum_envs.slots import SlotVectorEnv

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "multiroom_lockstep.py"


def _lockstep_module():
    spec = importlib.util.spec_from_file_location("multiroom_lockstep", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


# ------------------------------------------------------------------ exactly MiniGrid
def test_lockstep_with_random_actions_on_every_rooms_count():
    covered = _lockstep_module().lockstep(120, "random", num_envs=12, max_steps=40, seed=1)
    assert covered["episodes"] >= 120
    assert set(covered["rooms"]) == {1, 2, 3, 4} and min(covered["rooms"].values()) >= 15
    assert covered["truncated"] > 0 and covered["toggles"] > 0


def test_lockstep_with_a_scripted_agent_that_opens_doors_and_reaches_goals():
    module = _lockstep_module()
    covered = module.lockstep(160, "scripted", num_envs=12, seed=2)
    assert set(covered["rooms"]) == {1, 2, 3, 4}
    assert covered["goals"] >= 140, covered  # the agent solves nearly every level, four rooms too
    assert covered["toggles"] >= 160 and covered["longest_goal"] >= 30
    # a short horizon: goals reached on the last step (terminated and truncated at once) as well
    short = module.lockstep(80, "scripted", num_envs=12, max_steps=30, epsilon=0.5, seed=3)
    assert short["truncated"] > 0 and short["goals"] > 0


def test_visibility_table_is_minigrids_process_vis_on_random_views():
    rng = np.random.default_rng(0)
    table = visibility_table()
    for _ in range(300):
        opaque = rng.random((7, 7)) < rng.uniform(0.1, 0.7)
        grid = Grid(7, 7)
        for i, j in zip(*np.nonzero(opaque)):
            grid.set(int(i), int(j), Wall() if rng.random() < 0.5 else Door("red", is_open=False))
        grid.set(3, 6, None)
        expected = grid.process_vis(agent_pos=(3, 6))
        visible, seen = 1 << 3, np.zeros((7, 7), dtype=bool)
        for j in range(6, -1, -1):
            clear = sum(int(not opaque[i, j] or (i, j) == (3, 6)) << i for i in range(7))
            outcome = int(table[visible | clear << 7])
            seen[:, j] = [(outcome >> i) & 1 for i in range(7)]
            visible = outcome >> 7
        np.testing.assert_array_equal(seen, expected)


def test_views_match_minigrid_for_every_direction_and_door_state():
    """The gathered, occluded, encoded view equals gen_obs() over whole random layouts."""
    env = ParametricMultiRoom()
    batched = BatchedMultiRoom(4)
    rng = np.random.default_rng(5)
    for seed in range(12):
        env.reset(options={"task": [int(rng.integers(1, 5))], "level_seed": seed})
        batched.start_slots([0], [[env.rooms_target]], [seed])
        doors = [
            (x, y)
            for x in range(13)
            for y in range(13)
            if (cell := env.grid.get(x, y)) is not None and cell.type == "door"
        ]
        grid = batched._cells[0].reshape(_SIDE, _SIDE)
        for x, y in doors[: len(doors) // 2 + 1]:  # open some doors in both
            env.grid.get(x, y).is_open = True
            grid[y + _PAD, x + _PAD] ^= 1
        free = [
            (x, y)
            for x in range(13)
            for y in range(13)
            if env.grid.get(x, y) is None or env.grid.get(x, y).can_overlap()
        ]
        for _ in range(10):
            x, y = free[int(rng.integers(len(free)))]
            for direction in range(4):
                env.agent_pos, env.agent_dir = (x, y), direction
                at = np.array([batched._base[0] + (y + _PAD) * _SIDE + x + _PAD])
                image = _views(batched._flat, at, np.array([direction]))[0]
                np.testing.assert_array_equal(image, env.gen_obs()["image"])


def test_exact_integers_are_numpys_draws():
    probe = np.random.default_rng(3)
    for seed in (0, 5, 2**62 + 1):
        reference, exact = seeding.np_random(seed)[0], ExactIntegers(seed)
        for _ in range(3000):
            low = int(probe.integers(-50, 50))
            high = low + int(probe.choice([1, 2, 3, 6, 9, 13, 1000, 2**31 + 5, 2**32 - 1]))
            assert exact.integers(low, high) == int(reference.integers(low, high))
    with pytest.raises(ValueError, match="low >= high"):
        ExactIntegers(0).integers(3, 3)


def test_levels_are_parametric_multirooms_and_the_cache_is_bounded():
    levels = MultiRoomLevels(cache_size=8)
    env = ParametricMultiRoom()
    for rooms in (1, 2, 3, 4):
        for seed in (0, 99, 2**40):
            level = levels.make(rooms, seed)
            env.reset(options={"task": [rooms], "level_seed": seed})
            np.testing.assert_array_equal(decode_cells(level.cells), env.grid.encode())
            assert level.agent_pos == tuple(int(v) for v in env.agent_pos) and level.agent_dir == env.agent_dir
            assert level.goal_pos == tuple(int(v) for v in env.goal_pos) and level.rooms == rooms
    assert len(levels) == 8 and levels.generated == 12
    assert levels.make(4, 2**40) is levels.make(4, 2**40) and levels.generated == 12  # a hit
    levels.make(1, 0)
    assert levels.generated == 13  # evicted long ago
    with pytest.raises(ValueError, match="cache_size must be a non-negative integer"):
        MultiRoomLevels(cache_size=-1)


# ------------------------------------------------------------------ slot protocol
def test_slot_protocol_starts_given_levels_and_idle_slots_keep_their_state():
    envs = BatchedMultiRoom(4)
    assert isinstance(envs, SlotVectorEnv) and envs.can_idle_slots
    obs, infos = envs.start_slots(np.array([2, 0]), np.array([[3], [1]]), np.array([11, -1]))
    twin = ParametricMultiRoom()
    first, _ = twin.reset(options={"task": [3], "level_seed": 11})
    np.testing.assert_array_equal(obs["image"][0], first["image"])
    np.testing.assert_array_equal(infos["_task"], [True, False, True, False])
    assert infos["level_seed"][2] == 11 and infos["level_seed"][0] >= 0 and infos["rooms"].tolist() == [1, 0, 3, 0]
    with pytest.raises(RuntimeError, match=r"slots \[1, 3\] have no episode running"):
        envs.step_slots(np.zeros(4, dtype=np.int64))
    envs.start_slots([1, 3], [[2], [2]], [5, 6])
    before = envs._observation()
    active = np.array([False, True, False, True])
    after, reward, terminated, truncated, _ = envs.step_slots(np.array([1, 1, 1, 1]), active)
    for i in (0, 2):
        np.testing.assert_array_equal(after["image"][i], before["image"][i])
        assert after["direction"][i] == before["direction"][i] and reward[i] == 0 and not terminated[i] | truncated[i]
    np.testing.assert_array_equal(after["direction"][[1, 3]], (before["direction"][[1, 3]] + 1) % 4)
    assert envs.get_attr("step_count") == (0, 1, 0, 1)


def test_many_target_episodes_start_at_once_and_replay_in_minigrid():
    envs = BatchedMultiRoom(6)
    seeds = np.arange(100, 106)
    obs, infos = envs.start_slots(np.arange(6), np.full((6, 1), 4), seeds)
    for i, seed in enumerate(seeds):
        twin, _ = ParametricMultiRoom().reset(options={"task": [4], "level_seed": int(seed)})
        np.testing.assert_array_equal(obs["image"][i], twin["image"])
    assert infos["rooms"].tolist() == [4] * 6


# -------------------------------------------------------------- gymnasium's vector face
def test_reset_options_broadcast_per_slot_and_drawn_level_seeds_replay():
    envs = BatchedMultiRoom(3, seed=0)
    obs, infos = envs.reset(seed=7, options={"task": {"rooms": 2}})
    assert infos["task"].tolist() == [[2.0]] * 3 and infos["rooms"].tolist() == [2, 2, 2]
    assert infos["_level_seed"].all() and len(set(infos["level_seed"].tolist())) == 3
    for i in range(3):  # every drawn level can be replayed in MiniGrid
        twin, info = ParametricMultiRoom().reset(options={"task": [2], "level_seed": int(infos["level_seed"][i])})
        np.testing.assert_array_equal(obs["image"][i], twin["image"])
    _, again = envs.reset(seed=7, options={"task": [2]})
    np.testing.assert_array_equal(again["level_seed"], infos["level_seed"])  # same seed, same levels
    _, per_slot = envs.reset(options={"task": [[1], [3], [4]], "level_seed": [5, None, 9]})
    assert per_slot["rooms"].tolist() == [1, 3, 4] and per_slot["level_seed"][[0, 2]].tolist() == [5, 9]
    _, target = envs.reset(options={"level_seed": 3})
    assert target["task"].tolist() == [[4.0]] * 3 and target["level_seed"].tolist() == [3, 3, 3]
    mask = np.array([False, True, False])
    _, masked = envs.reset(options={"reset_mask": mask, "task": [1]})
    np.testing.assert_array_equal(masked["_task"], mask)
    assert masked["rooms"].tolist() == [0, 1, 0]


@pytest.mark.parametrize("mode", list(AutoresetMode))
def test_autoreset_modes_follow_syncvectorenv(mode):
    """Same tasks, level seeds and actions as gymnasium's SyncVectorEnv of ParametricMultiRoom:
    identical up to each slot's first end, and the same autoreset structure at it."""
    n, horizon = 3, 6
    batched = BatchedMultiRoom(n, max_steps=horizon, autoreset_mode=mode)
    sync = SyncVectorEnv([lambda: ParametricMultiRoom(max_steps=horizon)] * n, autoreset_mode=mode)
    options = {"task": [2], "level_seed": 4}
    obs_b, _ = batched.reset(options=options)
    obs_s, _ = sync.reset(options=options)
    np.testing.assert_array_equal(obs_b["image"], obs_s["image"])
    rng = np.random.default_rng(0)
    for step in range(horizon + 2):
        actions = rng.integers(0, 3, n)
        if mode == AutoresetMode.DISABLED and step == horizon:
            with pytest.raises(RuntimeError, match="reset_mask"):
                batched.step(actions)
            mask = np.ones(n, dtype=bool)
            batched.reset(options={"reset_mask": mask, **options})
            sync.reset(options={"reset_mask": mask, **options})
        out_b, out_s = batched.step(actions), sync.step(actions)
        (obs_b, rew_b, term_b, trunc_b, info_b), (obs_s, rew_s, term_s, trunc_s, info_s) = out_b, out_s
        np.testing.assert_array_equal(rew_b, rew_s)
        np.testing.assert_array_equal(term_b, term_s)
        np.testing.assert_array_equal(trunc_b, trunc_s)
        assert set(info_b) == set(info_s) | (
            {"level_seed", "_level_seed", "task", "_task"} if "rooms" in info_s else set()
        )
        last = step == horizon - 1  # every slot's episode ends on this step
        if step < horizon - 1 or (last and mode != AutoresetMode.SAME_STEP) or mode == AutoresetMode.DISABLED:
            np.testing.assert_array_equal(obs_b["image"], obs_s["image"])  # autoresets: θ_t, other levels
        if mode == AutoresetMode.SAME_STEP and last:
            assert info_b["_final_obs"].all() and info_b["_final_info"].all() and info_b["final_info"] == {}
            for i in range(n):
                np.testing.assert_array_equal(info_b["final_obs"][i]["image"], info_s["final_obs"][i]["image"])
            assert info_b["rooms"].tolist() == [4] * n and (info_b["level_seed"] >= 0).all()  # θ_t, a fresh level
        if mode == AutoresetMode.NEXT_STEP and step == horizon:
            assert (rew_b == 0).all() and info_b["_rooms"].all() and info_b["rooms"].tolist() == [4] * n
    batched.close()
    sync.close()


def test_render_get_attr_call_and_set_attr_speak_minigrid():
    envs = BatchedMultiRoom(2, render_mode="rgb_array", tile_size=8)
    twin = ParametricMultiRoom(render_mode="rgb_array", tile_size=8)
    envs.reset(options={"task": [[3], [1]], "level_seed": [8, 2]})
    twin.reset(options={"task": [3], "level_seed": 8})
    for action in (2, 1, 2, 5, 2):
        envs.step(np.array([action, 0]))
        twin.step(action)
    np.testing.assert_array_equal(envs.render(0), twin.render())
    assert len(envs.render()) == 2 and envs.render(slot=1).ndim == 3
    assert envs.get_attr("agent_pos")[0] == tuple(twin.agent_pos) and envs.get_attr("step_count") == (5, 5)
    assert envs.call("grid")[0] == twin.grid  # MiniGrid's own Grid equality (encodings)
    assert [room.top for room in envs.get_attr("rooms")[0]] == [room.top for room in twin.rooms]
    assert envs.get_attr("goal_pos")[0] == tuple(int(v) for v in twin.goal_pos)
    np.testing.assert_array_equal(envs.call("gen_obs")[0]["image"], twin.gen_obs()["image"])
    envs.set_attr("probe", [1, 2])
    assert envs.get_attr("probe") == (1, 2)
    envs.set_attr("max_steps", 6)
    _, _, _, truncated, _ = envs.step(np.zeros(2, dtype=np.int64))
    assert truncated.all()
    with pytest.raises(AttributeError, match="'agent_pos' is held in BatchedMultiRoom's arrays"):
        envs.set_attr("agent_pos", (1, 1))
    with pytest.raises(ValueError, match="max_steps must be a positive integer"):
        envs.set_attr("max_steps", 0)
    assert BatchedMultiRoom(1).render() is None
    envs.close()


def test_bad_actions_and_options_raise_clear_errors_and_change_nothing():
    envs = BatchedMultiRoom(3)
    envs.reset(seed=0, options={"task": [2]})
    state = (
        envs._observation()["image"].copy(),
        envs._at.copy(),
        envs._dir.copy(),
        envs._steps.copy(),
        envs._cells.copy(),
    )
    bad_calls = [
        (
            lambda: envs.step(np.array([0, 7, 1])),
            ValueError,
            r"action 7 of slot 1 is not a MiniGrid action; expected 0 to 6",
        ),
        (lambda: envs.step(np.array([0, -1, 1])), ValueError, r"action -1 of slot 1 .* expected 0 to 6"),
        (lambda: envs.step(np.array([0, 1])), ValueError, r"actions must have shape \(3,\).*got shape \(2,\)"),
        (lambda: envs.step(np.zeros((3, 1), dtype=int)), ValueError, r"must have shape \(3,\)"),
        (lambda: envs.step(np.array([0.5, 1, 1])), ValueError, "whole numbers 0 to 6"),
        (lambda: envs.step(np.array(["a", "b", "c"])), ValueError, "whole numbers 0 to 6"),
        (
            lambda: envs.step_slots(np.zeros(3, dtype=int), active=np.array([1, 0, 1])),
            ValueError,
            "boolean array of shape",
        ),
        (lambda: envs.reset(options={"task": [5]}), InvalidTaskError, "rooms"),
        (lambda: envs.reset(options={"task": [[1], [2]]}), InvalidTaskError, "2 tasks for 3 slots"),
        (lambda: envs.reset(options={"level_seed": -3}), InvalidTaskError, "level_seed must be a non-negative integer"),
        (lambda: envs.reset(options={"level_seed": [1, 2]}), InvalidTaskError, "2 level seeds for 3 slots"),
        (lambda: envs.reset(options={"tsk": [1]}), InvalidTaskError, "unknown reset options"),
        (lambda: envs.reset(options={"reset_mask": np.zeros(3, dtype=bool)}), ValueError, "reset_mask"),
        (lambda: envs.reset(seed=[1, 2, 3]), ValueError, "level_seed"),
        (lambda: envs.start_slots([0, 0], [[1], [1]], [1, 2]), ValueError, "must not repeat"),
        (lambda: envs.start_slots([3], [[1]], [1]), ValueError, r"slot indices must be in 0..2"),
    ]
    for call, error, message in bad_calls:
        with pytest.raises(error, match=message):
            call()
    after = (envs._observation()["image"], envs._at, envs._dir, envs._steps, envs._cells)
    for kept, now in zip(state, after):
        np.testing.assert_array_equal(kept, now)
    float_actions = envs.step(np.array([1.0, 2.0, 0.0]))  # whole floats are accepted
    assert float_actions[0]["image"].shape == (3, 7, 7, 3)
    with pytest.raises(ValueError, match="render_mode must be None or 'rgb_array'"):
        BatchedMultiRoom(2, render_mode="human")
    with pytest.raises(TypeError, match="see_through_walls"):
        BatchedMultiRoom(2, see_through_walls=True)
    with pytest.raises(ValueError, match="num_envs must be a positive integer"):
        BatchedMultiRoom(0)
    envs.close()
    with pytest.raises(RuntimeError, match="closed"):
        envs.step(np.zeros(3, dtype=int))


def test_cell_codes_are_minigrids_encoding():
    assert decode_cells(np.array([[EMPTY, WALL, door_code("blue", True), door_code("blue", False)]])).tolist() == [
        [[1, 0, 0]],
        [[2, 5, 0]],
        [[4, 2, 0]],
        [[4, 2, 1]],
    ]
    assert CELL_TRANSPARENT[door_code("red", True)] and not CELL_TRANSPARENT[door_code("red", False)]
    assert (
        gym.spaces.Dict(BatchedMultiRoom(1).single_observation_space.spaces) == ParametricMultiRoom().observation_space
    )


def test_make_vec_of_the_parametric_id_builds_the_batched_env_and_backend_minigrid_keeps_sync():
    envs = gym.make_vec("ParametricMultiRoom-v0", num_envs=3, max_steps=20)
    assert isinstance(envs, BatchedMultiRoom) and envs.max_steps == 20 and envs.spec.id == "ParametricMultiRoom-v0"
    minigrid = gym.make_vec("ParametricMultiRoom-v0", num_envs=3, backend="minigrid", max_steps=20)
    assert isinstance(minigrid, SyncVectorEnv)
    options = {"task": [3], "level_seed": 12}
    np.testing.assert_array_equal(envs.reset(options=options)[0]["image"], minigrid.reset(options=options)[0]["image"])
    actions = np.array([2, 1, 5])
    for _ in range(5):
        np.testing.assert_array_equal(envs.step(actions)[0]["image"], minigrid.step(actions)[0]["image"])
    for bad, message in (
        ({"backend": "procgen"}, "backend must be one of"),
        ({"asynchronous": True}, "no worker processes"),
        ({"max_episode_steps": 9}, "takes the horizon as max_steps"),
    ):
        with pytest.raises(ValueError, match=message):
            gym.make_vec("ParametricMultiRoom-v0", num_envs=2, **bad)
    envs.close()
    minigrid.close()
