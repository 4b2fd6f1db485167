"""StarPilot: θ = (finish-line time ∈ [1, 500], 30 − min gap between enemies ∈ [1, 20],
max flyer group size ∈ [1, 5], 100 − min flyer fire time ∈ [1, 90]), easy and hard, Table 8; R_S = 8.

Vanilla StarPilot lays out the whole level at reset as a list of *spawners* (entities released
when ``cur_time`` reaches their ``spawn_time``): groups start at t₀ = 1 + g₀ and t_{k+1} = t_k +
g_{k+1} with gaps g ~ U{10..29} while t ≤ 500; a flyer group has U{1..5} members at t + 5j, each
with a fire time U{10..99} (it shoots once, that many steps after spawning); the finish line
appears at ``cur_time == 500`` (a constant). Realization (strategy (b), editing the spawner list
of the vanilla level of the same seed), in this order:

* θ_2 (gap ≥ 30 − θ_2): every gap below the bound is redrawn uniformly in [30 − θ_2, 29] (a
  gap already inside is kept), group times are recomputed and groups pushed past 500 dropped.
  Keep-or-redraw gives exactly U{30 − θ_2 .. 29}, the range the paper's generator draws from.
* θ_3 (flyer groups of at most θ_3): a flyer group larger than θ_3 gets a size redrawn in
  U{1..θ_3} and keeps its first members; again exactly U{1..θ_3}.
* θ_4 (flyer fire time ≥ 100 − θ_4): flyer fire times below the bound are redrawn in
  U{100 − θ_4 .. 99}; exactly uniform on the narrower range. Turrets and meteors are untouched.
* θ_1 (finish line after θ_1 steps): the clock starts at ``cur_time = 500 − θ_1`` (and the
  episode's ``timeout`` moves by the same amount, so episodes still last 1000 steps); every
  spawner time moves by 500 − θ_1, and only groups starting at t ≤ θ_1 are kept — the level
  vanilla would lay out for a finish line at θ_1. The first enemies come at t ≥ 11, so θ_1 ≤ 10
  gives an empty sky (the paper notes those levels are solved without acting).

Redraws use one fixed uniform per (level seed, group or spawner, axis), so they do not depend
on the other axes' values; levels of one seed share their layout wherever the bounds allow.
At θ_t = (500, 20, 5, 90) nothing is redrawn: the vanilla level byte for byte.

Reading θ back: θ_1 = 500 − cur_time of the first state (exact). θ_2..θ_4 parameterize
distributions, so one level cannot reveal them: they are kept in the level's θ record
(:mod:`._common`) and ``measure`` returns them only if the spawner list satisfies every bound
(all gaps ≥ 30 − θ_2, flyer groups ≤ θ_3, flyer fire times ≥ 100 − θ_4, last group ≤ θ_1), NaN
otherwise. Rewards: +1 per enemy destroyed, +10 for reaching the finish line.
"""

from __future__ import annotations

import numpy as np

from curriculum_envs.procgen_suite.codec import Entity, ProcgenState
from curriculum_envs.procgen_suite.games._common import int_space, record_task, recorded_task
from curriculum_envs.procgen_suite.levels import GameSpec

__all__ = [
    "STARPILOT",
    "STARPILOT_TASK_SPACES",
    "measure_starpilot",
    "intervene_starpilot",
    "spawner_groups",
    "WIN_TIME",
]

FLYER, FAST_FLYER = 4, 8
WIN_TIME = 500  # starpilot.cpp SHOOTER_WIN_TIME
_GAP_TOP, _FIRE_TOP, _GROUP_STEP = 29, 99, 5
_BOUNDS = [(1, 20), (1, 5), (1, 90)]  # the recorded axes θ_2..θ_4

_AXES = [
    ("finish_time", 1, WIN_TIME, "steps until the finish line spawns"),
    ("enemy_rate", 1, 20, "30 − minimum time between enemy groups"),
    ("max_group", 1, 5, "maximum size of a flyer group"),
    ("fire_rate", 1, 90, "100 − minimum time before a flyer shoots"),
]
STARPILOT_TASK_SPACES = {mode: int_space("StarPilot", mode, _AXES) for mode in ("easy", "hard")}
"""Θ of StarPilot per mode (Table 8, the same in both); θ_t = (500, 20, 5, 90) (vanilla)."""


def _is_flyer(entity: Entity) -> bool:
    return entity.type in (FLYER, FAST_FLYER)


def spawner_groups(spawners: list[Entity]) -> list[list[Entity]]:
    """The spawners grouped as vanilla made them, groups by start time, members by time.

    A flyer group's members share type, y and theme and come 5 steps apart; every other spawner
    is a group of one. Raises ValueError if a flyer key does not form such a chain.
    """
    chains: dict[tuple, list[Entity]] = {}
    groups: list[list[Entity]] = []
    for entity in sorted(spawners, key=lambda e: e.spawn_time):
        if not _is_flyer(entity):
            groups.append([entity])
            continue
        key = (entity.type, entity.y, entity.image_theme)
        chain = chains.get(key)
        if chain is not None and entity.spawn_time == chain[-1].spawn_time + _GROUP_STEP and len(chain) < 5:
            chain.append(entity)
        else:
            chains[key] = chain = [entity]
            groups.append(chain)
    groups.sort(key=lambda g: g[0].spawn_time)
    return groups


def _uniforms(level_seed: int, axis: int, n: int) -> np.ndarray:
    return np.random.default_rng([level_seed & 0xFFFFFFFF, level_seed >> 32, 0x53545250, axis]).random(n)


def _redraw(value: int, low: int, high: int, u: float) -> int:
    """Keep ``value`` if it is within [low, high], else a uniform integer of [low, high] from u."""
    return value if value >= low else low + min(int(u * (high - low + 1)), high - low)


def intervene_starpilot(state: ProcgenState, theta: np.ndarray, level_seed: int, mode: str) -> None:
    """do(θ) on the spawner list of a vanilla StarPilot level, in place (see the module doc)."""
    finish, rate, max_group, fire_rate = (int(v) for v in theta)
    min_gap, min_fire = 30 - rate, 100 - fire_rate
    order = {id(e): i for i, e in enumerate(state.tail.spawners)}  # vanilla's order breaks ties
    groups = spawner_groups(state.tail.spawners)
    gap_u, size_u = _uniforms(level_seed, 2, len(groups)), _uniforms(level_seed, 3, len(groups))
    fire_u = _uniforms(level_seed, 4, sum(len(g) for g in groups))
    kept: list[Entity] = []
    start, member = 1, 0
    for k, group in enumerate(groups):
        previous = groups[k - 1][0].spawn_time if k else 1
        start += _redraw(group[0].spawn_time - previous, min_gap, _GAP_TOP, gap_u[k])
        if start > finish:
            break
        size = len(group)
        if _is_flyer(group[0]) and size > max_group:
            size = 1 + min(int(size_u[k] * max_group), max_group - 1)
        for j, entity in enumerate(group[:size]):
            entity.spawn_time = start + _GROUP_STEP * j
            if _is_flyer(entity):
                entity.fire_time = _redraw(entity.fire_time, min_fire, _FIRE_TOP, fire_u[member + j])
            kept.append(entity)
        member += len(group)
    offset = WIN_TIME - finish
    for entity in kept:
        entity.spawn_time += offset
    kept.sort(key=lambda e: (-e.spawn_time, order[id(e)]))  # descending: Procgen pops from the back
    state.tail.spawners = kept
    state.header.cur_time += offset
    state.header.timeout += offset
    record_task(state, (rate, max_group, fire_rate), _BOUNDS)


def measure_starpilot(state: ProcgenState) -> np.ndarray:
    """θ_1 from the clock; θ_2..θ_4 from the record, checked against the spawner list."""
    finish = WIN_TIME - state.header.cur_time
    recorded = recorded_task(state, _BOUNDS)
    if recorded is None:
        # a vanilla level: its parameters are the vanilla ranges
        recorded = [20, 5, 90]
    rate, max_group, fire_rate = recorded
    offset = state.header.cur_time
    groups = spawner_groups([_shifted(e, -offset) for e in state.tail.spawners])
    starts = [1] + [g[0].spawn_time for g in groups]
    ok = all(b - a >= 30 - rate for a, b in zip(starts, starts[1:]))
    ok &= all(g[0].spawn_time <= finish for g in groups)
    ok &= all(len(g) <= max_group for g in groups if _is_flyer(g[0]))
    ok &= all(e.fire_time >= 100 - fire_rate for g in groups for e in g if _is_flyer(e))
    values = [finish, rate, max_group, fire_rate] if ok else [finish, np.nan, np.nan, np.nan]
    return np.array(values, dtype=np.float64)


def _shifted(entity: Entity, dt: int) -> Entity:
    copy = entity.copy()
    copy.spawn_time += dt
    return copy


STARPILOT = GameSpec(
    name="StarPilot",
    game="starpilot",
    task_spaces=STARPILOT_TASK_SPACES,
    max_episode_steps=1000,
    measure=measure_starpilot,
    intervene=intervene_starpilot,
    description="shoot or dodge the enemy waves until the finish line; θ = (finish time, enemy rate, group size, fire rate)",
)
