"""One page per domain (MultiRoom, BipedalWalker, each Procgen game), written from its declaration.

Everything on a page is read from the code at build time: the task space of each mode (axes,
bounds, steps, θ_e, θ_t, R_S, the teacher defaults declared on it), the intervention (the game's
``GameSpec``), the Gymnasium ids registered for it, and pictures of levels drawn by the domain's
own renderer (Procgen: :mod:`curriculum_envs.procgen_suite.render_suite`).

Pictures are committed beside the docs with ``docs/pictures.json``, which records a hash of the
declaration each one was drawn from. ``pictures="draw"`` (``make docs``) redraws a picture whose
declaration changed; ``pictures="cached"`` (the test suite's fast build) draws nothing and warns
about a stale one, so a strict build fails until ``make docs`` has redrawn it.
"""

from __future__ import annotations

import hashlib
import json
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from sphinx.util import logging

logger = logging.getLogger(__name__)

ROOT = Path(__file__).resolve().parents[2]
MANIFEST = ROOT / "docs" / "pictures.json"


@dataclass
class Domain:
    """What a domain page shows; ``spaces`` maps a distribution mode to its task space."""

    name: str
    slug: str
    spaces: dict
    summary: str
    intervention: str
    api: str
    ids_pattern: str
    picture: str
    picture_caption: str
    picture_key: dict
    draw: Callable[[Path], None]
    example_id: str
    extra: list[str] = field(default_factory=list)
    see_also: str = ""


def _fmt(value: float) -> str:
    return f"{value:g}"


def _task(space, values) -> str:
    return "(" + ", ".join(_fmt(v) for v in values) + ")" if space.dim > 1 else _fmt(values[0])


def declaration_hash(domain: Domain) -> str:
    """Hash of what the picture depends on: the axes and target of each mode, and the picture's settings."""
    payload = {
        "spaces": {
            mode: {"axes": space.to_dict()["axes"], "target": space.target_task.tolist()}
            for mode, space in domain.spaces.items()
        },
        "picture": domain.picture_key,
    }
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()[:16]


# --- the pictures -------------------------------------------------------------------------------------------


def draw_multiroom(path: Path) -> None:
    """MultiRoom's first frame (the whole 13×13 grid) at every room count, on level seed 0."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from curriculum_envs.multiroom import MULTIROOM_TASK_SPACE, ParametricMultiRoom

    space = MULTIROOM_TASK_SPACE
    rooms = list(range(int(space.low[0]), int(space.high[0]) + 1))
    env = ParametricMultiRoom(render_mode="rgb_array")
    fig, axes = plt.subplots(1, len(rooms), figsize=(3 * len(rooms), 3.3))
    try:
        for ax, count in zip(axes, rooms):
            env.reset(options={"task": [count], "level_seed": 0})
            ax.imshow(env.render())
            ax.set_title(
                f"rooms = {count}" + (" (θ_e)" if count == rooms[0] else " (θ_t)" if count == rooms[-1] else ""),
                fontsize=10,
            )
            ax.axis("off")
    finally:
        env.close()
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def bipedal_triplet(space) -> list[np.ndarray]:
    """θ_e, the middle of every axis, θ_t (integer axes rounded half up)."""
    middle = (space.low + space.high) / 2
    middle = np.where(space.integer_mask, np.floor(middle + 0.5), middle)
    return [space.easiest, middle, space.target_task]


def draw_bipedal(path: Path) -> None:
    """The whole terrain of level seed 0 at θ_e, the middle task and θ_t, drawn from its polygons."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon

    from curriculum_envs.bipedal import BIPEDAL_TASK_SPACE, ParametricBipedalWalker

    space = BIPEDAL_TASK_SPACE
    env = ParametricBipedalWalker()
    fig, axes = plt.subplots(3, 1, figsize=(12, 6.5), sharex=True, sharey=True)
    try:
        for ax, label, theta in zip(axes, ("θ_e", "middle", "θ_t"), bipedal_triplet(space)):
            env.reset(options={"task": theta, "level_seed": 0})
            walker = env.unwrapped
            for poly, colour in walker.terrain_poly:
                ax.add_patch(Polygon(poly, closed=True, facecolor=np.array(colour) / 255, edgecolor="none"))
            ax.plot(walker.terrain_x, walker.terrain_y, color="black", linewidth=0.6)
            ax.set_xlim(min(walker.terrain_x), max(walker.terrain_x))
            ax.set_ylabel("y (m)")
            ax.set_title(f"{label}: θ = {_task(space, theta)}", fontsize=9)
        ax.set_ylim(0, max(max(line.get_ydata()) for ax in axes for line in ax.get_lines()) + 1)
    finally:
        env.close()
    axes[-1].set_xlabel("x (m)")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def draw_procgen(game: str) -> Callable[[Path], None]:
    """The suite's own picture of ``game`` (:func:`curriculum_envs.procgen_suite.render_suite.main`)."""

    def draw(path: Path) -> None:
        from curriculum_envs.procgen_suite import render_suite

        render_suite.main(["--games", game, "--out-dir", str(path.parent)])

    return draw


# --- the domains --------------------------------------------------------------------------------------------


def domains() -> list[Domain]:
    """Every domain of the package, MultiRoom and BipedalWalker first, then the Procgen games."""
    from curriculum_envs import bipedal
    from curriculum_envs.multiroom import DEFAULT_MAX_STEPS, GRID_SIZE, MULTIROOM_TASK_SPACE

    found = [
        Domain(
            name="MultiRoom",
            slug="multiroom",
            spaces={"": MULTIROOM_TASK_SPACE},
            summary=(
                f"MiniGrid's MultiRoom: a {GRID_SIZE}×{GRID_SIZE} grid of rooms chained by doors; reach the green goal "
                f"in the last room within {DEFAULT_MAX_STEPS} steps."
            ),
            intervention="do(θ) sets minigrid's minimum and maximum room count to θ before each generation, so the level has exactly θ rooms.",
            api="curriculum_envs.multiroom",
            ids_pattern=r"(Parametric|Curriculum)MultiRoom\w*-v\d+",
            picture="docs/pictures/multiroom.png",
            picture_caption="The first frame at every room count, level seed 0 (the agent is the red triangle).",
            picture_key={"renderer": "multiroom-rooms", "seed": 0},
            draw=draw_multiroom,
            example_id="CurriculumMultiRoom-v0",
        ),
        Domain(
            name="BipedalWalker",
            slug="bipedalwalker",
            spaces={"": bipedal.BIPEDAL_TASK_SPACE},
            summary="Gymnasium's BipedalWalker on terrain from ACCEL's generator: walk to the end of the track in 2000 steps.",
            intervention="do(θ) replaces gymnasium's terrain generator by one whose roughness, pits, stumps and stairs follow θ (each low/high pair sorted).",
            api="curriculum_envs.bipedal",
            ids_pattern=r"(Parametric|Curriculum)BipedalWalker\w*-v\d+",
            picture="docs/pictures/bipedalwalker.png",
            picture_caption="The whole track of level seed 0 at θ_e, the middle of every axis and θ_t.",
            picture_key={"renderer": "bipedal-terrain-profile", "seed": 0},
            draw=draw_bipedal,
            example_id="CurriculumBipedalWalker-v0",
            extra=zero_shot_section(bipedal),
            see_also="How θ becomes terrain, rule by rule: [BipedalWalker's terrain task space](../../bipedal-terrain.md).",
        ),
    ]
    try:
        from curriculum_envs.procgen_suite import render_suite
        from curriculum_envs.procgen_suite.games import GAME_SPECS
    except ImportError as error:  # the procgen extra is missing: no game pages
        logger.warning(f"no Procgen game pages: {error}")
        return found
    for name, spec in GAME_SPECS.items():
        realized = (
            "by editing a vanilla Procgen level in place (state editing)"
            if spec.intervene is not None
            else "by seed conditioning (the first Procgen seed whose level has θ)"
        )
        mode = render_suite.MODES.get(name, "easy")
        seed = render_suite.SEEDS.get(name, 0)
        found.append(
            Domain(
                name=name,
                slug=name.lower(),
                spaces=dict(spec.task_spaces),
                summary=f"Procgen's {spec.game}: {spec.description} ({spec.max_episode_steps} steps per episode).",
                intervention=f'do(θ) is realized {realized}; θ is read back from the level and reported as `info["measured_task"]`.',
                api=spec.intervene.__module__ if spec.intervene is not None else spec.seed_candidates.__module__,
                ids_pattern=rf"(Parametric|Curriculum){name}(Terminal)?-v\d+",
                picture=f"docs/procgen/{name.lower()}.png",
                picture_caption=(
                    f"θ_e, the middle task and θ_t ({mode} mode, level seed {seed}): Procgen's first frame, and below it "
                    "the whole level (tiles, every entity as its box, the agent as a star)."
                ),
                picture_key={"renderer": "render_suite", "mode": mode, "seed": seed},
                draw=draw_procgen(name),
                example_id=f"Curriculum{name}-v0",
                see_also=(
                    "How a level reaches a slot of the vector env: [the native Procgen vector env](../../procgen/vector-env.md); "
                    "what a game module declares: [writing a Procgen game module](../../procgen/game-modules.md); how faithful "
                    "the levels are to Procgen's: [Procgen fidelity](../../procgen-fidelity.md)."
                ),
            )
        )
    return found


def zero_shot_section(bipedal) -> list[str]:
    """The zero-shot test suite of the paper's Fig. 6, from ``ZERO_SHOT_SUITE``."""
    lines = [
        "## Zero-shot test suite",
        "",
        "The paper's Fig. 6 evaluates on these envs; {func}`curriculum_envs.bipedal.evaluate_zero_shot` "
        "returns the mean return on each and their composite.",
        "",
        "| name | id | θ | terrain |",
        "|---|---|---|---|",
    ]
    for name, entry in bipedal.ZERO_SHOT_SUITE.items():
        task = "gymnasium's own" if entry.task is None else _task(bipedal.BIPEDAL_TASK_SPACE, entry.task)
        lines.append(f"| {name} | `{entry.env_id}` | {task} | {entry.description} |")
    return lines + [""]


# --- the pages ----------------------------------------------------------------------------------------------


def registered_ids(pattern: str) -> list[str]:
    """The Gymnasium ids matching ``pattern`` (``import curriculum_envs`` has registered them)."""
    import gymnasium as gym

    import curriculum_envs  # noqa: F401

    regex = re.compile(pattern)
    return sorted(env_id for env_id in gym.registry if regex.fullmatch(env_id))


def task_space_section(domain: Domain) -> list[str]:
    """Axes with their bounds in every mode, then θ_e, θ_t and R_S of each mode."""
    modes = list(domain.spaces)
    first = domain.spaces[modes[0]]
    names = list(dict.fromkeys(name for space in domain.spaces.values() for name in space.names))
    label = {mode: f"{mode} bounds" if mode else "bounds" for mode in modes}
    lines = [
        "## Task space",
        "",
        "| axis | kind | " + " | ".join(label[m] for m in modes) + " | step Δθ | meaning |",
        "|---|---|" + "---|" * len(modes) + "---|---|",
    ]
    for name in names:
        axes = {mode: space.axis(name) for mode, space in domain.spaces.items() if name in space.names}
        some = next(iter(axes.values()))
        bounds = [f"[{_fmt(axes[m].low)}, {_fmt(axes[m].high)}]" if m in axes else "—" for m in modes]
        steps = sorted({_fmt(axis.step) for axis in axes.values()})
        lines.append(
            f"| `{name}` | {some.kind} | " + " | ".join(bounds) + f" | {' / '.join(steps)} | {some.description} |"
        )
    lines += ["", "| mode | θ_e | θ_t | R_S |", "|---|---|---|---|"]
    for mode, space in domain.spaces.items():
        solved = _fmt(space.solved_threshold) if space.solved_threshold is not None else "—"
        if space.train_solved_threshold is not None and space.train_solved_threshold != space.solved_threshold:
            solved += f" (training tasks: {_fmt(space.train_solved_threshold)})"
        lines.append(
            f"| {mode or '—'} | {_task(space, space.easiest)} | {_task(space, space.target_task)} | {solved} |"
        )
    lines += [
        "",
        "Axes are ordered by difficulty (larger = harder): θ_e is every axis's low, θ_t the declared target, R_S the "
        "return at which a task counts as solved (training stops when θ_t's evaluation return reaches it).",
        "",
    ]
    defaults = first.teacher_defaults
    if defaults:
        where = f"the {modes[0]} task space" if modes[0] else "this task space"
        lines += [
            f"Teacher settings declared on {where} (keyword arguments override them):",
            "",
            "| teacher | settings |",
            "|---|---|",
        ]
        for teacher, settings in defaults.items():
            shown = ", ".join(f"`{key}={value!r}`" for key, value in settings.items())
            lines.append(f"| `{teacher}` | {shown} |")
        lines.append("")
    return lines


def picture_section(domain: Domain, mode: str, manifest: dict) -> list[str]:
    """The pictures of levels, drawn or checked against the manifest as ``mode`` says."""
    path = ROOT / domain.picture
    wanted = declaration_hash(domain)
    stale = manifest.get(domain.picture) != wanted or not path.exists()
    if stale and mode == "draw":
        logger.info(f"drawing {domain.picture} (its declaration changed)")
        path.parent.mkdir(parents=True, exist_ok=True)
        domain.draw(path)
        manifest[domain.picture] = wanted
        stale = False
    if stale:
        logger.warning(
            f"{domain.picture} was not drawn from {domain.name}'s current task-space declaration: run `make docs` to redraw it"
        )
    if not path.exists():
        return []
    return ["## Levels", "", f"![{domain.name} levels](/{domain.picture})", "", domain.picture_caption, ""]


def example_section(domain: Domain) -> list[str]:
    """A short example that makes the curriculum env and prints the first task (run by the tests)."""
    return [
        "## Use it",
        "",
        "```python",
        "import gymnasium as gym",
        "import curriculum_envs  # registers the ids",
        "",
        f'env = gym.make("{domain.example_id}", teacher="curate")',
        "obs, info = env.reset(seed=0)",
        'print(info["task"])  # the task θ CURATE chose for the first episode',
        "env.close()",
        "```",
        "",
    ]


def domain_page(domain: Domain, pictures: str, manifest: dict) -> str:
    """The Markdown source of one domain's page."""
    ids = registered_ids(domain.ids_pattern)
    lines = [
        f"# {domain.name}",
        "",
        domain.summary,
        "",
        f"**Intervention.** {domain.intervention} How each axis is realized: {{mod}}`{domain.api}`.",
        "",
        *([domain.see_also, ""] if domain.see_also else []),
        *task_space_section(domain),
        "## Registered ids",
        "",
        *(f"- `{env_id}`" for env_id in ids),
        "",
        '`Parametric…` ids take the task at reset (`options={"task": θ, "level_seed": s}`); `Curriculum…` ids embed a teacher '
        '(`teacher="curate"`, any name of the [teachers page](../teachers.md)).',
        "",
        *domain.extra,
        *picture_section(domain, pictures, manifest),
        *example_section(domain),
    ]
    return "\n".join(lines)


def write_domain_pages(out: Path, pictures: str) -> None:
    """Write one page per domain and their index into ``out``; update the picture manifest."""
    from site_pages import write_if_changed

    manifest = json.loads(MANIFEST.read_text()) if MANIFEST.exists() else {}
    all_domains = domains()
    rows = []
    for domain in all_domains:
        write_if_changed(out / f"{domain.slug}.md", domain_page(domain, pictures, manifest))
        modes = list(domain.spaces)
        space = domain.spaces[modes[0]]
        rows.append(
            f"| [{domain.name}]({domain.slug}.md) | {', '.join(f'`{n}`' for n in space.names)} | {_fmt(space.solved_threshold)} | {', '.join(m for m in modes if m) or '—'} |"
        )
    if pictures == "draw":
        write_if_changed(MANIFEST, json.dumps(manifest, indent=1, sort_keys=True) + "\n")
    toc = "\n".join(domain.slug for domain in all_domains)
    index = "\n".join(
        [
            "# Domains",
            "",
            "Every domain of the package, each page generated from its task-space declaration.",
            "",
            "| domain | axes | R_S | modes |",
            "|---|---|---|---|",
            *rows,
            "",
            f"```{{toctree}}\n:hidden:\n\n{toc}\n```",
            "",
        ]
    )
    write_if_changed(out / "index.md", index)
