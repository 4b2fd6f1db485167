"""Per-episode learner scores for replay-based teachers (Robust PLR, ACCEL).

* :func:`step_scores` — the per-step score of an advantage estimate Â_t:
  ``"positive_value_loss"`` → max(Â_t, 0) (MultiRoom, BipedalWalker), ``"l1_value_loss"`` →
  |Â_t| (Procgen). Pure function.
* :class:`EpisodeScores` — sums step scores per episode across PPO batches and hands out the
  mean of every episode that finished, ready for ``env.report_scores(episode_ids, scores)``.

Why across batches: an episode often starts in one rollout and ends in the next; its score is
the mean over all of its steps, and GAE of the earlier steps was computed with the earlier
batch. Episodes are keyed by the wrappers' ``info["episode_id"]`` (recorded in every frame of
the batch); a finished episode is one whose frame has ``("next", "done")`` set. Scores live in
the reward scale PPO trained on (normalized rewards where the preset normalizes returns):
PLR only ranks them.

Example:
    >>> import numpy as np
    >>> scores = EpisodeScores("positive_value_loss")
    >>> scores.add(np.array([[0, 0, 1]]), np.array([[1.0, -3.0, 2.0]]), np.array([[False, False, False]]))
    ([], [])
    >>> scores.add(np.array([[1, 1]]), np.array([[0.0, 4.0]]), np.array([[False, True]]))
    ([1], [2.0])
    >>> sorted(scores.open_episodes)
    [0]
"""

from __future__ import annotations

from typing import Literal

import numpy as np

__all__ = ["SCORE_FUNCTIONS", "ScoreFunction", "step_scores", "EpisodeScores"]

ScoreFunction = Literal["positive_value_loss", "l1_value_loss"]
SCORE_FUNCTIONS: tuple[str, ...] = ("positive_value_loss", "l1_value_loss")
"""The scores this learner can report (Robust PLR's names)."""


def step_scores(advantage: np.ndarray, score_function: str) -> np.ndarray:
    """Per-step score of GAE advantages: max(Â, 0) or |Â| (same shape as ``advantage``)."""
    advantage = np.asarray(advantage, dtype=np.float64)
    if score_function == "positive_value_loss":
        return np.maximum(advantage, 0.0)
    if score_function == "l1_value_loss":
        return np.abs(advantage)
    raise ValueError(f"score_function must be one of {SCORE_FUNCTIONS}, got {score_function!r}")


class EpisodeScores:
    """Running per-episode sums of step scores; :meth:`add` returns the finished episodes' means.

    Args:
        score_function: ``"positive_value_loss"`` or ``"l1_value_loss"``.
        max_open: episodes kept open at most (the oldest are dropped beyond it, e.g. after a
            reset that cut episodes short and never finished them).
    """

    def __init__(self, score_function: str, *, max_open: int = 65536) -> None:
        step_scores(np.zeros(1), score_function)  # validates the name
        self.score_function = score_function
        self.max_open = max_open
        self._sums: dict[int, float] = {}
        self._counts: dict[int, int] = {}

    @property
    def open_episodes(self) -> list[int]:
        """Ids of episodes with scored steps that have not finished yet."""
        return list(self._sums)

    def add(self, episode_ids: np.ndarray, advantages: np.ndarray, done: np.ndarray) -> tuple[list[int], list[float]]:
        """Add one batch (arrays of equal shape, e.g. ``[env, time]``); returns (ids, mean scores) of episodes that ended in it.

        Frames with a negative episode id (an env that does not number episodes) are ignored.
        """
        ids = np.asarray(episode_ids, dtype=np.int64).reshape(-1)
        values = step_scores(advantages, self.score_function).reshape(-1)
        finished_mask = np.asarray(done, dtype=bool).reshape(-1)
        if not ids.shape == values.shape == finished_mask.shape:
            raise ValueError(
                f"episode_ids, advantages and done must have the same size, got {ids.shape}, {values.shape}, "
                f"{finished_mask.shape}"
            )
        valid = ids >= 0
        unique, inverse = np.unique(ids[valid], return_inverse=True)
        sums = np.bincount(inverse, weights=values[valid], minlength=len(unique))
        counts = np.bincount(inverse, minlength=len(unique))
        for episode, total, count in zip(unique.tolist(), sums.tolist(), counts.tolist()):
            self._sums[episode] = self._sums.get(episode, 0.0) + total
            self._counts[episode] = self._counts.get(episode, 0) + count
        finished_ids: list[int] = []
        finished_scores: list[float] = []
        for episode in dict.fromkeys(ids[finished_mask & valid].tolist()):  # in order, each once
            total, count = self._sums.pop(episode), self._counts.pop(episode)
            finished_ids.append(int(episode))
            finished_scores.append(total / count)
        while len(self._sums) > self.max_open:
            oldest = next(iter(self._sums))
            del self._sums[oldest], self._counts[oldest]
        return finished_ids, finished_scores

    def clear(self) -> None:
        """Forget open episodes (the env was rebuilt, e.g. on resume: its episode ids restart)."""
        self._sums.clear()
        self._counts.clear()
