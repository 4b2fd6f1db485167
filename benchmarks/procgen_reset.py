"""The time to start a Procgen θ-level (reset) against a fresh env per seed.

This is the level-start half of :mod:`procgen_levels` (the same code, nothing else), as a
script of its own for that one question::

    python benchmarks/procgen_reset.py                  # every game, easy, 300 starts each
    python benchmarks/procgen_reset.py --games Maze --mode hard --starts 1000
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from procgen_levels import main  # noqa: E402

if __name__ == "__main__":
    raise SystemExit(main(only_start=True))
