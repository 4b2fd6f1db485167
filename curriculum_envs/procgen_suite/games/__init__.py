"""One :class:`~curriculum_envs.procgen_suite.levels.GameSpec` per Procgen game of the suite.

* :data:`LEAPER` — road and water lanes, [0, 3]² (easy) / [0, 5]² (hard), by state editing.
* :data:`MAZE` — maze size, [0, 6] / [0, 11], by seed conditioning.
* :data:`GAME_SPECS` — name → spec, the table the registry and the benchmark read.

The other 14 games of Tables 5-8 follow in part 2 of the suite.
"""

from __future__ import annotations

from curriculum_envs.procgen_suite.games.leaper import LEAPER
from curriculum_envs.procgen_suite.games.maze import MAZE

__all__ = ["LEAPER", "MAZE", "GAME_SPECS"]

GAME_SPECS = {spec.name: spec for spec in (LEAPER, MAZE)}
"""Domain name (as in the env ids) → GameSpec."""
