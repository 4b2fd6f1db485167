"""The reference learner's networks as TorchRL actor / critic modules.

* :class:`Agent` — what :func:`build_policy` returns: the stochastic ``policy``
  (a :class:`~torchrl.modules.ProbabilisticActor`), the ``value`` critic, the env ``primers``
  a recurrent agent needs, and ``modules`` (one ``nn.Module`` holding every parameter, for the
  optimizer and ``state_dict``).
* :func:`build_policy` — build the network of a preset (``multiroom``, ``procgen``,
  ``bipedal``, ``mlp``) for given TorchRL observation / action specs. This is the function
  ``curate-eval`` uses to rebuild an agent from a checkpoint::

      agent = build_policy("multiroom", env.observation_spec, env.action_spec)
      agent.modules.load_state_dict(load_checkpoint(run_dir)["model"]["agent"])

* :class:`MultiRoomEncoder`, :class:`ImpalaTrunk`, :class:`GaussianPolicyNet` — the
  ``nn.Module`` bodies.

Key names are TorchRL's defaults: the policy reads observation keys and writes ``logits`` (or
``loc``/``scale``), ``action`` and its log-prob; the critic writes ``state_value``. The
MultiRoom agent's LSTM is a :class:`~agents_torchrl.recurrent.GroupedLSTMModule` (TorchRL's
``LSTMModule`` with a faster replay; keys ``recurrent_state_h`` / ``recurrent_state_c``) that resets its state where ``is_init`` is set, so the env must carry
:class:`~torchrl.envs.InitTracker` and the primers of :attr:`Agent.primers`. Run the policy or
critic on ``[env, time]`` batches inside ``torchrl.modules.set_recurrent_mode(True)`` to
replay whole sequences (training); outside it they step one frame at a time (collection).

Example:
    >>> from torchrl.data import Categorical, Composite, UnboundedDiscrete
    >>> import torch
    >>> obs_spec = Composite(image=UnboundedDiscrete((7, 7, 3), dtype=torch.uint8),
    ...                      direction=Categorical(4, shape=()))
    >>> agent = build_policy("multiroom", obs_spec, Categorical(7, shape=()))
    >>> agent.recurrent, sum(p.numel() for p in agent.modules.parameters()) > 0
    (True, True)
"""

from __future__ import annotations

import agents_torchrl.torch_stack  # noqa: F401  (first: names the torchrl extra if it is missing)

import math
from dataclasses import dataclass, field

import gymnasium as gym
import torch
from tensordict.nn import TensorDictModule, TensorDictSequential
from torch import nn
from torch.nn import functional as F
from torchrl.data import Composite, TensorSpec
from torchrl.envs.transforms import Transform
from torchrl.modules import IndependentNormal, ProbabilisticActor
from torchrl.modules.utils import get_primers_from_module

from curriculum_envs.errors import UnknownNameError

from agents_torchrl.presets import Preset, get_preset
from agents_torchrl.recurrent import GroupedLSTMModule

__all__ = [
    "Agent",
    "build_policy",
    "check_env_fits",
    "describe_space",
    "model_names",
    "MultiRoomEncoder",
    "ImpalaTrunk",
    "GaussianPolicyNet",
    "MULTIROOM_HIDDEN",
]

MULTIROOM_HIDDEN = 256
"""LSTM width of the MultiRoom agent."""


@dataclass
class Agent:
    """A built network: ``policy`` acts, ``value`` criticizes, ``modules`` holds the parameters.

    ``primers`` are :class:`~torchrl.envs.TensorDictPrimer` transforms the env needs so that
    recurrent states exist in its tensordicts (empty for feed-forward agents).

    ``loss_value`` (optional) is the critic the PPO loss uses when actor and critic share a
    trunk: only the value head, reading the ``features`` the policy has just computed in the same
    loss call, so the shared encoder / LSTM runs once per minibatch instead of twice. It has the
    same parameters and gradients as ``value`` (tested); ``value`` itself stays complete (GAE,
    evaluation).
    """

    preset: str
    policy: ProbabilisticActor
    value: TensorDictModule | TensorDictSequential
    modules: nn.ModuleDict
    recurrent: bool
    observation_keys: tuple[str, ...]
    primers: list[Transform] = field(default_factory=list)
    loss_value: TensorDictModule | None = None

    def num_parameters(self) -> int:
        """Number of trainable and frozen parameters of the actor and critic together."""
        return sum(p.numel() for p in self.modules.parameters())

    def acting_policy(self) -> TensorDictSequential:
        """The policy followed by the critic, for collection: each step also records ``state_value``.

        With a shared trunk the critic is only the value head on the features the policy has just
        computed, so the value costs one small layer per step; GAE then uses these values instead
        of replaying the critic over the whole batch (:meth:`agents_torchrl.ppo.PPOUpdater.compute_advantages`).
        """
        critic = self.loss_value if self.loss_value is not None else self.value
        return TensorDictSequential(self.policy, critic)


# ---------------------------------------------------------------------------------------------
# bodies


def _orthogonal(layer: nn.Linear | nn.Conv2d, gain: float) -> nn.Module:
    nn.init.orthogonal_(layer.weight, gain=gain)
    if layer.bias is not None:
        nn.init.zeros_(layer.bias)
    return layer


class MultiRoomEncoder(nn.Module):
    """DCD's MiniGrid encoder: image/10 → conv 3×3 (3→16, valid) → flatten → ReLU ‖ one-hot(dir) → Linear(4→5).

    The image is minigrid's 7×7×3 encoding (object, colour, state indices ≤ 10), hence /10 (DCD's
    ``scale=10``). The convolution starts Xavier-uniform with zero bias, as DCD's ``apply_init_``.
    """

    def __init__(self, image_shape: tuple[int, int, int] = (7, 7, 3), num_directions: int = 4) -> None:
        super().__init__()
        height, width, channels = image_shape
        self.image_shape = tuple(image_shape)
        self.num_directions = num_directions
        self.conv = nn.Conv2d(channels, 16, kernel_size=3)
        nn.init.xavier_uniform_(self.conv.weight)
        nn.init.zeros_(self.conv.bias)
        self.direction_fc = nn.Linear(num_directions, 5)
        self.out_features = 16 * (height - 2) * (width - 2) + 5

    def forward(self, image: torch.Tensor, direction: torch.Tensor) -> torch.Tensor:
        batch = image.shape[:-3]
        x = image.reshape(-1, *self.image_shape).to(torch.float32).div(10.0).permute(0, 3, 1, 2)
        x = F.relu(self.conv(x).flatten(1))
        d = F.one_hot(direction.reshape(-1).long(), self.num_directions).to(torch.float32)
        d = self.direction_fc(d)
        return torch.cat([x, d], dim=-1).reshape(*batch, self.out_features)


class _ResidualBlock(nn.Module):
    def __init__(self, channels: int) -> None:
        super().__init__()
        self.conv0 = nn.Conv2d(channels, channels, 3, padding=1)
        self.conv1 = nn.Conv2d(channels, channels, 3, padding=1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x + self.conv1(F.relu(self.conv0(F.relu(x))))


class ImpalaTrunk(nn.Module):
    """IMPALA-CNN (Espeholt et al., 2018; Procgen's baseline): 3 stages of conv → max-pool → 2 residual blocks.

    Input ``[..., H, W, C]`` uint8 pixels (scaled by 1/255); output ``[..., 256]`` after
    ReLU → Linear → ReLU.
    """

    def __init__(
        self, image_shape: tuple[int, int, int] = (64, 64, 3), channels: tuple[int, ...] = (16, 32, 32)
    ) -> None:
        super().__init__()
        height, width, in_channels = image_shape
        self.image_shape = tuple(image_shape)
        stages: list[nn.Module] = []
        for out_channels in channels:
            stages += [
                nn.Conv2d(in_channels, out_channels, 3, padding=1),
                nn.MaxPool2d(3, stride=2, padding=1),
                _ResidualBlock(out_channels),
                _ResidualBlock(out_channels),
            ]
            in_channels = out_channels
            height, width = (height + 1) // 2, (width + 1) // 2
        self.stages = nn.Sequential(*stages)
        self.fc = nn.Linear(in_channels * height * width, 256)
        self.out_features = 256

    def forward(self, pixels: torch.Tensor) -> torch.Tensor:
        batch = pixels.shape[:-3]
        x = pixels.reshape(-1, *self.image_shape).to(torch.float32).div(255.0).permute(0, 3, 1, 2)
        x = self.stages(x)
        x = F.relu(self.fc(F.relu(x).flatten(1)))
        return x.reshape(*batch, self.out_features)


class GaussianPolicyNet(nn.Module):
    """Tanh MLP → mean, with a state-independent log-std parameter (initialized at 0, i.e. std 1)."""

    def __init__(self, obs_dim: int, action_dim: int, hidden: tuple[int, ...] = (64, 64)) -> None:
        super().__init__()
        self.mlp = _tanh_mlp(obs_dim, action_dim, hidden, out_gain=0.01)
        self.log_std = nn.Parameter(torch.zeros(action_dim))

    def forward(self, observation: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        loc = self.mlp(observation.to(torch.float32))
        return loc, self.log_std.exp().expand_as(loc)


def _tanh_mlp(in_features: int, out_features: int, hidden: tuple[int, ...], out_gain: float) -> nn.Sequential:
    layers: list[nn.Module] = []
    for width in hidden:
        layers += [_orthogonal(nn.Linear(in_features, width), math.sqrt(2)), nn.Tanh()]
        in_features = width
    layers.append(_orthogonal(nn.Linear(in_features, out_features), out_gain))
    return nn.Sequential(*layers)


# ---------------------------------------------------------------------------------------------
# spec helpers


def _leaf_shape(spec: TensorSpec, ndim: int) -> tuple[int, ...]:
    """The per-env shape of a (possibly batched) spec: its last ``ndim`` dims."""
    return tuple(spec.shape[len(spec.shape) - ndim :]) if ndim else ()


def _single_observation_key(observation_spec: Composite, what: str) -> str:
    keys = [k for k in observation_spec.keys(True, True) if isinstance(k, str)]
    keys = [k for k in keys if k not in ("is_init",) and not k.startswith("recurrent_state")]
    for preferred in ("pixels", "observation", "image", "rgb"):
        if preferred in keys:
            return preferred
    if len(keys) == 1:
        return keys[0]
    raise ValueError(f"the {what} network needs one observation entry; the spec has {keys}")


def _num_actions(action_spec: TensorSpec) -> int:
    space = getattr(action_spec, "space", None)
    n = getattr(space, "n", None)
    if n is None:
        raise ValueError(f"expected a discrete (Categorical) action spec, got {type(action_spec).__name__}")
    return int(n)


# ---------------------------------------------------------------------------------------------
# builders


def _build_multiroom(observation_spec: Composite, action_spec: TensorSpec, recurrent_backend: str = "pad") -> Agent:
    for key in ("image", "direction"):
        if key not in observation_spec.keys():
            raise ValueError(
                f"the multiroom network needs observation entries 'image' and 'direction'; spec has {list(observation_spec.keys())}"
            )
    image_shape = _leaf_shape(observation_spec["image"], 3)
    num_directions = int(getattr(observation_spec["direction"].space, "n", 4))
    num_actions = _num_actions(action_spec)

    encoder = TensorDictModule(
        MultiRoomEncoder(image_shape, num_directions), in_keys=["image", "direction"], out_keys=["embedding"]
    )
    lstm = GroupedLSTMModule(
        input_size=encoder.module.out_features,
        hidden_size=MULTIROOM_HIDDEN,
        in_key="embedding",
        out_key="features",
        recurrent_backend=recurrent_backend,
    )
    # DCD's initialization: orthogonal LSTM weights with zero biases; heads Linear(256→32)
    # (orthogonal, gain √2) → Tanh → Linear(32→out) (gain 0.01 for the logits, 1 for the value).
    for name, param in lstm.lstm.named_parameters():
        nn.init.zeros_(param) if "bias" in name else nn.init.orthogonal_(param)
    actor_head = nn.Sequential(
        _orthogonal(nn.Linear(MULTIROOM_HIDDEN, 32), math.sqrt(2)),
        nn.Tanh(),
        _orthogonal(nn.Linear(32, num_actions), 0.01),
    )
    critic_head = nn.Sequential(
        _orthogonal(nn.Linear(MULTIROOM_HIDDEN, 32), math.sqrt(2)), nn.Tanh(), _orthogonal(nn.Linear(32, 1), 1.0)
    )
    policy = ProbabilisticActor(
        TensorDictSequential(encoder, lstm, TensorDictModule(actor_head, in_keys=["features"], out_keys=["logits"])),
        in_keys=["logits"],
        out_keys=["action"],
        spec=action_spec,
        distribution_class=torch.distributions.Categorical,
        return_log_prob=True,
    )
    # The critic shares the encoder and LSTM (one recurrent state per env, as in DCD).
    value = TensorDictSequential(
        encoder, lstm, TensorDictModule(critic_head, in_keys=["features"], out_keys=["state_value"])
    )
    modules = nn.ModuleDict({"encoder": encoder, "lstm": lstm, "actor_head": actor_head, "critic_head": critic_head})
    return Agent(
        preset="multiroom",
        policy=policy,
        value=value,
        modules=modules,
        recurrent=True,
        observation_keys=("image", "direction"),
        primers=[lstm.make_tensordict_primer()],
        loss_value=TensorDictModule(critic_head, in_keys=["features"], out_keys=["state_value"]),
    )


def _build_procgen(observation_spec: Composite, action_spec: TensorSpec) -> Agent:
    key = _single_observation_key(observation_spec, "procgen")
    image_shape = _leaf_shape(observation_spec[key], 3)
    num_actions = _num_actions(action_spec)
    trunk = TensorDictModule(ImpalaTrunk(image_shape), in_keys=[key], out_keys=["features"])
    actor_head = _orthogonal(nn.Linear(256, num_actions), 0.01)
    critic_head = _orthogonal(nn.Linear(256, 1), 1.0)
    policy = ProbabilisticActor(
        TensorDictSequential(trunk, TensorDictModule(actor_head, in_keys=["features"], out_keys=["logits"])),
        in_keys=["logits"],
        out_keys=["action"],
        spec=action_spec,
        distribution_class=torch.distributions.Categorical,
        return_log_prob=True,
    )
    value = TensorDictSequential(trunk, TensorDictModule(critic_head, in_keys=["features"], out_keys=["state_value"]))
    modules = nn.ModuleDict({"trunk": trunk, "actor_head": actor_head, "critic_head": critic_head})
    return Agent("procgen", policy, value, modules, recurrent=False, observation_keys=(key,))


class _FloatInput(nn.Module):
    """``net`` on float32 input (an env's Box may be float64 or integer)."""

    def __init__(self, net: nn.Module) -> None:
        super().__init__()
        self.net = net

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        return self.net(observation.to(torch.float32))


def _build_bipedal(observation_spec: Composite, action_spec: TensorSpec) -> Agent:
    key = _single_observation_key(observation_spec, "bipedal")
    obs_dim = int(observation_spec[key].shape[-1])
    action_dim = int(action_spec.shape[-1])
    actor_net = GaussianPolicyNet(obs_dim, action_dim)
    critic_net = _tanh_mlp(obs_dim, 1, (64, 64), out_gain=1.0)
    policy = ProbabilisticActor(
        TensorDictModule(actor_net, in_keys=[key], out_keys=["loc", "scale"]),
        in_keys=["loc", "scale"],
        out_keys=["action"],
        spec=action_spec,
        distribution_class=IndependentNormal,
        return_log_prob=True,
    )
    value = TensorDictModule(_FloatInput(critic_net), in_keys=[key], out_keys=["state_value"])
    modules = nn.ModuleDict({"actor": actor_net, "critic": critic_net})
    return Agent("bipedal", policy, value, modules, recurrent=False, observation_keys=(key,))


def _build_mlp(observation_spec: Composite, action_spec: TensorSpec) -> Agent:
    """Flat observations: the bipedal Gaussian MLPs for Box actions, a categorical twin for Discrete ones."""
    if getattr(getattr(action_spec, "space", None), "n", None) is None:
        agent = _build_bipedal(observation_spec, action_spec)
        agent.preset = "mlp"
        return agent
    key = _single_observation_key(observation_spec, "mlp")
    obs_dim = int(observation_spec[key].shape[-1])
    actor_net = _FloatInput(_tanh_mlp(obs_dim, _num_actions(action_spec), (64, 64), out_gain=0.01))
    critic_net = _FloatInput(_tanh_mlp(obs_dim, 1, (64, 64), out_gain=1.0))
    policy = ProbabilisticActor(
        TensorDictModule(actor_net, in_keys=[key], out_keys=["logits"]),
        in_keys=["logits"],
        out_keys=["action"],
        spec=action_spec,
        distribution_class=torch.distributions.Categorical,
        return_log_prob=True,
    )
    value = TensorDictModule(critic_net, in_keys=[key], out_keys=["state_value"])
    modules = nn.ModuleDict({"actor": actor_net, "critic": critic_net})
    return Agent("mlp", policy, value, modules, recurrent=False, observation_keys=(key,))


_BUILDERS = {"multiroom": _build_multiroom, "procgen": _build_procgen, "bipedal": _build_bipedal, "mlp": _build_mlp}


def model_names() -> list[str]:
    """The names :func:`build_policy` accepts, sorted."""
    return sorted(_BUILDERS)


def build_policy(
    preset: str | Preset,
    observation_spec: Composite,
    action_spec: TensorSpec,
    *,
    device: torch.device | str | None = None,
) -> Agent:
    """Build the network of ``preset`` for an env with these TorchRL specs.

    Specs may be batched (a vector env's ``[num_envs, ...]`` specs) or not: only trailing
    dims are read. The parameters are freshly initialized; load a checkpoint's
    ``model["agent"]`` into ``agent.modules`` to restore a trained agent.
    """
    model = get_preset(preset).model if not isinstance(preset, str) or preset not in _BUILDERS else preset
    if model not in _BUILDERS:
        raise UnknownNameError(f"unknown model {model!r}; known models: {', '.join(model_names())}")
    agent = _BUILDERS[model](observation_spec, action_spec)
    if device is not None:
        agent.modules.to(device)
        agent.policy.to(device)
        agent.value.to(device)
    if agent.recurrent and not agent.primers:
        agent.primers = [get_primers_from_module(agent.policy)]
    return agent


# ---------------------------------------------------------------------------------------------
# which envs a network fits

PRESET_REQUIREMENTS = {
    "multiroom": "Dict observations with 'image' (H×W×C Box) and 'direction' (Discrete) entries, Discrete actions "
    "(MiniGrid MultiRoom)",
    "procgen": "one image observation (H×W×C Box), Discrete actions (the Procgen games)",
    "bipedal": "one flat vector observation (1-D Box), continuous Box actions (BipedalWalker, Pendulum)",
    "mlp": "one flat vector observation (1-D Box), Discrete or 1-D Box actions (your own env, e.g. CartPole)",
}
"""What each model needs of an env's spaces, in the words error messages and the README use."""


def describe_space(space: gym.Space) -> str:
    """A short, readable form of a Gymnasium space (no per-element bounds): ``Box((24,), float32)``."""
    if isinstance(space, gym.spaces.Box):
        return f"Box({space.shape}, {space.dtype})"
    if isinstance(space, gym.spaces.Discrete):
        return f"Discrete({int(space.n)})"
    if isinstance(space, gym.spaces.Dict):
        return "Dict(" + ", ".join(f"{key!r}: {describe_space(sub)}" for key, sub in space.spaces.items()) + ")"
    text = repr(space)
    return text if len(text) <= 80 else text[:77] + "..."


def _fits(model: str, observation: gym.Space, action: gym.Space) -> bool:
    spaces = gym.spaces
    discrete = isinstance(action, spaces.Discrete)
    entries = list(observation.spaces.values()) if isinstance(observation, spaces.Dict) else [observation]
    boxes = [s for s in entries if isinstance(s, spaces.Box)]
    if model == "multiroom":
        return (
            discrete
            and isinstance(observation, spaces.Dict)
            and isinstance(observation.spaces.get("image"), spaces.Box)
            and len(observation["image"].shape) == 3
            and isinstance(observation.spaces.get("direction"), spaces.Discrete)
        )
    if model == "procgen":
        return discrete and len(entries) == 1 and len(boxes) == 1 and len(boxes[0].shape) == 3
    flat = len(entries) == 1 and len(boxes) == 1 and len(boxes[0].shape) == 1
    continuous = isinstance(action, spaces.Box) and len(action.shape) == 1
    if model == "bipedal":
        return flat and continuous
    if model == "mlp":
        return flat and (continuous or discrete)
    return True  # a model this check does not know: let its builder judge


def check_env_fits(preset: str | Preset, observation_space: gym.Space, action_space: gym.Space, env_id: str) -> None:
    """Raise a ValueError when ``preset``'s network cannot play an env with these (single-env)
    Gymnasium spaces, naming the env's spaces, what the preset needs and which presets fit.

    Without it a mismatch failed deep inside the env or the network: the ``bipedal`` Gaussian
    policy on CartPole's Discrete(2) actions ended in ``AssertionError: array([...]) invalid``
    from CartPole's ``step``.
    """
    preset = get_preset(preset)
    if _fits(preset.model, observation_space, action_space):
        return
    fitting = [name for name in sorted(PRESET_REQUIREMENTS) if _fits(name, observation_space, action_space)]
    advice = f"preset(s) that fit: {', '.join(fitting)} (--preset)" if fitting else "no built-in preset fits it"
    supported = "; ".join(f"{name}: {needs}" for name, needs in sorted(PRESET_REQUIREMENTS.items()))
    raise ValueError(
        f"preset {preset.name!r} does not fit env {env_id!r}: the env has observations "
        f"{describe_space(observation_space)} and actions {describe_space(action_space)}, but the {preset.name} "
        f"network needs {PRESET_REQUIREMENTS.get(preset.model, '?')}; {advice}. Presets: {supported}"
    )
