"""``import curriculum_envs`` (what registers the env ids) stays light."""

from __future__ import annotations

import subprocess
import sys


def test_importing_the_package_loads_no_heavy_dependency():
    """scipy, scikit-learn, torch, Procgen and MiniGrid load when a teacher or env that needs
    them is used, not at import (scipy.stats and scipy.optimize alone once cost ≈ 0.9 s here)."""
    code = (
        "import sys\nimport curriculum_envs\n"
        "print(sorted(m for m in ('scipy', 'sklearn', 'torch', 'procgen', 'minigrid') if m in sys.modules))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]", done.stdout
