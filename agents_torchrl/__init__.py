"""agents_torchrl: the TorchRL PPO reference learner of curriculum-envs (Algorithm 1 of the CURATE paper).

Modules, one job each:

* :mod:`~agents_torchrl.presets` — Table 2's hyperparameters (``multiroom``, ``procgen``, ``bipedal``).
* :mod:`~agents_torchrl.models` — the networks as TorchRL actor / critic modules (:func:`build_policy`).
* :mod:`~agents_torchrl.envs` — the TorchRL training env, evaluation envs, the evaluator hook.
* :mod:`~agents_torchrl.ppo` — one PPO update (GAE, ClipPPOLoss, Adam, minibatches, gradient mask).
* :mod:`~agents_torchrl.scores` — per-episode learner scores for replay-based teachers.
* :mod:`~agents_torchrl.trainer` — the Algorithm 1 loop.
* :mod:`~agents_torchrl.run_dir` — the run directory's layout and its atomic reads and writes.
* :mod:`~agents_torchrl.checkpoint` — atomic, verified checkpoints (:func:`load_checkpoint`).
* :mod:`~agents_torchrl.config` / :mod:`~agents_torchrl.cli` — ``curate-train``.
* :mod:`~agents_torchrl.demo` — ``make demo``'s few-minute CPU training.
* :mod:`~agents_torchrl.plots`, :mod:`~agents_torchrl.evaluate` — ``curate-plot``, ``curate-eval``.
* :mod:`~agents_torchrl.torch_stack` — names the torchrl extra when torch / tensordict / torchrl are missing.

Importing the package is cheap: torch / torchrl load with the submodules that need them. It
does import the old ``gym`` when that is installed (the procgen extra brings it), with its
"unmaintained" notice removed: TorchRL imports procgen, procgen imports gym, and the notice is
not meant for users of this package (:mod:`curriculum_envs.quiet_imports`).
"""

from curriculum_envs.quiet_imports import silence_gym_notice as _silence_gym_notice

_silence_gym_notice()

__all__ = ["presets", "models", "envs", "ppo", "scores", "trainer", "run_dir", "checkpoint", "config", "cli", "demo"]
