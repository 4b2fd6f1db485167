"""What ``import curriculum_envs`` (which registers the env ids) loads, and what a missing extra says."""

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


def test_a_curate_teacher_loads_its_root_finder_when_made_not_at_its_first_update():
    """Importing scipy.optimize costs ≈ 0.35 s: paid when the teacher is built, never as a stall
    in the middle of training (it once showed up as one slow block in the Procgen benchmark)."""
    code = (
        "import sys\nfrom curriculum_envs import TaskSpace, Axis\nfrom curriculum_envs.teachers import make_teacher\n"
        "space = TaskSpace([Axis('x', 0, 3, kind='int')], solved_threshold=1.0)\n"
        "print('scipy.optimize' in sys.modules)\n"
        "make_teacher('curate', space, seed=0)\n"
        "print('scipy.optimize' in sys.modules)\n"
    )
    done = _run(code)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["False", "True"], done.stdout


def _run(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)


def test_procgen_ids_without_procgen_say_what_to_install():
    """Without the procgen extra the Procgen ids still exist; making one names the extra to
    install instead of gymnasium's "doesn't exist"."""
    code = (
        "import sys\nsys.modules['procgen'] = None  # as if the extra were not installed\n"
        "import gymnasium as gym\nimport curriculum_envs\n"
        "for make in (lambda: gym.make('ParametricLeaper-v0'), lambda: gym.make_vec('CurriculumMaze-v0', num_envs=2)):\n"
        "    try:\n        make()\n    except ImportError as exc:\n        print(exc)\n"
    )
    done = _run(code)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.strip().splitlines()
    assert len(lines) == 2 and all("curriculum-envs[procgen]" in line for line in lines), done.stdout


def test_the_learner_without_the_torchrl_extra_says_what_to_install():
    code = (
        "import sys\nfor name in ('torch', 'tensordict', 'torchrl'):\n    sys.modules[name] = None\n"
        "try:\n    import agents_torchrl.trainer\nexcept ImportError as exc:\n    print(exc)\n"
    )
    done = _run(code)
    assert done.returncode == 0, done.stderr
    assert "curriculum-envs[torchrl]" in done.stdout and "torch, tensordict, torchrl" in done.stdout, done.stdout
