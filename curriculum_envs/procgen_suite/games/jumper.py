"""Jumper: θ_1 = spike probability in % ∈ [0, 20] (easy and hard), Table 5; R_S = 8.

Vanilla Jumper puts a spike on every flat ground cell (with flat ground on both sides) with
probability 20 % (a constant). Realization (strategy (b), exact thinning): each spike of the
vanilla level of the same seed is kept iff its fixed uniform u < θ_1 / 20, where u is drawn
from (Procgen seed, spike cell) alone. A kept spike therefore had probability 0.2 · θ_1/20 =
θ_1 % to be there, independently per cell: exactly the spike process of a generator run with
probability θ_1 %, while the cave, the goal and the agent stay vanilla. Levels of one seed
are nested (the spikes of θ_1 = 5 are among those of θ_1 = 6); θ_1 = 20 is the vanilla level
and θ_1 = 0 has no spike.

Reading θ back: a probability cannot be read from one level, so θ_1 is kept in the level's θ
record (:mod:`._common`); ``measure`` returns it only if every spike left satisfies
u < θ_1 / 20 (recomputed from the state's seed and the spike's cell), NaN otherwise. The
fidelity script checks the realized rate statistically (kept / vanilla spikes ≈ θ_1 / 20).
Reward: 10 for reaching the carrot (sparse game: no terminal variant).
"""

from __future__ import annotations

import numpy as np

from curriculum_envs.procgen_suite.codec import ProcgenState
from curriculum_envs.procgen_suite.games._common import int_space, record_task, recorded_task
from curriculum_envs.procgen_suite.levels import GameSpec

__all__ = ["JUMPER", "JUMPER_TASK_SPACES", "measure_jumper", "intervene_jumper", "spike_uniforms", "SPIKE"]

SPIKE = 2
VANILLA_PERCENT = 20
_BOUNDS = [(0, VANILLA_PERCENT)]
_AXES = [("spike_percent", 0, VANILLA_PERCENT, "probability (%) of a spike on each flat ground cell")]
JUMPER_TASK_SPACES = {mode: int_space("Jumper", mode, _AXES) for mode in ("easy", "hard")}
"""Θ of Jumper per mode (Table 5): [0, 20] in both; θ_t = 20 (vanilla)."""


def spike_uniforms(state: ProcgenState, spikes) -> np.ndarray:
    """The fixed uniform of each spike: from the level's Procgen seed and the spike's cell."""
    seed, width = state.header.current_level_seed, state.grid.w
    cells = [int(e.x) + int(e.y) * width for e in spikes]
    return np.array([np.random.default_rng([seed, 0x4A4D5052, cell]).random() for cell in cells])


def intervene_jumper(state: ProcgenState, theta: np.ndarray, level_seed: int, mode: str) -> None:
    """do(spike probability = θ_1 %): keep each vanilla spike iff u < θ_1 / 20."""
    percent = int(theta[0])
    spikes = [e for e in state.entities if e.type == SPIKE]
    keep = dict(zip(map(id, spikes), spike_uniforms(state, spikes) < percent / VANILLA_PERCENT))
    state.entities = [e for e in state.entities if e.type != SPIKE or keep[id(e)]]
    record_task(state, (percent,), _BOUNDS)


def measure_jumper(state: ProcgenState) -> np.ndarray:
    """θ_1 from the level's record, checked against the spikes it holds (NaN if inconsistent)."""
    recorded = recorded_task(state, _BOUNDS)
    percent = VANILLA_PERCENT if recorded is None else recorded[0]
    spikes = [e for e in state.entities if e.type == SPIKE]
    ok = bool(np.all(spike_uniforms(state, spikes) < percent / VANILLA_PERCENT)) if recorded is not None else True
    return np.array([percent if ok else np.nan], dtype=np.float64)


JUMPER = GameSpec(
    name="Jumper",
    game="jumper",
    task_spaces=JUMPER_TASK_SPACES,
    max_episode_steps=1000,
    measure=measure_jumper,
    intervene=intervene_jumper,
    description="jump through the cave to the carrot, avoiding spikes; θ = spike probability (%)",
)
