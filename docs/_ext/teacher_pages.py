"""The teachers page: every teacher's names, settings, reference, and the simulated-student comparison.

Settings are read from each teacher's constructor (name and default) and from the task spaces'
``teacher_defaults``; the comparison runs every teacher on the simulated student of
:mod:`curriculum_envs.student` exactly as ``benchmarks/teachers_on_student.py`` does, on
MultiRoom's task space. That run takes a minute or two, so its result is cached under
``build/docs-cache`` by a hash of the sources it depends on; ``results="skip"`` (the test
suite's fast build) leaves it out.
"""

from __future__ import annotations

import ast
import hashlib
import importlib.util
import inspect
import json
import re
from pathlib import Path

from sphinx.util import logging

logger = logging.getLogger(__name__)

ROOT = Path(__file__).resolve().parents[2]
BENCHMARK = ROOT / "benchmarks" / "teachers_on_student.py"
SEEDS = 5
MAX_UPDATES = 800

REFERENCES = {
    "curate": "The CURATE paper: *CURATE: Automatic Curriculum Learning for Reinforcement Learning Agents through "
    "Competence-Based Curriculum Policy Search*, Algorithms 1 and 2 (curriculum policy search with REPS).",
    "incremental": "The CURATE paper's incremental-curriculum baseline (Algorithm 3): a staircase from θ_e to θ_t.",
    "domain_randomization": "Tobin et al., *Domain Randomization for Transferring Deep Neural Networks from "
    "Simulation to the Real World*, IROS 2017: tasks uniform over Θ.",
    "target": "No curriculum: every episode plays θ_t (the paper's NC baseline).",
    "robust_plr": "Jiang et al., *Replay-Guided Adversarial Environment Design*, NeurIPS 2021 (PLR⊥), as in the DCD "
    "code base the paper ran.",
    "accel": "Parker-Holder et al., *Evolving Curricula with Regret-Based Environment Design*, ICML 2022, as in the "
    "DCD code base the paper ran.",
    "alp_gmm": "Portelas et al., *Teacher Algorithms for Curriculum Learning of Deep RL in Continuously "
    "Parameterized Environments*, CoRL 2019.",
}
"""Where each teacher comes from, by canonical name."""

TITLES = {
    "curate": "CURATE",
    "incremental": "Incremental curriculum",
    "domain_randomization": "Domain randomization",
    "target": "Target only (no curriculum)",
    "robust_plr": "Robust PLR (PLR⊥)",
    "accel": "ACCEL",
    "alp_gmm": "ALP-GMM",
}
"""The heading of each teacher's section."""


def teacher_classes() -> dict[str, type]:
    """Canonical name → class, with the aliases of each, from the registry."""
    from curriculum_envs.multiroom import MULTIROOM_TASK_SPACE
    from curriculum_envs.teachers import make_teacher, teacher_names

    classes: dict[str, type] = {}
    aliases: dict[str, list[str]] = {}
    for name in teacher_names():
        cls = type(make_teacher(name, MULTIROOM_TASK_SPACE, seed=0))
        classes.setdefault(cls.name, cls)
        if name != cls.name:
            aliases.setdefault(cls.name, []).append(name)
    return {name: (classes[name], sorted(aliases.get(name, []))) for name in REFERENCES if name in classes} | {
        name: (cls, sorted(aliases.get(name, []))) for name, cls in classes.items() if name not in REFERENCES
    }


ROLE = re.compile(r":[\w:]+:`~?([^`]+)`")
"""A Sphinx role in a docstring (``:class:`~x.Y```): shown as code in a table, where it cannot resolve."""


def argument_docs(cls: type) -> dict[str, str]:
    """What the ``Args:`` section of a class docstring says of each argument (``a, b: text`` gives both)."""
    doc = inspect.getdoc(cls) or ""
    match = re.search(r"^Args:\n((?:(?:    .*)?\n?)+)", doc, flags=re.M)
    if match is None:
        return {}
    entries: dict[str, str] = {}
    names: list[str] = []
    for line in match.group(1).splitlines():
        head = re.match(r"    ([\w, ]+):\s*(.*)", line)
        if head and not line.startswith("     "):
            names = [name.strip() for name in head.group(1).split(",")]
            for name in names:
                entries[name] = head.group(2)
        elif names and line.strip():
            for name in names:
                entries[name] += " " + line.strip()
    return {name: ROLE.sub(r"``\1``", text).replace("|", "\\|") for name, text in entries.items()}


def settings_table(cls: type) -> list[str]:
    """The constructor's keyword settings with their defaults and what the class docstring says of each."""
    meanings = argument_docs(cls)
    rows = ["| setting | default | meaning |", "|---|---|---|"]
    for parameter in inspect.signature(cls.__init__).parameters.values():
        if parameter.name in ("self", "space") or parameter.kind in (parameter.VAR_KEYWORD, parameter.VAR_POSITIONAL):
            continue
        default = "required" if parameter.default is parameter.empty else f"`{parameter.default!r}`"
        rows.append(f"| `{parameter.name}` | {default} | {meanings.get(parameter.name, '')} |")
    return rows


def domain_defaults(name: str) -> list[str]:
    """What each domain's task space declares for teacher ``name``."""
    from curriculum_envs.bipedal import BIPEDAL_TASK_SPACE
    from curriculum_envs.multiroom import MULTIROOM_TASK_SPACE

    spaces = {"MultiRoom": MULTIROOM_TASK_SPACE, "BipedalWalker": BIPEDAL_TASK_SPACE}
    try:
        from curriculum_envs.procgen_suite.games import GAME_SPECS

        spaces["Procgen (Leaper, easy)"] = GAME_SPECS["Leaper"].task_space("easy")
    except ImportError:
        pass
    lines = []
    for domain, space in spaces.items():
        declared = space.teacher_defaults.get(name)
        if declared:
            lines.append(f"- {domain}: " + ", ".join(f"`{key}={value!r}`" for key, value in declared.items()))
    return ["Declared by the domains (they override the defaults above):", "", *lines, ""] if lines else []


def code_of(path: Path) -> str:
    """A module's code without its docstrings and comments: what the numbers can depend on."""
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if (
            isinstance(body, list)
            and body
            and isinstance(body[0], ast.Expr)
            and isinstance(body[0].value, ast.Constant)
            and isinstance(body[0].value.value, str)
        ):
            node.body = body[1:] or [ast.Pass()]
    return ast.dump(tree)


def sources_hash() -> str:
    """Hash of the code (not the docs) of every module the comparison's numbers depend on."""
    package = ROOT / "curriculum_envs"
    files = sorted(
        [
            *(package / "teachers").glob("*.py"),
            package / "student.py",
            package / "spaces.py",
            package / "multiroom.py",
            BENCHMARK,
        ]
    )
    digest = hashlib.sha256()
    for path in files:
        digest.update(code_of(path).encode())
    return digest.hexdigest()[:16]


def run_comparison(cache: Path) -> dict:
    """Updates-to-solve per teacher on MultiRoom's space, computed or read from ``cache``."""
    path = cache / f"teachers_on_student-{sources_hash()}.json"
    if path.exists():
        return json.loads(path.read_text())
    spec = importlib.util.spec_from_file_location("teachers_on_student", BENCHMARK)
    benchmark = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(benchmark)
    from curriculum_envs.student import compare_teachers
    from tqdm import tqdm

    results = {}
    for name in tqdm(benchmark.TEACHERS, desc="teachers on the simulated student", unit="teacher"):
        results.update(
            compare_teachers(
                benchmark.SPACES["multiroom"], [name], range(SEEDS), max_updates=MAX_UPDATES, **benchmark.SIZES
            )
        )
    data = {"results": results, "sizes": benchmark.SIZES, "seeds": SEEDS, "max_updates": MAX_UPDATES}
    cache.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, default=float))
    return data


def plot_comparison(data: dict, path: Path) -> None:
    """Updates to solve θ_t per teacher: one dot per seed, the bar at the mean (unsolved at the budget)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    results, budget = data["results"], data["max_updates"]
    names = list(results)
    fig, ax = plt.subplots(figsize=(7, 3.2))
    for index, name in enumerate(names):
        runs = [budget if u is None else u for u in results[name]["updates_to_solve"]]
        ax.bar(
            index,
            results[name]["mean"],
            color="#9ecae1" if all(u is not None for u in results[name]["updates_to_solve"]) else "#fdae6b",
        )
        ax.scatter([index] * len(runs), runs, color="black", s=12, zorder=3)
    ax.axhline(budget, color="grey", linestyle=":", linewidth=1)
    ax.text(len(names) - 0.5, budget, f"budget {budget}", ha="right", va="bottom", fontsize=8, color="grey")
    ax.set_xticks(range(len(names)), names)
    ax.set_ylabel("PPO updates to solve θ_t")
    ax.set_title(
        f"Simulated student on MultiRoom, {data['seeds']} seeds (lower is better; orange: not always solved)",
        fontsize=9,
    )
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)


def comparison_section(results: str, cache: Path, picture: Path) -> list[str]:
    """The comparison table and plot, or a note when this build skips them."""
    lines = ["## Compared on the simulated student", ""]
    if results != "compute":
        return lines + [
            "This build skipped the comparison run (`make docs` computes it). The recorded numbers are in",
            "[Benchmarks](../../benchmarks/README.md#teachers-on-the-simulated-student).",
            "",
        ]
    data = run_comparison(cache)
    plot_comparison(data, picture)
    sizes = data["sizes"]
    lines += [
        "Computed while this site was built, by the code of {mod}`curriculum_envs.student`: every teacher drives a fresh",
        f"{{class}}`~curriculum_envs.student.SimulatedStudent` on MultiRoom's task space, {sizes['episodes_per_update']} episodes",
        f"of {sizes['episode_length']} frames per update, seeds 0-{data['seeds'] - 1}, until the target's return reaches R_S",
        f"(unsolved runs count as the budget of {data['max_updates']} updates). The same run with both spaces and the wall",
        "times: `python benchmarks/teachers_on_student.py`; its recorded numbers and a discussion are in",
        "[Benchmarks](../../benchmarks/README.md#teachers-on-the-simulated-student).",
        "",
        "| teacher | solved | mean ± std | median | min | max | per seed |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, stats in data["results"].items():
        runs = stats["updates_to_solve"]
        solved = sum(u is not None for u in runs)
        per_seed = " ".join("—" if u is None else str(u) for u in runs)
        if solved:
            lines.append(
                f"| `{name}` | {solved}/{len(runs)} | {stats['mean']:.1f} ± {stats['std']:.1f} | {stats['median']:g} | {stats['min']:g} | {stats['max']:g} | {per_seed} |"
            )
        else:
            lines.append(f"| `{name}` | 0/{len(runs)} | ({data['max_updates']}) | — | — | — | {per_seed} |")
    return lines + ["", f"![updates to solve per teacher](/{picture.relative_to(ROOT).as_posix()})", ""]


def write_teachers_page(path: Path, results: str, cache: Path) -> None:
    """Write the teachers page to ``path``."""
    from site_pages import summary, write_if_changed

    lines = [
        "# Teachers",
        "",
        "A teacher picks the task θ of every episode and learns from the returns. Make one by name with",
        "{func}`curriculum_envs.make_teacher`, or pass its name as `teacher=` to a `Curriculum…` env; configure it with",
        "`teacher_kwargs={...}`. Every teacher implements {class}`curriculum_envs.teachers.Teacher`.",
        "",
    ]
    for name, (cls, aliases) in teacher_classes().items():
        names = ", ".join(f"`{n}`" for n in [name, *aliases])
        lines += [
            f"## {TITLES.get(name, cls.__name__)}",
            "",
            f"Names: {names}. Class: {{class}}`{cls.__module__}.{cls.__qualname__}`.",
            "",
            summary(cls),
            "",
            f"**Reference.** {REFERENCES.get(name, 'see the class documentation.')}",
            "",
            *settings_table(cls),
            "",
            *domain_defaults(name),
        ]
    picture = ROOT / "docs" / "generated" / "teachers_on_student.png"
    lines += comparison_section(results, cache, picture)
    write_if_changed(path, "\n".join(lines))
