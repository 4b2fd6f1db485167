"""BossFight: θ = (boss health per round ∈ [1, 9], rounds ∈ [1, 5], invulnerability ∈ [2, 3]
easy / [2, 5] hard), Table 7; R_S = 8.

Realization (strategy (a), seed conditioning, exact and full coverage): vanilla draws
``round_health = 1 + U{0..8}``, ``num_rounds = 1 + U{0..4}`` and
``invulnerable_duration = 2 + U{0..1}`` (easy) / ``2 + U{0..3}`` (hard) independently and stores
them, so every cell of Θ occurs (90 cells easy, 180 hard). The level seed s names a
deterministic stream of Procgen seeds (independent of θ); the level of (θ, s) is the first
whose stored values equal θ: an untouched vanilla level. θ is read back from those fields.

A cheap predictor keeps the jumps to about one per level: the three values are outputs 5, 6
and 7 of Procgen's ``std::mt19937`` seeded with the level seed (after the background's two
draws, the random agent start's two and the boss theme's one); the candidate stream is filtered
in batches of 512 seeds by those outputs (:func:`~._common.mt_first_outputs`). It is only a
filter: θ is always measured from the jumped state.
Rewards: +1 per hit on the boss, +10 when its last round ends; a level pays at most θ_1·θ_2 + 10.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from curriculum_envs.procgen_suite.codec import ProcgenState
from curriculum_envs.procgen_suite.games._common import filtered_candidates, int_space, mt_first_outputs
from curriculum_envs.procgen_suite.levels import GameSpec

__all__ = ["BOSSFIGHT", "BOSSFIGHT_TASK_SPACES", "measure_bossfight"]

_FIRST_DRAW = 5  # index of the mt19937 output that draws round_health
_EXTRA_INVULNERABLE = {"easy": 1, "hard": 3}


def _axes(mode: str) -> list[tuple[str, int, int, str]]:
    return [
        ("boss_health", 1, 9, "health points of the boss per round"),
        ("rounds", 1, 5, "number of rounds of the fight"),
        (
            "invulnerability",
            2,
            2 + _EXTRA_INVULNERABLE[mode],
            "steps the boss stays shielded at the start of each round",
        ),
    ]


BOSSFIGHT_TASK_SPACES = {
    mode: int_space("BossFight", mode, _axes(mode), max_episode_steps=4000) for mode in ("easy", "hard")
}
"""Θ of BossFight per mode (Table 7); θ_t = (9, 5, 3) easy, (9, 5, 5) hard."""


def measure_bossfight(state: ProcgenState) -> np.ndarray:
    """θ read back from the stored (round_health, num_rounds, invulnerable_duration)."""
    tail = state.tail
    return np.array([tail.round_health, tail.num_rounds, tail.invulnerable_duration], dtype=np.float64)


def predict_bossfight(procgen_seeds: np.ndarray, mode: str) -> np.ndarray:
    """θ the vanilla levels of ``procgen_seeds`` will have (rows), from the generator's outputs."""
    d = mt_first_outputs(procgen_seeds, _FIRST_DRAW + 3)[:, _FIRST_DRAW:]
    return np.stack([d[:, 0] % 9 + 1, d[:, 1] % 5 + 1, d[:, 2] % (_EXTRA_INVULNERABLE[mode] + 1) + 2], axis=1)


def _candidates(theta: np.ndarray, level_seed: int, mode: str) -> Iterator[int]:
    want = np.asarray(theta, dtype=np.int64)
    return filtered_candidates(
        level_seed, "bossfight", lambda seeds: (predict_bossfight(seeds, mode) == want).all(axis=1), batch=512
    )


BOSSFIGHT = GameSpec(
    name="BossFight",
    game="bossfight",
    task_spaces=BOSSFIGHT_TASK_SPACES,
    max_episode_steps=4000,
    measure=measure_bossfight,
    seed_candidates=_candidates,
    description="shoot the boss through its rounds while dodging; θ = (health per round, rounds, invulnerability)",
)
