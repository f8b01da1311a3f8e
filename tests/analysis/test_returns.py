import pytest
import torch
from torchrl.objectives.value.functional import reward2go

from pipeline.analysis.returns import discounted_returns


def test_lecture_worked_numbers():
    r, d = torch.ones(5), torch.tensor([0, 0, 0, 0, 1]).bool()
    assert discounted_returns(r, d, 0.9)[0].item() == pytest.approx(4.0951)
    assert discounted_returns(r, d, 0.99)[0].item() == pytest.approx(4.90099, abs=1e-5)
    assert discounted_returns(r, d, 0.0).tolist() == [1.0] * 5
    assert discounted_returns(r, d, 1.0).tolist() == [5.0, 4.0, 3.0, 2.0, 1.0]


def test_respects_episode_boundaries_and_batches():
    r = torch.tensor([[1.0, 2.0, 3.0, 4.0], [0.0, 0.0, 1.0, 1.0]])
    d = torch.tensor([[0, 1, 0, 1], [0, 0, 0, 1]]).bool()
    out = discounted_returns(r, d, 0.5)
    assert out[0].tolist() == [1 + 0.5 * 2, 2.0, 3 + 0.5 * 4, 4.0]
    assert out[1].tolist() == pytest.approx([0.25 + 0.125, 0.5 + 0.25, 1.5, 1.0])


def test_recursion_and_torchrl_reward2go_agree():
    torch.manual_seed(0)
    r = torch.rand(4, 50)
    d = torch.rand(4, 50) < 0.1
    d[:, -1] = True
    for gamma in (0.5, 0.9, 0.99, 1.0):
        out = discounted_returns(r, d, gamma)
        nxt = torch.cat([out[:, 1:], torch.zeros(4, 1)], 1)
        assert torch.allclose(out, r + gamma * (~d) * nxt, atol=1e-5)
        ref = reward2go(r.unsqueeze(-1), d.unsqueeze(-1), gamma).squeeze(-1)
        assert torch.allclose(out, ref, atol=1e-4)


def test_bad_input():
    with pytest.raises(ValueError, match=r"gamma must be in \[0, 1\], got 1.5"):
        discounted_returns(torch.ones(3), torch.zeros(3).bool(), 1.5)
    with pytest.raises(ValueError, match="same shape"):
        discounted_returns(torch.ones(3), torch.zeros(4).bool(), 0.9)
