"""One :class:`~curriculum_envs.procgen_suite.levels.GameSpec` per Procgen game of the suite.

* :data:`LEAPER` — road and water lanes, [0, 3]² (easy) / [0, 5]² (hard), by state editing.
* :data:`MAZE` — maze size, [0, 6] / [0, 11], by seed conditioning.
* :data:`GAME_SPECS` — name → spec, the table the registry and the benchmark read.

The fourteen other games, one module each (:data:`OTHER_GAME_SPECS`): :data:`BIGFISH`,
:data:`BOSSFIGHT`, :data:`CHASER`, :data:`DODGEBALL`, :data:`MINER`, :data:`STARPILOT`,
:data:`JUMPER`, :data:`CLIMBER`, :data:`CAVEFLYER`, :data:`FRUITBOT`, :data:`COINRUN`,
:data:`NINJA`, :data:`HEIST`, :data:`PLUNDER`; each module's docstring states its realization
per axis. :mod:`~curriculum_envs.procgen_suite.games.terminal_ids` registers the "-T" ids of the
games with intermediate rewards. Two rules change the game's dynamics and are per-step hooks
(``GameSpec.step_hook``, :mod:`~curriculum_envs.procgen_suite.hooks`): Plunder's juice penalty
(:class:`.plunder.PlunderJuicePenalty`) and FruitBot-T's health (:mod:`.fruitbot_terminal`).
"""

from __future__ import annotations

from curriculum_envs.procgen_suite.games.leaper import LEAPER
from curriculum_envs.procgen_suite.games.maze import MAZE

# the fourteen other games
from curriculum_envs.procgen_suite.games.bigfish import BIGFISH
from curriculum_envs.procgen_suite.games.bossfight import BOSSFIGHT
from curriculum_envs.procgen_suite.games.caveflyer import CAVEFLYER
from curriculum_envs.procgen_suite.games.chaser import CHASER
from curriculum_envs.procgen_suite.games.climber import CLIMBER
from curriculum_envs.procgen_suite.games.coinrun import COINRUN
from curriculum_envs.procgen_suite.games.dodgeball import DODGEBALL
from curriculum_envs.procgen_suite.games.fruitbot import FRUITBOT
from curriculum_envs.procgen_suite.games.heist import HEIST
from curriculum_envs.procgen_suite.games.jumper import JUMPER
from curriculum_envs.procgen_suite.games.miner import MINER
from curriculum_envs.procgen_suite.games.ninja import NINJA
from curriculum_envs.procgen_suite.games.plunder import PLUNDER
from curriculum_envs.procgen_suite.games.starpilot import STARPILOT

OTHER_GAME_SPECS = (
    BIGFISH, BOSSFIGHT, CHASER, DODGEBALL, MINER, STARPILOT, JUMPER, CLIMBER, CAVEFLYER, FRUITBOT, COINRUN, NINJA, HEIST,
    PLUNDER,
)  # fmt: skip
"""The fourteen games beside Leaper and Maze, in registration order."""

__all__ = [
    "LEAPER", "MAZE", "GAME_SPECS", "OTHER_GAME_SPECS", "BIGFISH", "BOSSFIGHT", "CHASER", "DODGEBALL", "MINER",
    "STARPILOT", "JUMPER", "CLIMBER", "CAVEFLYER", "FRUITBOT", "COINRUN", "NINJA", "HEIST", "PLUNDER",
]  # fmt: skip

GAME_SPECS = {spec.name: spec for spec in (LEAPER, MAZE, *OTHER_GAME_SPECS)}
"""Domain name (as in the env ids) → GameSpec."""
