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
  record and measured from it. For a step that may need correcting (:class:`PlunderJuicePenalty`
  finds them from the frames) the hook has the slot's state before the step and the state
  after, and reads the juice and targets_hit at their fixed offsets from the end (no decode): Procgen
  changes the juice in a step by −0.0015, −0.02 per shot, +0.1 per target, −0.1 per friendly
  ship, then ends the episode at ≤ 0 or clamps at 1, so the friendly kills k of the step are
  the rounded remainder. Where that is ambiguous (the juice was clamped at 1 after a target hit)
  or the step ended the episode (Procgen has reset the slot), the step is replayed in a scratch
  env from the kept state with juice 0.5 (far from the clamp and the end) to count k. If k > 0
  the step is replayed from the kept state with ``juice_left += (0.1 − 0.01·θ_2)·k`` and the
  result replaces the slot's step (:class:`~curriculum_envs.procgen_suite.hooks.ScratchStepper`):
  Procgen's step is deterministic given the state and the juice feeds only the clamp and the
  end check, so this is the modified game's step, including episodes the smaller penalty does
  not end. Cost: slots with θ_2 = 10 are skipped; the others are followed through the juice
  bar of their frames, and pay a state read only every few steps and a replay only on steps
  that destroy a friendly ship or end the episode (:class:`PlunderJuicePenalty`).
"""

from __future__ import annotations

import struct
from typing import Any

import numpy as np

from curriculum_envs.procgen_suite.codec import Entity, ProcgenState
from curriculum_envs.procgen_suite.games._common import int_space, record_task, recorded_task
from curriculum_envs.procgen_suite.hooks import ScratchStepper, StepHook, StepOutcome
from curriculum_envs.procgen_suite.levels import GameSpec

__all__ = [
    "PLUNDER",
    "PLUNDER_TASK_SPACES",
    "measure_plunder",
    "intervene_plunder",
    "friendly_kills",
    "with_juice",
    "juice_left",
    "juice_bar_runs",
    "PlunderJuicePenalty",
]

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
_BAR_COLOUR = np.array([66, 245, 135], dtype=np.uint8)  # plunder.cpp's juice_color
_BAR_PIXELS_PER_JUICE, _BAR_OFFSET, _BAR_MAX_RUN = 64.0, 0.3, 63
_BAR_SLACK = 1e-4  # float32 rounding of the juice and the drain
_KEEP_EVERY, _KEEP_EVERY_LOW, _LOW_JUICE = 24, 4, 0.45
"""Steps between the kept states of a slot; while the juice may be within a few kills of the
end (below 0.45) the episode may end on a kill at any step, so the kept state is fresher."""


def _axes(mode: str) -> list[tuple[str, int, int, str]]:
    axes = [
        ("ships", 1, 20, "number of target ships to destroy"),
        ("juice_penalty", 1, 10, "juice lost per friendly ship, in 0.01"),
    ]
    if mode == "hard":
        axes.append(("panels", 0, 3, "number of panels blocking the line of fire"))
    return axes


PLUNDER_TASK_SPACES = {
    mode: int_space("Plunder", mode, _axes(mode), max_episode_steps=4000) for mode in ("easy", "hard")
}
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


def juice_left(data: bytes) -> float:
    """A Plunder state's ``juice_left`` (a float at a fixed offset from the end of the bytes)."""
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
    juice = juice_left(after)
    targets = _targets_hit(after) - _targets_hit(before)
    if targets > 0 and juice >= 1.0 - 1e-6:
        return None
    # before + 0.1·targets − 0.0015 − 0.02·shot − 0.1·kills = after; the shot is 0.2 of a kill
    return max(int(round((juice_left(before) + _TARGET_GAIN * targets - _STEP_DRAIN - juice) / _VANILLA_PENALTY)), 0)


def _bar_bounds(runs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The juice interval [low, high] a juice bar of ``runs`` pixels shows (``runs`` = 63: full)."""
    low = np.clip((runs - _BAR_OFFSET) / _BAR_PIXELS_PER_JUICE - _BAR_SLACK, 0.0, 1.0)
    high = np.where(
        runs >= _BAR_MAX_RUN, 1.0, np.clip((runs + 1 - _BAR_OFFSET) / _BAR_PIXELS_PER_JUICE + _BAR_SLACK, 0.0, 1.0)
    )
    return low, high


def _bar_run(juice: np.ndarray) -> np.ndarray:
    """The juice bar's length in pixels (from x = 1 in row 1 of the 64×64 frame) for a juice."""
    return np.clip(np.floor(_BAR_PIXELS_PER_JUICE * np.asarray(juice) + _BAR_OFFSET), 0, _BAR_MAX_RUN).astype(np.int64)


def juice_bar_runs(frames: np.ndarray) -> np.ndarray:
    """The juice bar's length in pixels in each 64×64 frame of ``frames`` (K, 64, 64, 3).

    Plunder draws the juice as a bar on top of everything else, 64·juice pixels long from
    x = 0.8 in rows 0.8-2.4 without antialiasing: row 1 holds round(64·juice + 0.8) − 1 pixels of
    the bar colour from x = 1 on (measured exact on 48 000 frames, with and without
    ``paint_vel_info``), 63 for a juice of at least 0.98.
    """
    match = (frames[:, 1, 1:, :] == _BAR_COLOUR).all(axis=-1)
    return np.where(match.all(axis=1), _BAR_MAX_RUN, match.argmin(axis=1))


class PlunderJuicePenalty(StepHook):
    """θ_2 as Plunder's step hook: friendly ships cost 0.01·θ_2 juice (see the module docstring).

    Reading a slot's whole state costs more than stepping it (Procgen writes its three random
    generators as text), so the hook reads states only where a step may need correcting and
    otherwise follows each slot from what Procgen returns anyway:

    * the juice bar in the frame bounds the juice to 1/64; with the step's target hits (its
      reward) and the −0.0015 drain and −0.02 shot, a step that destroyed no friendly ship moves
      the bar by at most ~2 pixels, one that destroyed one by ~6 more. A step whose bar is
      inconsistent with no kill, and every ended episode that did not complete its level (the
      juice may have run out on a kill), take the exact route below; a kill hidden by the clamp
      at 1 needs no correction (the modified game clamps too).
    * the exact route needs the slot's state before the step: the hook keeps a recent state of
      each slot (the level's bytes, the result of the last correction, or a ``get_state`` every
      few steps, more often while the juice is low) and the actions played since, and replays
      them in a scratch env (Procgen's step is deterministic given the state). From that state
      it counts the kills and replays the corrected step exactly as the full-state rule does,
      so the two give identical steps (a test plays them side by side).
    """

    def __init__(self, num_slots: int, distribution_mode: str, **procgen_options: Any) -> None:
        super().__init__(num_slots, distribution_mode, **procgen_options)
        n = self.num_slots
        self.penalty = np.full(n, _VANILLA_PENALTY)
        self._kept: list[bytes | None] = [None] * n  # None: vanilla penalty, nothing to do
        self._played = np.zeros((n, _KEEP_EVERY), dtype=np.int32)  # actions since the kept state
        self._since = np.zeros(n, dtype=np.int64)
        self._low, self._high = np.ones(n), np.ones(n)  # the juice interval before the next step
        self._active = np.zeros(n, dtype=bool)
        self._stepper: ScratchStepper | None = None
        self.replays = 0  # steps replaced by the modified game's step
        self.exact_steps = 0  # steps that took the exact route
        self.state_reads = 0  # get_state calls on the env's slots

    def _scratch(self) -> ScratchStepper:
        if self._stepper is None:
            self._stepper = ScratchStepper("plunder", self.distribution_mode, **self.procgen_options)
        return self._stepper

    def start(self, slot: int, measured_task: np.ndarray, state: bytes) -> None:
        """A new episode in ``slot``: remember its penalty and, unless it is vanilla's, its start state."""
        theta_2 = int(measured_task[1])
        self.penalty[slot] = 0.01 * theta_2
        active = theta_2 != _VANILLA_THETA_2
        self._active[slot] = active
        self._kept[slot] = state if active else None
        self._since[slot] = 0
        if active:
            self._low[slot] = self._high[slot] = juice_left(state)

    def _kills_by_probe(self, before: bytes, action: int) -> int:
        probe = with_juice(before, _PROBE_JUICE)
        after, _, done, _ = self._scratch().step(probe, action)
        return 0 if done else (friendly_kills(probe, after) or 0)  # a probe that ends would end anyway

    def _exact_step(self, env: Any, slot: int, outcome: StepOutcome) -> bytes | None:
        """The full-state rule for one step: the state before it rebuilt from the kept state,
        kills counted, the step replaced if any. Returns the slot's state after the step if
        known (None: the episode ended)."""
        self.exact_steps += 1
        stepper = self._scratch()
        since = int(self._since[slot])
        before = self._kept[slot] if since == 0 else stepper.advance(self._kept[slot], self._played[slot, :since])
        action = int(outcome.actions[slot])
        after = None
        if outcome.done[slot]:  # Procgen has reset the slot: count on a replay
            kills = self._kills_by_probe(before, action)
        else:
            after = stepper.read(env, slot)
            self.state_reads += 1
            kills = friendly_kills(before, after)
            if kills is None:
                kills = self._kills_by_probe(before, action)
        if kills > 0:
            corrected = with_juice(before, juice_left(before) + (_VANILLA_PENALTY - self.penalty[slot]) * kills)
            after = stepper.replace_step(env, slot, corrected, action, outcome)
            self.replays += 1
        return None if outcome.done[slot] else after

    def after_step(self, env: Any, outcome: StepOutcome) -> None:
        slots = np.flatnonzero(self._active)
        if slots.size == 0:
            return
        runs = juice_bar_runs(outcome.obs[slots])
        targets = np.rint(outcome.reward[slots])
        # the bar a step without a friendly kill can show: −0.0015 drain, maybe −0.02 for a shot
        lowest = _bar_run(np.minimum(self._low[slots] + _TARGET_GAIN * targets - _STEP_DRAIN - _SHOT_COST, 1.0)) - 1
        highest = _bar_run(np.minimum(self._high[slots] + _TARGET_GAIN * targets - _STEP_DRAIN, 1.0)) + 1
        done, complete = outcome.done[slots], outcome.complete[slots]
        exact = (done & ~complete) | (~done & ((runs < lowest) | (runs > highest)))
        low, high = _bar_bounds(runs)
        self._low[slots], self._high[slots] = low, high
        for j in np.flatnonzero(exact | done):
            i = int(slots[j])
            after = self._exact_step(env, i, outcome) if exact[j] else None
            if outcome.done[i]:  # a finished slot gets start() next
                self._kept[i], self._active[i] = None, False
            elif after is not None:
                self._kept[i], self._since[i] = after, 0
                self._low[i] = self._high[i] = juice_left(after)
        # every other slot: one more action since its kept state; a fresh state now and then
        going = slots[~(exact | done)]
        self._played[going, self._since[going]] = outcome.actions[going]
        self._since[going] += 1
        due = going[self._since[going] >= np.where(self._high[going] < _LOW_JUICE, _KEEP_EVERY_LOW, _KEEP_EVERY)]
        for i in due:
            self._kept[i] = self._scratch().read(env, int(i))
            self._since[i] = 0
            self.state_reads += 1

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
