"""Heist: θ = (difficulty ∈ [0, 2] easy / [0, 4] hard, locks ∈ [0, 3]), Table 6; R_S = 8.

Vanilla Heist (a 9×9 world in easy, 13×13 in hard) draws a difficulty d, builds a perfect maze
of side 2d + 5 (randomized Kruskal) at a random offset, and puts min(3, d + U{0,1}) locked doors
on forks of the maze (fewer if it has fewer forks); from the agent outwards, the n-th door met
gets colour n and its key lies in the region reachable before it, the gem behind the last door.
So only a band of Θ occurs (locks ∈ {d, d + 1}, capped at 3).

Realization (strategy (c) for every cell): the level of the same seed is rebuilt with vanilla's
rules for the requested maze size and number of locks, from a generator seeded by the level
seed: the maze, the doors (a uniform subset of the forks), the agent's cell (not next to a
door), the keys, the gem, the offset, the key ring; background and asset themes stay vanilla.
Where a maze has fewer forks than locks requested it is redrawn (vanilla would place fewer
locks instead), so a level of (d, k) is a vanilla-rules maze of side 2d + 5 conditioned on
having at least k forks; on the vanilla cells this differs from vanilla only in how often
fork-poor mazes appear. Not byte-identical to vanilla (the content comes from our stream).

Reading θ back (exact, from the content): difficulty = (side of the bounding box of the maze's
free cells − 5) / 2 (a perfect maze frees every lattice node, corners included), locks = the
LOCKED_DOOR entities (their colours must be 0..k − 1, one key each, and ``num_keys`` at least k:
vanilla leaves ``num_keys`` and its key ring at the drawn value when the maze had fewer forks).
Reward: 10 for the gem (sparse game: no terminal variant).
"""

from __future__ import annotations

import numpy as np

from curriculum_envs.procgen_suite.codec import SPACE, WALL_OBJ, Entity, ProcgenState
from curriculum_envs.procgen_suite.games._common import int_space
from curriculum_envs.procgen_suite.levels import GameSpec

__all__ = ["HEIST", "HEIST_TASK_SPACES", "measure_heist", "intervene_heist", "build_heist_maze"]

LOCKED_DOOR, KEY, EXIT, KEY_ON_RING = 1, 2, 9, 11
_EXIT_OBJ, _AGENT_OBJ, _DOOR_OBJ, _KEY_OBJ = 52, 53, 200, 300
_MIN_MAZE = 5
_KEY_RY, _EXIT_RY = 0.2321428656578064, 0.2571428418159485  # match_aspect_ratio with rx = 0.375
_RING_R, _RING_RY = 0.03, 0.018571428954601288
_HALF_PI = 1.5707963705062866
_MAX_TRIES = 1000
_MAX_D = {"easy": 2, "hard": 4}


def _axes(mode: str) -> list[tuple[str, int, int, str]]:
    return [
        ("difficulty", 0, _MAX_D[mode], "maze side = 2·θ_1 + 5"),
        ("locks", 0, 3, "number of locked doors (and keys)"),
    ]


HEIST_TASK_SPACES = {mode: int_space("Heist", mode, _axes(mode)) for mode in ("easy", "hard")}
"""Θ of Heist per mode (Table 6); θ_t = (2, 3) easy, (4, 3) hard."""


class _Maze:
    """MazeGen's grid (side + 2 with a wall border), indexed idx = x + y · array_dim."""

    def __init__(self, side: int) -> None:
        self.side, self.dim = side, side + 2
        self.cells = np.full(self.dim * self.dim, WALL_OBJ, dtype=np.int64)

    def get(self, idx: int) -> int:
        x, y = idx % self.dim, idx // self.dim
        if x <= 0 or x >= self.dim - 1 or y <= 0 or y >= self.dim - 1:
            return -1
        return int(self.cells[idx])

    def neighbors(self, idx: int, kind: int) -> list[int]:
        x, y = idx % self.dim, idx // self.dim
        out = []
        for dx, dy in ((-1, 0), (0, -1), (0, 1), (1, 0)):  # MazeGen's order: dx outer, dy inner
            n = (x + dx) + (y + dy) * self.dim
            if 0 <= x + dx < self.dim and 0 <= y + dy < self.dim and self.get(n) == kind:
                out.append(n)
        return out

    def expand(self, s0: set[int], s1: set[int], kind: int) -> int:
        """MazeGen::expand_to_type: BFS from s0 over SPACE into s1 until a cell next to ``kind``."""
        curr = set(s0)
        while curr:
            nxt: set[int] = set()
            for elem in sorted(curr):
                targets = self.neighbors(elem, kind)
                for j in self.neighbors(elem, SPACE):
                    if j not in s0 and j not in s1:
                        nxt.add(j)
                        s1.add(j)
                if targets:
                    return targets[0]
            curr = nxt
        return -1


def _kruskal(rng: np.random.Generator, side: int) -> _Maze:
    """MazeGen::generate_maze: remove walls in random order when they join two components."""
    maze = _Maze(side)
    parent = list(range(side * side))

    def find(a: int) -> int:
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    walls = [(i - 1, j, i + 1, j) for i in range(1, side - 1, 2) for j in range(0, side, 2)]
    walls += [(i, j - 1, i, j + 1) for i in range(0, side, 2) for j in range(1, side - 1, 2)]
    maze.cells[(0 + 1) + (0 + 1) * maze.dim] = 0
    for k in rng.permutation(len(walls)).tolist():
        x1, y1, x2, y2 = walls[k]
        a, b = find(x1 + y1 * side), find(x2 + y2 * side)
        if a != b:
            parent[a] = b
            for x, y in ((x1, y1), ((x1 + x2) // 2, (y1 + y2) // 2), (x2, y2)):
                maze.cells[(x + 1) + (y + 1) * maze.dim] = SPACE
    return maze


def build_heist_maze(rng: np.random.Generator, side: int, locks: int) -> _Maze:
    """MazeGen::generate_maze_with_doors with exactly ``locks`` doors (mazes with fewer forks redrawn)."""
    for _ in range(_MAX_TRIES):
        maze = _kruskal(rng, side)
        forks = [i for i in range(maze.dim * maze.dim) if maze.get(i) == SPACE and len(maze.neighbors(i, SPACE)) > 2]
        if len(forks) < locks:
            continue
        for i in rng.permutation(len(forks))[:locks].tolist():
            maze.cells[forks[i]] = _DOOR_OBJ
        space = [i for i in range(maze.dim * maze.dim) if maze.get(i) == SPACE]
        while True:
            agent = space[int(rng.integers(len(space)))]
            if not maze.neighbors(agent, _DOOR_OBJ):
                break
        maze.cells[agent] = _AGENT_OBJ
        s0, ok = {agent}, True
        for door in range(locks + 1):
            s1: set[int] = set()
            found = -1
            if door < locks:
                found = maze.expand(s0, s1, _DOOR_OBJ)
                if found < 0:
                    ok = False
                    break
                maze.cells[found] = _DOOR_OBJ + door + 1
                s0 |= s1
            maze.expand(s0, s1, -999)
            region = sorted(s1)
            if not region:
                ok = False
                break
            cell = region[int(rng.integers(len(region)))]
            maze.cells[cell] = _EXIT_OBJ if door == locks else _KEY_OBJ + door + 1
            s0 |= s1
            if found >= 0:
                s0.add(found)
        if ok:
            return maze
    raise ValueError(f"Heist: no maze of side {side} with {locks} locks in {_MAX_TRIES} draws")


def _entity(x: float, y: float, rx: float, ry: float, kind: int, image: int, theme: int) -> Entity:
    # Procgen's Entity(x, y, vx, vy, rx, ry, type) constructor defaults, as in vanilla Heist states.
    return Entity(
        x, y, 0.0, 0.0, rx, ry, kind, image, theme, 0, 0, 0, 0.0, 0.0, 0.0, 0, -1, -1, 0, -1, 0,
        1.0, 0, 0, 1, 1.0, 1.0, -100.0, 1.0, 1.0, 0.0,
    )  # fmt: skip


def intervene_heist(state: ProcgenState, theta: np.ndarray, level_seed: int, mode: str) -> None:
    """do(difficulty = θ_1, locks = θ_2): rebuild a vanilla Heist level with vanilla's rules."""
    difficulty, locks = int(theta[0]), int(theta[1])
    side = 2 * difficulty + _MIN_MAZE
    world = state.tail.world_dim
    rng = np.random.default_rng([level_seed & 0xFFFFFFFF, level_seed >> 32, 0x48454953, difficulty, locks])
    maze = build_heist_maze(rng, side, locks)
    off_x, off_y = int(rng.integers(world - side + 1)), int(rng.integers(world - side + 1))
    grid = state.grid.as_array()
    grid[:] = WALL_OBJ
    agent = state.agent()
    placed: list[Entity] = []
    for i in range(side):  # Heist's scan order: x outer, y inner
        for j in range(side):
            obj = int(maze.cells[(i + 1) + (j + 1) * maze.dim])
            x, y = off_x + i, off_y + j
            if obj != WALL_OBJ:
                grid[y, x] = SPACE
            if obj >= _KEY_OBJ:  # spawn_entity in the cell; the first draw never collides
                kx, ky = x + 0.25 * rng.random() + 0.375, y + 0.25 * rng.random() + 0.375
                placed.append(_entity(kx, ky, 0.375, _KEY_RY, KEY, KEY, obj - _KEY_OBJ - 1))
            elif obj >= _DOOR_OBJ:
                placed.append(_entity(x + 0.5, y + 0.5, 0.5, 0.5, LOCKED_DOOR, LOCKED_DOOR, obj - _DOOR_OBJ - 1))
            elif obj == _EXIT_OBJ:
                ex, ey = x + 0.25 * rng.random() + 0.375, y + 0.25 * rng.random() + 0.375
                placed.append(_entity(ex, ey, 0.375, _EXIT_RY, EXIT, EXIT, 0))
            elif obj == _AGENT_OBJ:
                agent.x, agent.y = x + 0.5, y + 0.5
    ring = []
    for i in range(locks):
        key = _entity(1 - _RING_R * (2 * i + 1.25), _RING_R * 0.75, _RING_R, _RING_RY, KEY_ON_RING, KEY, i)
        key.rotation, key.render_z, key.use_abs_coords = _HALF_PI, 1, 1
        ring.append(key)
    state.entities = [agent, *placed, *ring]
    state.tail.num_keys = locks
    state.tail.has_keys = [False] * locks


def measure_heist(state: ProcgenState) -> np.ndarray:
    """(difficulty, locks) from the content: the maze's extent and its locked doors."""
    free = np.argwhere(state.grid.as_array() != WALL_OBJ)
    extent = int(max(free.max(axis=0) - free.min(axis=0)) + 1)
    doors = sorted(e.image_theme for e in state.entities if e.type == LOCKED_DOOR)
    keys = sorted(e.image_theme for e in state.entities if e.type == KEY)
    locks = len(doors)
    # vanilla keeps num_keys (and the key ring) at its draw when the maze had fewer forks: ≥, not ==
    consistent = doors == keys == list(range(locks)) and state.tail.num_keys == len(state.tail.has_keys) >= locks
    difficulty = (extent - _MIN_MAZE) / 2
    return np.array([difficulty, locks if consistent else np.nan], dtype=np.float64)


HEIST = GameSpec(
    name="Heist",
    game="heist",
    task_spaces=HEIST_TASK_SPACES,
    max_episode_steps=1000,
    measure=measure_heist,
    intervene=intervene_heist,
    description="collect the keys in order to open the doors and steal the gem; θ = (difficulty, locks)",
)
