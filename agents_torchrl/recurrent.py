"""The MultiRoom agent's LSTM with a faster recurrent replay for the PPO epochs.

In recurrent mode TorchRL's :class:`~torchrl.modules.LSTMModule` cuts every ``[batch, time]``
row at its episode starts (``is_init``) into trajectories, pads them to the row length and runs
``nn.LSTM`` on a ``PackedSequence``. On a CPU the packed path steps the cell time step by time
step with a shrinking batch; the fused kernel of an unpacked ``nn.LSTM`` call is about twice as
fast for the same work. :class:`GroupedLSTMModule` keeps TorchRL's splitting and its output
layout, and replaces only the packed call: trajectories of equal length run together, unpacked,
one ``nn.LSTM`` call per distinct length (at most the row length), so no step is padded and the
outputs and final states are those of the packed call (up to float rounding; tested).

``benchmarks/lstm_replay.py`` measures the two side by side.
"""

from __future__ import annotations

import agents_torchrl.torch_stack  # noqa: F401  (first: names the torchrl extra if it is missing)

import torch
from torch import nn
from torch.nn import functional as F
from torchrl.modules import LSTMModule

__all__ = ["GroupedLSTMModule", "grouped_lstm"]


def grouped_lstm(
    lstm: nn.LSTM, inputs: torch.Tensor, lengths: torch.Tensor, hidden: tuple[torch.Tensor, torch.Tensor]
) -> tuple[torch.Tensor, tuple[torch.Tensor, torch.Tensor]]:
    """``lstm`` over padded trajectories, as the packed call would run it.

    Args:
        inputs: ``[N, T, input]`` (batch first), trajectory ``i`` in its first ``lengths[i]`` steps.
        lengths: ``[N]`` lengths, 1 ≤ length ≤ T.
        hidden: initial ``(h, c)``, each ``[layers, N, hidden]``.

    Returns:
        ``y`` ``[N, T, hidden]`` (zeros after each trajectory's end) and the states after each
        trajectory's last step, ``(h, c)`` ``[layers, N, hidden]``.
    """
    steps = inputs.shape[1]
    lengths = lengths.detach().to(device="cpu", dtype=torch.long)
    order, pieces, finals_h, finals_c = [], [], [], []
    for length in torch.unique(lengths).tolist():
        rows = torch.nonzero(lengths == length).squeeze(1)
        rows_on_device = rows.to(inputs.device)
        y, (h, c) = lstm(
            inputs.index_select(0, rows_on_device)[:, :length],
            (hidden[0].index_select(1, rows_on_device), hidden[1].index_select(1, rows_on_device)),
        )
        pieces.append(F.pad(y, (0, 0, 0, steps - length)))
        finals_h.append(h)
        finals_c.append(c)
        order.append(rows)
    inverse = torch.argsort(torch.cat(order)).to(inputs.device)
    y = torch.cat(pieces).index_select(0, inverse)
    h = torch.cat(finals_h, 1).index_select(1, inverse)
    c = torch.cat(finals_c, 1).index_select(1, inverse)
    return y, (h, c)


def _at_trajectory_end(states: torch.Tensor, lengths: torch.Tensor, steps: int) -> torch.Tensor:
    """``[N, *F]`` → ``[N, steps, *F]``: zero but at step ``lengths[i] − 1`` (TorchRL's layout)."""
    padded = states.new_zeros(states.shape[0], steps, *states.shape[1:])
    index = (lengths.long() - 1).view(-1, 1, *([1] * (states.dim() - 1))).expand_as(states.unsqueeze(1))
    return padded.scatter(1, index.to(states.device), states.unsqueeze(1))


class GroupedLSTMModule(LSTMModule):
    """:class:`~torchrl.modules.LSTMModule` whose recurrent replay groups trajectories by length.

    Same keys, primers, parameters and state dict as the parent; one step at a time
    (collection, evaluation) and rows without an episode start inside them take the parent's
    path unchanged.
    """

    def _lstm(  # noqa: D401  (TorchRL's hook: drives self.lstm and shapes its outputs)
        self,
        input: torch.Tensor,
        batch: int,
        steps: int,
        device: torch.device,
        dtype: torch.dtype,
        hidden0_in: torch.Tensor | None = None,
        hidden1_in: torch.Tensor | None = None,
        splits: torch.Tensor | None = None,
        is_init: torch.Tensor | None = None,
        backend: str = "pad",
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        grouped = (
            splits is not None
            and is_init is None
            and isinstance(self.lstm, nn.LSTM)
            and hidden0_in is not None
            and hidden1_in is not None
        )
        if not grouped:
            return super()._lstm(
                input, batch, steps, device, dtype, hidden0_in, hidden1_in, splits, is_init=is_init, backend=backend
            )
        hidden = (
            hidden0_in[..., 0, :, :].transpose(-3, -2).contiguous(),
            hidden1_in[..., 0, :, :].transpose(-3, -2).contiguous(),
        )
        y, (h, c) = grouped_lstm(self.lstm, input, splits, hidden)
        return (
            y,
            _at_trajectory_end(h.transpose(0, 1), splits, steps),
            _at_trajectory_end(c.transpose(0, 1), splits, steps),
        )
