"""Plunder (NOT registered, NOT in GAME_SPECS): θ = (ships to defeat ∈ [1, 20], juice penalty
for a friendly ship ∈ [1, 10][, panels ∈ [0, 3] in hard mode]), Tables 6-7.

Status: a tested building block for the next session, not a suite game. θ_1 and θ_3 are level
edits (exact); θ_2 changes the game's *dynamics* (plunder.cpp hard-codes ``juice_left -= 0.1``
per friendly ship destroyed), which no level edit can express. :class:`PlunderJuicePenalty`
realizes it exactly for a single env by replaying steps (below), but the suite's envs
(single.py, vector.py) have no per-step hook to apply it, so ``ParametricPlunder-v0`` would
silently play vanilla's penalty; hence no registration.

Realization:

* θ_1 (exact): ``target_quota = θ_1`` (vanilla: 20); measured from it.
* θ_3 (hard, exact): vanilla places U{0..3} panels (1.2 × 0.5, in the band y ∈ [5, 10]); the
  first θ_3 are kept, missing ones are placed with vanilla's rule (uniform in the band, redrawn
  while overlapping the agent or a panel) from a generator seeded by the level seed; measured
  as the PANEL entities.
* θ_2 (exact, dynamics): the penalty is 0.01·θ_2 juice (θ_2 = 10 is vanilla's 0.1; choice where
  the paper gives no unit: θ_t = vanilla). Kept in the level's θ record. The wrapper, before
  every step, keeps the state; replays the step in a scratch env from the same state with juice
  set to 0.5 (far from the clamp at 1 and the end at 0) to count the friendly kills k of the
  step from the juice change (−0.0015 per step, −0.02 per shot, +0.1 per target, −0.1 per
  friendly ship); if k > 0, it reloads the kept state with ``juice_left += (0.1 − 0.01·θ_2)·k``
  and steps again. Procgen's step is deterministic given the state (its generator is in it) and
  juice feeds only the clamp and the end check, so the result is the modified game's step,
  including episodes a smaller penalty does not end.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from curriculum_envs.procgen_suite import codec
from curriculum_envs.procgen_suite.codec import Entity, ProcgenState
from curriculum_envs.procgen_suite.games._common import int_space, record_task, recorded_task
from curriculum_envs.procgen_suite.levels import MAX_STATE_SIZE, GameSpec

__all__ = ["PLUNDER", "PLUNDER_TASK_SPACES", "measure_plunder", "intervene_plunder", "friendly_kills", "PlunderJuicePenalty"]

PANEL, SHIP = 6, 7
_PANEL_RX, _PANEL_RY = 1.2, 0.5
_VANILLA_PENALTY = 0.1
_STEP_DRAIN, _SHOT_COST, _TARGET_GAIN = 0.0015, 0.02, 0.1
_PROBE_JUICE = 0.5


def _axes(mode: str) -> list[tuple[str, int, int, str]]:
    axes = [("ships", 1, 20, "number of target ships to destroy"), ("juice_penalty", 1, 10, "juice lost per friendly ship, in 0.01")]
    if mode == "hard":
        axes.append(("panels", 0, 3, "number of panels blocking the line of fire"))
    return axes


PLUNDER_TASK_SPACES = {mode: int_space("Plunder", mode, _axes(mode), max_episode_steps=4000) for mode in ("easy", "hard")}
"""Θ of Plunder per mode (Tables 6-7); θ_t = (20, 10) easy, (20, 10, 3) hard."""


def _bounds(state: ProcgenState) -> list[tuple[int, int]]:
    mode = "easy" if state.header.distribution_mode == 0 else "hard"
    return [(int(a.low), int(a.high)) for a in PLUNDER_TASK_SPACES[mode].axes]


def _overlaps(x: float, y: float, others: list[Entity]) -> bool:
    return any(abs(x - e.x) < _PANEL_RX + e.rx and abs(y - e.y) < _PANEL_RY + e.ry for e in others)


def intervene_plunder(state: ProcgenState, theta: np.ndarray, level_seed: int, mode: str) -> None:
    """do(ships = θ_1[, panels = θ_3]) on a vanilla Plunder level; θ_2 goes to the θ record."""
    values = [int(v) for v in theta]
    state.tail.target_quota = values[0]
    if mode == "hard":
        width, height = state.base.main_width, state.base.main_height
        agent = state.agent()
        panels = [e for e in state.entities if e.type == PANEL]
        kept = panels[: values[2]]
        rng = np.random.default_rng([level_seed & 0xFFFFFFFF, level_seed >> 32, 0x504C4E44])
        template = panels[0] if panels else None
        while len(kept) < values[2]:
            for _ in range(101):  # vanilla's reposition: at most 100 redraws
                x = (width - 2 * _PANEL_RX) * rng.random() + _PANEL_RX
                y = (0.25 * height - 2 * _PANEL_RY) * rng.random() + _PANEL_RY + 0.25 * height
                if not _overlaps(x, y, [agent, *kept]):
                    break
            panel = template.copy() if template is not None else Entity(
                0.0, 0.0, 0.0, 0.0, _PANEL_RX, _PANEL_RY, PANEL, PANEL, 0, 0, 0, 0, 0.0, 0.0, 0.0, 0, -1, -1, 0, -1, 0,
                1.0, 0, 0, 1, 1.0, 1.0, -100.0, 1.0, 1.0, 0.0,
            )  # fmt: skip
            panel.x, panel.y = x, y
            kept.append(panel)
        others = [e for e in state.entities if e.type != PANEL and e is not agent]
        state.entities = [agent, *kept, *others]
    record_task(state, values, _bounds(state))


def measure_plunder(state: ProcgenState) -> np.ndarray:
    """θ_1 from target_quota, θ_3 from the panels (exact); θ_2 from the θ record (vanilla: 10)."""
    recorded = recorded_task(state, _bounds(state))
    penalty = 10 if recorded is None else recorded[1]
    values = [state.tail.target_quota, penalty]
    if state.header.distribution_mode != 0:
        values.append(sum(1 for e in state.entities if e.type == PANEL))
    return np.array(values, dtype=np.float64)


def friendly_kills(before: ProcgenState, after: ProcgenState) -> int:
    """Friendly ships destroyed in one step, from two states of the same episode whose step
    started at juice 0.5: the juice change less the step drain, the shot and the targets."""
    shot = after.tail.last_fire_time == after.header.cur_time and after.header.cur_time != before.tail.last_fire_time
    targets = after.tail.targets_hit - before.tail.targets_hit
    expected = before.tail.juice_left - _STEP_DRAIN - _SHOT_COST * shot + _TARGET_GAIN * targets
    return max(int(round((expected - after.tail.juice_left) / _VANILLA_PENALTY)), 0)


class PlunderJuicePenalty(gym.Wrapper):
    """Exact θ_2 for a single ParametricProcgenEnv of :data:`PLUNDER` (see the module docstring)."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        from curriculum_envs.procgen_suite.levels import make_procgen_env

        base = env.unwrapped
        self._procgen = base.procgen
        self._scratch = make_procgen_env("plunder", 1, base.distribution_mode, num_levels=1, start_level=0, num_threads=0)
        self._buffer = self._scratch._ffi.new(f"char[{MAX_STATE_SIZE}]")
        self.penalty = _VANILLA_PENALTY
        self.replays = 0

    def _read(self, env) -> bytes:
        n = env.call_c_func("get_state", 0, self._buffer, MAX_STATE_SIZE)
        return bytes(env._ffi.buffer(self._buffer, n))

    def reset(self, **kwargs: Any):
        obs, info = self.env.reset(**kwargs)
        self.penalty = 0.01 * float(info["measured_task"][1])
        return obs, info

    def step(self, action: Any):
        if self.penalty == _VANILLA_PENALTY:
            return self.env.step(action)
        before_raw = self._read(self._procgen)
        before = codec.decode(before_raw)
        probe = codec.decode(before_raw)
        probe.tail.juice_left = _PROBE_JUICE
        probe_raw = codec.checked_state_bytes(probe, game="plunder")
        self._scratch.call_c_func("set_state", 0, probe_raw, len(probe_raw))
        self._scratch.act(np.array([int(action)], dtype=np.int32))
        _, _, first = self._scratch.observe()
        kills = 0 if first[0] else friendly_kills(probe, codec.decode(self._read(self._scratch)))
        if kills:
            before.tail.juice_left += (_VANILLA_PENALTY - self.penalty) * kills
            raw = codec.checked_state_bytes(before, game="plunder")
            self._procgen.call_c_func("set_state", 0, raw, len(raw))
            self.replays += 1
        return self.env.step(action)

    def close(self) -> None:
        self._scratch.close()
        super().close()


PLUNDER = GameSpec(
    name="Plunder",
    game="plunder",
    task_spaces=PLUNDER_TASK_SPACES,
    max_episode_steps=4000,
    measure=measure_plunder,
    intervene=intervene_plunder,
    description="sink the target ships, spare the friendly ones, before the juice runs out; θ = (ships, penalty[, panels])",
)
