"""The grouped recurrent replay of the MultiRoom LSTM against TorchRL's packed one."""

from __future__ import annotations

import pytest

pytest.importorskip("torchrl")

import torch  # noqa: E402
from tensordict import TensorDict  # noqa: E402
from torchrl.modules import LSTMModule, set_recurrent_mode  # noqa: E402

from agents_torchrl.recurrent import GroupedLSTMModule, grouped_lstm  # noqa: E402


def _pair() -> tuple[LSTMModule, GroupedLSTMModule]:
    torch.manual_seed(0)
    kwargs = dict(input_size=6, hidden_size=5, in_key="x", out_key="y")
    packed, grouped = LSTMModule(**kwargs), GroupedLSTMModule(**kwargs)
    grouped.load_state_dict(packed.state_dict())
    return packed, grouped


def _rows(envs: int = 4, steps: int = 12) -> TensorDict:
    generator = torch.Generator().manual_seed(1)
    is_init = torch.rand(envs, steps, 1, generator=generator) < 0.2
    is_init[0] = False  # a row without an episode start
    is_init[1, 0] = True
    return TensorDict(
        {
            "x": torch.randn(envs, steps, 6, generator=generator),
            "is_init": is_init,
            "recurrent_state_h": torch.randn(envs, steps, 1, 5, generator=generator),
            "recurrent_state_c": torch.randn(envs, steps, 1, 5, generator=generator),
        },
        batch_size=[envs, steps],
    )


def test_grouped_replay_gives_the_packed_replays_outputs_and_gradients(monkeypatch):
    import agents_torchrl.recurrent as recurrent

    calls = []
    monkeypatch.setattr(recurrent, "grouped_lstm", lambda *a: calls.append(1) or grouped_lstm(*a))
    packed, grouped = _pair()
    rows = _rows()
    results = []
    for module in (packed, grouped):
        module.zero_grad()
        with set_recurrent_mode(True):
            out = module(rows.clone())
        (out["y"] * torch.linspace(-1, 1, 5)).sum().backward()
        results.append((out, [p.grad.clone() for p in module.parameters()]))
    (a, grads_a), (b, grads_b) = results
    for key in ("y", ("next", "recurrent_state_h"), ("next", "recurrent_state_c")):
        assert torch.allclose(a[key], b[key], atol=1e-6), key
    assert all(torch.allclose(ga, gb, atol=1e-5) for ga, gb in zip(grads_a, grads_b))
    assert any(g.abs().sum() > 0 for g in grads_b)
    assert calls  # the grouped path ran (the rows have episode starts inside them)


def test_grouped_lstm_matches_a_step_by_step_loop_with_final_states():
    torch.manual_seed(2)
    lstm = torch.nn.LSTM(3, 4, batch_first=True)
    lengths = torch.tensor([5, 2, 5, 1, 3])
    inputs = torch.randn(5, 5, 3)
    hidden = (torch.randn(1, 5, 4), torch.randn(1, 5, 4))
    y, (h, c) = grouped_lstm(lstm, inputs, lengths, hidden)
    for i, length in enumerate(lengths.tolist()):
        expected, (eh, ec) = lstm(inputs[i : i + 1, :length], (hidden[0][:, i : i + 1], hidden[1][:, i : i + 1]))
        assert torch.allclose(y[i, :length], expected[0], atol=1e-6)
        assert torch.count_nonzero(y[i, length:]) == 0
        assert torch.allclose(h[:, i], eh[:, 0], atol=1e-6) and torch.allclose(c[:, i], ec[:, 0], atol=1e-6)


def test_one_step_calls_take_the_parents_path():
    packed, grouped = _pair()
    step = _rows(envs=3, steps=1)[:, 0]
    a, b = packed(step.clone()), grouped(step.clone())
    assert torch.equal(a["y"], b["y"]) and torch.equal(a["next", "recurrent_state_c"], b["next", "recurrent_state_c"])
