"""CaveFlyer: θ_1 = object classes per chunk ∈ [0, 3] (easy and hard), Table 5; R_S = 8.

Vanilla CaveFlyer divides the free cells of its cave into chunks of 80 (chunk_size =
free // 80) and places chunk_size objects of each of three classes: asteroids (obstacles),
targets (shootable, +3 each) and enemy ships. θ_1 counts the classes in that order: 0 = an
empty cave, 1 = asteroids, 2 = asteroids and targets, 3 = all three (vanilla).
Realization (strategy (b), exact): delete the entities of the classes above θ_1 from the
vanilla level of the same seed; everything else (cave, goal, agent, the kept objects) stays
vanilla, so the levels of one seed are nested and θ_1 = 3 is the vanilla level.

Reading θ back: from the content — the number of object classes present, which must form a
prefix (asteroids, targets, enemies) with equal counts (NaN otherwise). One case is not
identifiable: caves with fewer than 80 free cells have chunk_size 0 and no objects at any θ
(about half of the easy levels and 15-20 % of the hard ones: 45 % / 22 % on 100 seeds,
48 % / 14 % on the 64 seeds of docs/procgen-fidelity.md); the paper's generator
gives the same empty level for every θ there. For those levels θ_1 is read from the level's θ
record (:mod:`._common`). Rewards: +3 per target destroyed, +10 for reaching the goal.
"""

from __future__ import annotations

import numpy as np

from curriculum_envs.procgen_suite.codec import ProcgenState
from curriculum_envs.procgen_suite.games._common import int_space, record_task, recorded_task
from curriculum_envs.procgen_suite.levels import GameSpec

__all__ = ["CAVEFLYER", "CAVEFLYER_TASK_SPACES", "measure_caveflyer", "intervene_caveflyer", "OBJECT_CLASSES"]

OBSTACLE, TARGET, ENEMY = 2, 3, 5
OBJECT_CLASSES = (OBSTACLE, TARGET, ENEMY)
"""Entity types of the object classes, in θ order (caveflyer.cpp places them in this order)."""
_BOUNDS = [(0, 3)]
_AXES = [("object_classes", 0, 3, "object classes per chunk: asteroids, + targets, + enemy ships")]
CAVEFLYER_TASK_SPACES = {mode: int_space("CaveFlyer", mode, _AXES) for mode in ("easy", "hard")}
"""Θ of CaveFlyer per mode (Table 5): [0, 3] in both; θ_t = 3 (vanilla)."""


def intervene_caveflyer(state: ProcgenState, theta: np.ndarray, level_seed: int, mode: str) -> None:
    """do(object classes = θ_1): delete the objects of the classes above θ_1."""
    dropped = set(OBJECT_CLASSES[int(theta[0]) :])
    state.entities = [e for e in state.entities if e.type not in dropped]
    record_task(state, (int(theta[0]),), _BOUNDS)


def measure_caveflyer(state: ProcgenState) -> np.ndarray:
    """θ_1 from the object classes present (a prefix with equal counts); the θ record for empty caves."""
    counts = [sum(1 for e in state.entities if e.type == kind) for kind in OBJECT_CLASSES]
    present = sum(1 for c in counts if c)
    if present == 0:
        recorded = recorded_task(state, _BOUNDS)
        return np.array([3 if recorded is None else recorded[0]], dtype=np.float64)
    prefix = all(counts[:present]) and not any(counts[present:]) and len(set(counts[:present])) == 1
    return np.array([present if prefix else np.nan], dtype=np.float64)


CAVEFLYER = GameSpec(
    name="CaveFlyer",
    game="caveflyer",
    task_spaces=CAVEFLYER_TASK_SPACES,
    max_episode_steps=1000,
    measure=measure_caveflyer,
    intervene=intervene_caveflyer,
    description="fly the cave to the goal, shooting targets and avoiding asteroids and ships; θ = object classes",
)
