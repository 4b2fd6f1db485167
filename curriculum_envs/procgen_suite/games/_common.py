"""Small shared pieces of the game modules: task-space builder, seed streams,
Procgen's ``std::mt19937`` draws, fixed per-item uniforms.

* :func:`int_space` — a TaskSpace of integer axes with the suite's R_S, Δθ (:func:`axis_step`)
  and Table 2's teacher settings at the game's rollout length (:func:`teacher_defaults`).
* :data:`SOLVED_THRESHOLD` — R_S of every game with a module of its own (8.0, as Leaper in Table 2; see below).
* :func:`condition_candidates` — the Procgen seed stream of a level seed for seed conditioning.
* :func:`mt_draws` — the first raw outputs of the generator Procgen seeds with a level seed.
* :func:`fixed_uniform` — one uniform in [0, 1) per (level seed, item), for nested thinning.
* :func:`record_task` / :func:`recorded_task` — the θ record of distribution-parameter axes.

Distribution-parameter axes (a probability or a range bound: Jumper's spike probability,
Climber's enemy probability, StarPilot's gap / group size / fire time) cannot be read back from
one level: a level is one sample of the distribution θ parameterizes. For those axes the
intervention writes θ into the level's *record*, the PLAYER entity's ``climber_spawn_x`` float,
which Procgen serializes but only climber.cpp reads, and only for enemies (so the agent's is
free in every game): the values are packed mixed-radix into one integer below 2**24, exact in a
float32. ``measure`` then returns the recorded θ only after checking that the level's content
satisfies every hard constraint θ implies (e.g. no group larger than θ), NaN otherwise; the
fidelity script (``benchmarks/procgen_fidelity.py``) estimates those parameters statistically
from the content of many levels.

Why R_S = 8.0 everywhere: the paper gives R_S only for Leaper (8.0, Table 2) and says it is set
"slightly below" the best return a random curriculum reaches on θ_t (App. D). Without those
trainings we keep 8.0 = 80 % of the completion bonus 10 that every Procgen game pays: in the
terminal-reward ("-T") variants it means "completes the level ~80 % of the time"; in the dense
games every task of Θ can reach it (the smallest best return, at θ_e, is ≥ 10 in each game), so
no task is unsolvable by construction. Override per teacher with ``solved_threshold=``.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterator, Sequence

import numpy as np

from curriculum_envs.procgen_suite.codec import ProcgenState

from curriculum_envs.procgen_suite.levels import splitmix_seeds
from curriculum_envs.spaces import Axis, TaskSpace
from curriculum_envs.teachers.plr import PROCGEN_PLR_DEFAULTS

__all__ = [
    "SOLVED_THRESHOLD", "int_space", "axis_step", "rollout_length", "teacher_defaults",
    "condition_candidates", "mt_draws", "fixed_uniform", "tag",
    "record_task", "recorded_task",
]  # fmt: skip

SOLVED_THRESHOLD = 8.0
"""R_S of the games with a module of their own (see the module docstring for why)."""


def axis_step(low: int, high: int) -> int:
    """The incremental curriculum's Δθ on an axis: about a tenth of its range, at least 1.

    App. C keeps Δθ = 1 on every axis in its experiments, whose axes have at most a few values
    (Leaper's and Maze's keep 1 here too), and notes that the best increment is domain-specific.
    On the suite's wide axes (StarPilot's finish time [1, 500], Miner's boulders [0, 80]) 1 would
    mean hundreds of curriculum stages, so these declare about ten increments from θ_e to θ_t;
    ``teacher_kwargs={"increment": 1}`` gives the paper's setting.
    """
    return max(1, round((high - low) / 10))


def rollout_length(max_episode_steps: int) -> int:
    """PPO rollout length for a game: its episode length rounded to the nearest power of two
    (paper App. D.3: "set the PPO rollout length to the nearest power of two")."""
    lower = 1 << (int(max_episode_steps).bit_length() - 1)
    return lower if max_episode_steps - lower <= 2 * lower - max_episode_steps else 2 * lower


def teacher_defaults(max_episode_steps: int, num_envs: int = 64) -> dict[str, dict[str, int | float]]:
    """Table 2's Procgen (Leaper) teacher settings with the game's own rollout length: CURATE's
    N_s = 16, Δf_sync = 4.194M frames, N_r = 4 / 2, ε = 0.75, η_min = 0.05, and one R_D window
    of num_envs × rollout frames (Leaper: 64 × 512) for CURATE and the incremental baseline, whose
    episodes are 25 % off-curriculum (Sec. 5.2: "for PCS, IC uses off-curriculum sampling, whereby
    25% of the parallelized environments use previously solved tasks"); Robust PLR and ACCEL get
    Procgen's PLR settings (L1 value loss, β 0.1, ρ 0.1)."""
    window = num_envs * rollout_length(max_episode_steps)
    return {
        "curate": {
            "samples_per_round": 16, "sync_frames": 4194304, "window_frames": window,
            "initial_rounds": 4, "rounds": 2, "epsilon": 0.75, "eta_min": 0.05,
        },
        "incremental": {"window_frames": window, "off_curriculum": 0.25},
        "robust_plr": dict(PROCGEN_PLR_DEFAULTS),
        "accel": dict(PROCGEN_PLR_DEFAULTS),
    }  # fmt: skip


def int_space(
    game: str, mode: str, axes: Sequence[tuple[str, int, int, str]], max_episode_steps: int = 1000
) -> TaskSpace:
    """A TaskSpace of integer axes ``(name, low, high, description)`` named ``<game>-<mode>``,
    each with :func:`axis_step` as its step, R_S = :data:`SOLVED_THRESHOLD` and
    :func:`teacher_defaults` for the game's episode length."""
    return TaskSpace(
        [
            Axis(name, low, high, kind="int", step=axis_step(low, high), description=text)
            for name, low, high, text in axes
        ],
        solved_threshold=SOLVED_THRESHOLD,
        name=f"{game}-{mode}",
        teacher_defaults=teacher_defaults(max_episode_steps),
    )


def tag(name: str) -> int:
    """A 32-bit constant naming a game's seed stream (so games do not share candidate seeds)."""
    return int.from_bytes(hashlib.blake2b(name.encode(), digest_size=4).digest(), "little")


def condition_candidates(level_seed: int, game: str) -> Iterator[int]:
    """The Procgen seeds tried, in order, for ``level_seed`` (independent of θ, so the levels of
    one level seed at different θ come from one stream)."""
    return splitmix_seeds(level_seed, tag(game))


def mt_draws(procgen_seed: int, n: int) -> np.ndarray:
    """The first ``n`` raw 32-bit outputs of ``std::mt19937(procgen_seed)`` as int64.

    Procgen seeds its level generator ``rand_gen`` with the level seed and ``randn(k)`` is one
    output modulo k; numpy's legacy ``RandomState(seed)`` seeds the same generator the same way
    (``init_genrand``), and ``randint(0, 2**32, dtype=uint32)`` returns one output per value.
    Used only as a filter before a seed jump: θ is always measured from the jumped state.
    """
    return np.random.RandomState(int(procgen_seed)).randint(0, 2**32, size=n, dtype=np.uint32).astype(np.int64)


def fixed_uniform(level_seed: int, game: str, *item: int) -> float:
    """A uniform in [0, 1) fixed by (level seed, game, item): the same item keeps the same draw
    at every θ, so thinning "keep iff u < p" gives nested sets across p."""
    words = [int(level_seed) & 0xFFFFFFFF, int(level_seed) >> 32, tag(game), *[int(w) & 0xFFFFFFFF for w in item]]
    return float(np.random.default_rng(words).random())


_RECORD_LIMIT = 2**24  # float32 holds every integer below this exactly


def record_task(state: ProcgenState, values: Sequence[int], bounds: Sequence[tuple[int, int]]) -> None:
    """Write integer values (each within its inclusive ``(low, high)`` bound) into the level's
    θ record (the agent's ``climber_spawn_x``), packed mixed-radix, plus one (0 = no record)."""
    code, radix = 0, 1
    for value, (low, high) in zip(values, bounds, strict=True):
        if not low <= int(value) <= high:
            raise ValueError(f"θ record: {value} outside [{low}, {high}]")
        code += (int(value) - low) * radix
        radix *= high - low + 1
    if radix >= _RECORD_LIMIT:  # pragma: no cover - every declared space fits
        raise ValueError(f"θ record: {radix} combinations do not fit a float32")
    state.agent().climber_spawn_x = float(code + 1)


def recorded_task(state: ProcgenState, bounds: Sequence[tuple[int, int]]) -> list[int] | None:
    """The values :func:`record_task` wrote, or None if the level carries no (valid) record."""
    raw = state.agent().climber_spawn_x
    if raw != raw or raw < 1 or raw != int(raw):
        return None
    code, values = int(raw) - 1, []
    for low, high in bounds:
        span = high - low + 1
        values.append(low + code % span)
        code //= span
    return values if code == 0 else None


def mt_first_outputs(seeds: np.ndarray, n: int) -> np.ndarray:
    """The first ``n`` (≤ 227) tempered outputs of ``std::mt19937(seed)`` for many seeds at once,
    shape (len(seeds), n), int64; equal row for row to :func:`mt_draws` but vectorized over seeds
    (seed conditioning filters thousands of candidate seeds per level this way)."""
    if not 0 < n <= 227:
        raise ValueError(f"n must be in [1, 227], got {n}")
    seeds = np.asarray(seeds, dtype=np.uint64) & np.uint64(0xFFFFFFFF)
    need = n + 397 + 1
    mt = np.empty((need, seeds.size), dtype=np.uint64)
    mt[0] = seeds
    mask = np.uint64(0xFFFFFFFF)
    for i in range(1, need):  # init_genrand: mt[i] = 1812433253 * (mt[i-1] ^ (mt[i-1] >> 30)) + i
        prev = mt[i - 1]
        mt[i] = (np.uint64(1812433253) * (prev ^ (prev >> np.uint64(30))) + np.uint64(i)) & mask
    out = np.empty((n, seeds.size), dtype=np.uint64)
    for i in range(n):  # the first twist, only for the words that are read
        y = (mt[i] & np.uint64(0x80000000)) | (mt[i + 1] & np.uint64(0x7FFFFFFF))
        word = mt[i + 397] ^ (y >> np.uint64(1)) ^ np.where(y & np.uint64(1), np.uint64(0x9908B0DF), np.uint64(0))
        word ^= word >> np.uint64(11)
        word ^= (word << np.uint64(7)) & np.uint64(0x9D2C5680)
        word ^= (word << np.uint64(15)) & np.uint64(0xEFC60000)
        word ^= word >> np.uint64(18)
        out[i] = word & mask
    return out.T.astype(np.int64)


def filtered_candidates(level_seed: int, game: str, keep, batch: int = 1024) -> Iterator[int]:
    """The seeds of :func:`condition_candidates` for which ``keep(seeds_array) -> bool array``
    holds, in stream order; ``keep`` predicts θ from :func:`mt_first_outputs` in batches."""
    stream = condition_candidates(level_seed, game)
    while True:
        seeds = np.fromiter((next(stream) for _ in range(batch)), dtype=np.int64, count=batch)
        yield from seeds[np.asarray(keep(seeds), dtype=bool)].tolist()
