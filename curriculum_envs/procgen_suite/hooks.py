"""Per-step game rules applied after Procgen's own step (``GameSpec.step_hook``).

Some games of the suite change the game's *dynamics*, which no level edit can express:
Plunder's juice penalty θ_2 (plunder.cpp hard-codes ``juice_left -= 0.1`` per friendly ship) and
FruitBot-T's health system (App. E.2). Such a game declares ``step_hook`` in its
:class:`~curriculum_envs.procgen_suite.levels.GameSpec`: a factory
``step_hook(num_slots, distribution_mode, **procgen_options) -> StepHook``. Both the single env
(:class:`~curriculum_envs.procgen_suite.single.ParametricProcgenEnv`, one slot) and the native
vector env (:class:`~curriculum_envs.procgen_suite.vector.ProcgenCurriculumVectorEnv`, N slots)
build one hook per env and call it the same way; games without a hook run the plain path (one
``is None`` test per step).

* :class:`StepOutcome` — one step of every slot as the env is about to report it; the hook edits
  its arrays in place.
* :class:`StepHook` — the base class: ``start`` (a level was loaded into a slot), ``after_step``
  (correct the step), ``info`` (extra info keys), ``paint`` (draw into frames), ``close``.
* :class:`ScratchStepper` — a private ``num=1`` Procgen env that replays one slot's step from a
  given state and installs the result into the slot: Procgen's step is deterministic given the
  state (its random generator is part of it), so "the step the modified game would have taken"
  is a replay from a corrected state. One ``act`` of a vector env steps every slot, hence the
  separate env.

What a hook may do in ``after_step`` (the env applies it before terminal-reward mode, the
teacher's bookkeeping and the autoreset):

* edit ``reward`` (Procgen's dense reward), ``complete`` and ``obs`` of any slot;
* end an episode Procgen keeps running: set ``done[i] = ended_by_hook[i] = True`` (the env then
  reports ``terminated`` and starts the slot's next level by a seed jump, since Procgen did not
  reset the slot);
* replace a slot's step (:meth:`ScratchStepper.replace_step`): the slot's state, reward, done,
  complete and frame become the replay's, which may also *undo* an end Procgen reported.

Example (the hook of FruitBot-T):
    >>> import numpy as np
    >>> from curriculum_envs.procgen_suite.games.fruitbot_terminal import FruitBotHealth
    >>> hook = FruitBotHealth(2, "easy")
    >>> hook.start(0, np.zeros(3), b""); hook.start(1, np.zeros(3), b"")
    >>> out = StepOutcome.of(np.zeros(2, np.int32), np.array([-4.0, 1.0], np.float32), np.zeros(2, bool),
    ...                      np.zeros(2, bool), np.zeros((2, 64, 64, 3), np.uint8))
    >>> hook.after_step(None, out)
    >>> hook.info()["health"].tolist(), out.done.tolist()
    ([2, 3], [False, False])
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from curriculum_envs.procgen_suite.levels import MAX_STATE_SIZE, make_procgen_env

__all__ = ["StepOutcome", "StepHook", "ScratchStepper"]


@dataclass
class StepOutcome:
    """One step of N slots, editable in place by a :class:`StepHook`.

    Attributes:
        actions: (N,) int32, the actions just stepped.
        reward: (N,) float32, Procgen's dense reward of the step.
        done: (N,) bool, the slot's episode ended at this step.
        complete: (N,) bool, the ended episode completed its level (``prev_level_complete``).
        obs: (N, 64, 64, 3) uint8, the frames the env will return.
        ended_by_hook: (N,) bool, set together with ``done`` where the hook ended an episode
            Procgen is still running.
    """

    actions: np.ndarray
    reward: np.ndarray
    done: np.ndarray
    complete: np.ndarray
    obs: np.ndarray
    ended_by_hook: np.ndarray

    @classmethod
    def of(
        cls, actions: np.ndarray, reward: np.ndarray, done: np.ndarray, complete: np.ndarray, obs: np.ndarray
    ) -> "StepOutcome":
        """The outcome of a step before any hook acted: no episode ended by a hook yet."""
        return cls(actions, reward, done, complete, obs, np.zeros(done.shape[0], dtype=bool))

    def end(self, slot: int) -> None:
        """End ``slot``'s episode here although Procgen keeps running it."""
        self.done[slot] = True
        self.ended_by_hook[slot] = True


class StepHook:
    """A game rule applied after every Procgen step; the base class does nothing.

    One hook serves all slots of one env (``num_slots`` = 1 for the single env). The env calls:

    * ``start(slot, measured_task, state)`` whenever a level is loaded into ``slot`` (``state``:
      the exact bytes loaded, so a hook can replay from them);
    * ``after_step(env, outcome)`` after every step, with the Procgen env that stepped the slots;
    * ``info()`` for extra info keys (arrays of shape (N, ...), current values), merged into
      the env's infos (and ``final_info``) every step and reset;
    * ``paint(frames, slots)`` on the returned observations and render frames: ``frames`` is a
      (K, H, W, 3) uint8 array (64×64 observations or 512×512 renders) of slots ``slots``
      (int array of K); edit it in place (one call per step for all slots, so vectorize);
    * ``close()`` when the env closes.
    """

    def __init__(self, num_slots: int, distribution_mode: str, **procgen_options: Any) -> None:
        self.num_slots = int(num_slots)
        self.distribution_mode = distribution_mode
        self.procgen_options = dict(procgen_options)  # the env's options, for a scratch env

    def start(self, slot: int, measured_task: np.ndarray, state: bytes) -> None:
        """Called when a slot starts an episode (its measured θ and start state); default: nothing."""
        pass

    def after_step(self, env: Any, outcome: StepOutcome) -> None:
        """Called after every Procgen step; may correct ``outcome`` in place. Default: nothing."""
        pass

    def info(self) -> dict[str, np.ndarray]:
        """Extra per-slot info entries for the step; default: none."""
        return {}

    def paint(self, frames: np.ndarray, slots: np.ndarray) -> None:
        """Draw on the frames of ``slots`` in place; default: nothing."""
        pass

    def close(self) -> None:
        """Release what the hook holds; default: nothing."""
        pass


class ScratchStepper:
    """Replays one slot's step from a chosen state in a private ``num=1`` env of the game.

    ``replace_step(env, slot, state, action, outcome)`` loads ``state`` into the scratch env,
    steps it with ``action``, copies the resulting state into ``env``'s slot (one single-index
    ``set_state``, which also renders the slot's frame) and writes the replay's reward, done,
    complete flag and frame into ``outcome``. ``step(state, action)`` only replays and returns
    (state after, reward, done, complete). The states are not validated: a hook replays states
    Procgen itself produced, with fields Procgen does not check changed (e.g. a float).
    """

    def __init__(self, game: str, distribution_mode: str, **procgen_options: Any) -> None:
        options = {"num_levels": 1, "start_level": 0, "num_threads": 0, **procgen_options}
        self.env = make_procgen_env(game, 1, distribution_mode, **options)
        self._ffi = self.env._ffi
        self._buffer = self._ffi.new(f"char[{MAX_STATE_SIZE}]")
        self._action = np.zeros(1, dtype=np.int32)
        self.replays = 0

    def read(self, env: Any, slot: int) -> bytes:
        """The state of ``slot`` of any Procgen env (reuses one 1 MiB buffer)."""
        n = env.call_c_func("get_state", int(slot), self._buffer, MAX_STATE_SIZE)
        return bytes(self._ffi.buffer(self._buffer, n))

    def step(self, state: bytes, action: int) -> tuple[bytes, float, bool, bool]:
        """Play ``action`` from ``state``: (next state, reward, done, level complete)."""
        self.env.call_c_func("set_state", 0, state, len(state))
        self._action[0] = int(action)
        self.env.act(self._action)
        rew, _, first = self.env.observe()
        complete = bool(self.env._info["prev_level_complete"][0])
        self.replays += 1
        return self.read(self.env, 0), float(rew[0]), bool(first[0]), complete

    def advance(self, state: bytes, actions: np.ndarray) -> bytes:
        """The state after playing ``actions`` (int32, any number) from ``state``: one
        ``set_state``, one ``act`` per action, one ``get_state``."""
        self.env.call_c_func("set_state", 0, state, len(state))
        for action in actions:
            self._action[0] = action
            self.env.act(self._action)
        self.replays += len(actions)
        return self.read(self.env, 0)

    def replace_step(self, env: Any, slot: int, state: bytes, action: int, outcome: StepOutcome) -> bytes:
        """Replay ``slot``'s step from ``state``, install the result; returns the state after."""
        after, reward, done, complete = self.step(state, action)
        env.call_c_func("set_state", int(slot), after, len(after))
        outcome.reward[slot] = reward
        outcome.done[slot] = done
        outcome.complete[slot] = complete
        outcome.ended_by_hook[slot] = False
        outcome.obs[slot] = env._ob["rgb"][slot]  # set_state rendered the slot's frame
        return after

    def close(self) -> None:
        """Close the scratch env."""
        self.env.close()
