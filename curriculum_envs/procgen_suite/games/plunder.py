"""Plunder: θ = (ships to defeat ∈ [1, 20], juice penalty for a friendly ship ∈ [1, 10][,
panels ∈ [0, 3] in hard mode]), Tables 6-7; R_S = 8.

θ_1 and θ_3 are level edits (exact); θ_2 changes the game's *dynamics* (plunder.cpp hard-codes
``juice_left -= 0.1`` per friendly ship destroyed), which no level edit can express: it is the
game's per-step hook :class:`PlunderJuicePenalty` (``GameSpec.step_hook``), which the single env
and the native vector env both apply.

Realization:

* θ_1 (exact): ``target_quota = θ_1`` (vanilla: 20); measured from it.
* θ_3 (hard, exact): vanilla places U{0..3} panels (1.2 × 0.5, in the band y ∈ [5, 10]); the
  first θ_3 are kept, missing ones are placed with vanilla's rule (uniform in the band, redrawn
  while overlapping the agent or a panel) from a generator seeded by the level seed; measured
  as the PANEL entities.
* θ_2 (exact up to float32 rounding, dynamics): the penalty is 0.01·θ_2 juice (θ_2 = 10 is
  vanilla's 0.1; choice where the paper gives no unit: θ_t = vanilla). Kept in the level's θ
  record and measured from it. The hook keeps each slot's state before the step (the state
  after the previous step, or the level's bytes) and after the step reads the juice and
  targets_hit at their fixed offsets from the end of the slot's state (no decode): Procgen
  changes the juice in a step by −0.0015, −0.02 per shot, +0.1 per target, −0.1 per friendly
  ship, then ends the episode at ≤ 0 or clamps at 1, so the friendly kills k of the step are
  the rounded remainder. Where that is ambiguous (the juice was clamped at 1 after a target hit)
  or the step ended the episode (Procgen has reset the slot), the step is replayed in a scratch
  env from the kept state with juice 0.5 (far from the clamp and the end) to count k. If k > 0
  the step is replayed from the kept state with ``juice_left += (0.1 − 0.01·θ_2)·k`` and the
  result replaces the slot's step (:class:`~curriculum_envs.procgen_suite.hooks.ScratchStepper`):
  Procgen's step is deterministic given the state and the juice feeds only the clamp and the
  end check, so this is the modified game's step, including episodes the smaller penalty does
  not end. Cost: slots with θ_2 = 10 are skipped; the others pay one get_state per step
  (≈ 0.1 ms) and a replay only on steps that destroy a friendly ship or end the episode.
"""

from __future__ import annotations

import struct
from typing import Any

import numpy as np

from curriculum_envs.procgen_suite.codec import Entity, ProcgenState
from curriculum_envs.procgen_suite.games._common import int_space, record_task, recorded_task
from curriculum_envs.procgen_suite.hooks import ScratchStepper, StepHook, StepOutcome
from curriculum_envs.procgen_suite.levels import GameSpec

__all__ = ["PLUNDER", "PLUNDER_TASK_SPACES", "measure_plunder", "intervene_plunder", "friendly_kills", "with_juice", "PlunderJuicePenalty"]

PANEL, SHIP = 6, 7
_PANEL_RX, _PANEL_RY = 1.2, 0.5
_VANILLA_PENALTY = 0.1
_STEP_DRAIN, _SHOT_COST, _TARGET_GAIN = 0.0015, 0.02, 0.1
_PROBE_JUICE = 0.5
_VANILLA_THETA_2 = 10
_FLOAT, _INT = struct.Struct("<f"), struct.Struct("<i")
# Plunder's tail ends with targets_hit, target_quota, juice_left and four floats, then the
# state's end marker: offsets from the end of the state bytes
_JUICE_FROM_END, _TARGETS_FROM_END = -24, -32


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


def _juice(data: bytes) -> float:
    return _FLOAT.unpack_from(data, len(data) + _JUICE_FROM_END)[0]


def _targets_hit(data: bytes) -> int:
    return _INT.unpack_from(data, len(data) + _TARGETS_FROM_END)[0]


def with_juice(data: bytes, juice: float) -> bytes:
    """Plunder state bytes with ``juice_left`` replaced (a float at a fixed offset from the end)."""
    out = bytearray(data)
    _FLOAT.pack_into(out, len(out) + _JUICE_FROM_END, juice)
    return bytes(out)


def friendly_kills(before: bytes, after: bytes) -> int | None:
    """Friendly ships destroyed in the step from state ``before`` to ``after`` (same episode), or
    None where the juice change cannot tell (it was clamped at 1 after a target was hit)."""
    juice = _juice(after)
    targets = _targets_hit(after) - _targets_hit(before)
    if targets > 0 and juice >= 1.0 - 1e-6:
        return None
    # before + 0.1·targets − 0.0015 − 0.02·shot − 0.1·kills = after; the shot is 0.2 of a kill
    return max(int(round((_juice(before) + _TARGET_GAIN * targets - _STEP_DRAIN - juice) / _VANILLA_PENALTY)), 0)


class PlunderJuicePenalty(StepHook):
    """θ_2 as Plunder's step hook: friendly ships cost 0.01·θ_2 juice (see the module docstring)."""

    def __init__(self, num_slots: int, distribution_mode: str, **procgen_options: Any) -> None:
        super().__init__(num_slots, distribution_mode, **procgen_options)
        self.penalty = np.full(self.num_slots, _VANILLA_PENALTY)
        self._before: list[bytes | None] = [None] * self.num_slots  # None: vanilla penalty, nothing to do
        self._stepper: ScratchStepper | None = None
        self.replays = 0  # steps replaced by the modified game's step

    def start(self, slot: int, measured_task: np.ndarray, state: bytes) -> None:
        """A new episode in ``slot``: remember its penalty and, unless it is vanilla's, its start state."""
        theta_2 = int(measured_task[1])
        self.penalty[slot] = 0.01 * theta_2
        self._before[slot] = None if theta_2 == _VANILLA_THETA_2 else state

    def _kills_by_probe(self, before: bytes, action: int) -> int:
        if self._stepper is None:
            self._stepper = ScratchStepper("plunder", self.distribution_mode, **self.procgen_options)
        probe = with_juice(before, _PROBE_JUICE)
        after, _, done, _ = self._stepper.step(probe, action)
        return 0 if done else (friendly_kills(probe, after) or 0)  # a probe that ends would end anyway

    def after_step(self, env: Any, outcome: StepOutcome) -> None:
        """Replay the steps that destroyed friendly ships with the juice penalty of θ_2."""
        for i, before in enumerate(self._before):
            if before is None:
                continue
            action = int(outcome.actions[i])
            after = None
            if outcome.done[i]:  # Procgen has reset the slot: count on a replay
                kills = self._kills_by_probe(before, action)
            else:
                after = self._stepper_read(env, i)
                kills = friendly_kills(before, after)
                if kills is None:
                    kills = self._kills_by_probe(before, action)
            if kills > 0:
                corrected = with_juice(before, _juice(before) + (_VANILLA_PENALTY - self.penalty[i]) * kills)
                after = self._stepper.replace_step(env, i, corrected, action, outcome)
                self.replays += 1
            self._before[i] = None if outcome.done[i] else after  # a finished slot gets start() next

    def _stepper_read(self, env: Any, slot: int) -> bytes:
        if self._stepper is None:
            self._stepper = ScratchStepper("plunder", self.distribution_mode, **self.procgen_options)
        return self._stepper.read(env, slot)

    def close(self) -> None:
        """Close the scratch env used for replays."""
        if self._stepper is not None:
            self._stepper.close()


PLUNDER = GameSpec(
    name="Plunder",
    game="plunder",
    task_spaces=PLUNDER_TASK_SPACES,
    max_episode_steps=4000,
    measure=measure_plunder,
    intervene=intervene_plunder,
    description="sink the target ships, spare the friendly ones, before the juice runs out; θ = (ships, penalty[, panels])",
    step_hook=PlunderJuicePenalty,
)
