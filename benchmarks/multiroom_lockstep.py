"""BatchedMultiRoom against MiniGrid in lockstep: identical at every step of every episode.

One :class:`~curriculum_envs.multiroom_batched.BatchedMultiRoom` of N slots and N
``ParametricMultiRoom`` envs play the same tasks (every θ, drawn uniformly), level seeds and
actions; at every step each slot's image, direction, reward, termination and truncation must
equal its MiniGrid twin's, and every first observation too. Each step a slot sits out with
probability ``--idle`` (its twin is not stepped; the slot must keep its observation and report
reward 0, no end). Two policies:

* ``random`` — uniform over the 7 actions (long episodes, mostly truncated at ``max_steps``);
* ``scripted`` — walks a shortest path to the goal over the level's grid (doors counted as
  passable), toggles closed doors open in front of it, and takes a random action with
  probability ``--epsilon`` (so doors also get closed again and paths are left and found).

Usage::

    python benchmarks/multiroom_lockstep.py                      # 2,000 episodes per policy
    python benchmarks/multiroom_lockstep.py --episodes 500 --max-steps 30

It raises on the first difference (naming the slot, step, task and level seed) and prints what
was covered: episodes per θ, steps, goals reached, doors toggled. tests/curriculum_envs/test_multiroom_batched.py
runs it on a few hundred episodes.
"""

from __future__ import annotations

import argparse
import time
from collections import Counter, deque

import numpy as np

from curriculum_envs.parametric import LEVEL_SEED_DRAW_BOUND
from curriculum_envs.multiroom import ParametricMultiRoom
from curriculum_envs.multiroom_batched import BatchedMultiRoom

_STEPS = ((1, 0), (0, 1), (-1, 0), (0, -1))  # MiniGrid's DIR_TO_VEC
_LEFT, _RIGHT, _FORWARD, _TOGGLE = 0, 1, 2, 5


def distances_to_goal(env: ParametricMultiRoom) -> np.ndarray:
    """Steps from every cell to the goal (``[x, y]``; −1 where unreachable), doors passable."""
    grid = env.grid
    dist = np.full((grid.width, grid.height), -1, dtype=np.int64)
    goal = tuple(int(v) for v in env.goal_pos)
    dist[goal] = 0
    queue = deque([goal])
    while queue:
        x, y = queue.popleft()
        for dx, dy in _STEPS:
            nx, ny = x + dx, y + dy
            if 0 <= nx < grid.width and 0 <= ny < grid.height and dist[nx, ny] < 0:
                cell = grid.get(nx, ny)
                if cell is None or cell.type in ("door", "goal"):
                    dist[nx, ny] = dist[x, y] + 1
                    queue.append((nx, ny))
    return dist


def scripted_action(env: ParametricMultiRoom, dist: np.ndarray) -> int:
    """The next action on a shortest path to the goal: turn toward it, open a door, go."""
    x, y = (int(v) for v in env.agent_pos)
    here = dist[x, y]
    for direction, (dx, dy) in enumerate(_STEPS):
        nx, ny = x + dx, y + dy
        if 0 <= nx < dist.shape[0] and 0 <= ny < dist.shape[1] and dist[nx, ny] == here - 1 >= 0:
            break
    else:
        return _FORWARD
    if direction != env.agent_dir:
        return _RIGHT if (direction - env.agent_dir) % 4 == 1 else _LEFT
    ahead = env.grid.get(nx, ny)
    if ahead is not None and ahead.type == "door" and not ahead.is_open:
        return _TOGGLE
    return _FORWARD


def lockstep(
    episodes: int,
    policy: str = "random",
    *,
    num_envs: int = 16,
    max_steps: int = 80,
    idle: float = 0.1,
    epsilon: float = 0.25,
    seed: int = 0,
) -> dict[str, object]:
    """Play ``episodes`` episodes in both envs, asserting equality; return what was covered."""
    if policy not in ("random", "scripted"):
        raise ValueError(f"policy must be 'random' or 'scripted', got {policy!r}")
    rng = np.random.default_rng(seed)
    batched = BatchedMultiRoom(num_envs, max_steps=max_steps)
    twins = [ParametricMultiRoom(max_steps=max_steps) for _ in range(num_envs)]
    dists: list[np.ndarray | None] = [None] * num_envs
    label: list[tuple[int, int]] = [(0, 0)] * num_envs
    covered = {
        "episodes": 0,
        "steps": 0,
        "goals": 0,
        "truncated": 0,
        "both": 0,
        "longest_goal": 0,
        "toggles": 0,
        "rooms": Counter(),
    }

    def start(slots: np.ndarray) -> None:
        rooms = rng.integers(1, 5, len(slots))
        seeds = rng.integers(0, LEVEL_SEED_DRAW_BOUND, len(slots))
        obs, infos = batched.start_slots(slots, rooms[:, None], seeds)
        for k, i in enumerate(slots.tolist()):
            first, info = twins[i].reset(options={"task": [int(rooms[k])], "level_seed": int(seeds[k])})
            label[i] = (int(rooms[k]), int(seeds[k]))
            where = f"slot {i}, first observation, rooms {label[i][0]}, level seed {label[i][1]}"
            assert info["rooms"] == rooms[k] == infos["rooms"][i] and infos["level_seed"][i] == seeds[k], where
            assert np.array_equal(obs["image"][k], first["image"]), where
            assert obs["direction"][k] == first["direction"], where
            dists[i] = distances_to_goal(twins[i]) if policy == "scripted" else None

    start(np.arange(num_envs))
    started = num_envs
    while covered["episodes"] < episodes:
        actions = rng.integers(0, 7, num_envs)
        if policy == "scripted":
            greedy = rng.random(num_envs) >= epsilon
            for i in np.flatnonzero(greedy).tolist():
                actions[i] = scripted_action(twins[i], dists[i])
        active = rng.random(num_envs) >= idle
        before = batched._observation()
        obs, reward, terminated, truncated, _ = batched.step_slots(actions, active)
        for i in range(num_envs):
            where = f"slot {i}, step {twins[i].step_count}, rooms {label[i][0]}, level seed {label[i][1]}"
            if not active[i]:
                assert (
                    np.array_equal(obs["image"][i], before["image"][i])
                    and obs["direction"][i] == before["direction"][i]
                ), where
                assert reward[i] == 0 and not terminated[i] and not truncated[i], where
                continue
            if actions[i] == _TOGGLE:
                ahead = twins[i].grid.get(*twins[i].front_pos)
                covered["toggles"] += ahead is not None and ahead.type == "door"
            image, twin_reward, twin_terminated, twin_truncated, _ = twins[i].step(int(actions[i]))
            where += f", action {int(actions[i])}"
            assert np.array_equal(obs["image"][i], image["image"]), where
            assert obs["direction"][i] == image["direction"], where
            assert reward[i] == twin_reward, f"{where}: reward {reward[i]} != {twin_reward}"
            assert terminated[i] == twin_terminated and truncated[i] == twin_truncated, where
            covered["steps"] += 1
        ended = np.flatnonzero(terminated | truncated)
        if ended.size:
            covered["episodes"] += ended.size
            covered["goals"] += int(terminated.sum())
            covered["truncated"] += int(truncated.sum())
            covered["both"] += int((terminated & truncated).sum())
            if terminated.any():
                covered["longest_goal"] = max(
                    covered["longest_goal"], max(twins[i].step_count for i in np.flatnonzero(terminated))
                )
            covered["rooms"].update(label[i][0] for i in ended.tolist())
            start(ended)
            started += ended.size
    batched.close()
    covered["rooms"] = dict(sorted(covered["rooms"].items()))
    return covered


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=2000, help="episodes per policy")
    parser.add_argument("--policies", default="random,scripted")
    parser.add_argument("--num-envs", type=int, default=16)
    parser.add_argument("--max-steps", type=int, default=80)
    parser.add_argument("--idle", type=float, default=0.1)
    parser.add_argument("--epsilon", type=float, default=0.25)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    for policy in args.policies.split(","):
        began = time.perf_counter()
        covered = lockstep(
            args.episodes,
            policy,
            num_envs=args.num_envs,
            max_steps=args.max_steps,
            idle=args.idle,
            epsilon=args.epsilon,
            seed=args.seed,
        )
        print(
            f"{policy}: identical over {covered['episodes']} episodes ({covered['steps']} steps; episodes per "
            f"rooms {covered['rooms']}; {covered['goals']} goals reached, the latest at step {covered['longest_goal']}; "
            f"{covered['truncated']} truncated, {covered['both']} both at once; {covered['toggles']} door toggles) in {time.perf_counter() - began:.0f} s"
        )


if __name__ == "__main__":
    main()
