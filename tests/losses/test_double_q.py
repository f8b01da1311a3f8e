"""Double Q-learning's update on hand-built tables, its coin fixed: the table the coin picks moves to
``r + gamma * Q_other(s', argmax_a Q_picked(s', a))``, the other table does not move."""

import pytest
import torch

from pipeline.losses.q_learning import TabularTDLoss
from pipeline.modules.qtable import q_value_module
from tests.losses.test_q_learning import batch

GAMMA, ALPHA = 0.9, 0.5
# s' = 1: table A's argmax is action 0, table B's is action 1, their mean's is action 1 and its max (5) is A's
A1, B1 = [5.0, 1.0, 0.0], [2.0, 4.5, 3.0]


def tables():
    q = q_value_module(3, 3, num_tables=2)
    with torch.no_grad():
        q.module.tables[0, 1] = torch.tensor(A1)
        q.module.tables[1, 1] = torch.tensor(B1)
        q.module.tables[0, 0] = torch.tensor([0.25, -1.0, 0.5])
        q.module.tables[1, 0] = torch.tensor([1.5, 0.75, -0.5])
    return q


def coins(seed: int, n: int) -> torch.Tensor:
    """The loss's coin for ``n`` transitions from ``seed``: True updates table A (index 0), as the loss draws it."""
    return torch.rand(n, generator=torch.Generator().manual_seed(seed)) < 0.5


def update(q, seed, data):
    loss = TabularTDLoss(q, gamma=GAMMA, rule="double_q", seed=seed)
    opt = torch.optim.SGD(q.parameters(), lr=ALPHA)
    opt.zero_grad()
    loss(data)["loss_td"].backward()
    opt.step()


def seed_whose_first_coin_is(value: bool) -> int:
    return next(seed for seed in range(100) if bool(coins(seed, 1)[0]) == value)


@pytest.mark.parametrize("picked", [0, 1], ids=["coin picks A", "coin picks B"])
def test_the_picked_table_moves_to_the_other_tables_value_at_its_own_argmax(picked):
    seed = seed_whose_first_coin_is(picked == 0)
    q = tables()
    before = q.module.tables.detach().clone()
    r, s, a = 1.0, 0, 2
    update(q, seed, batch([s], [a], [r], [1], [False]))
    after = q.module.tables.detach()
    own, other = before[picked], before[1 - picked]
    best = int(own[1].argmax())  # A: action 0, B: action 1
    assert best == (0 if picked == 0 else 1)
    target = r + GAMMA * other[1, best].item()  # A: 1 + 0.9 * 2.0, B: 1 + 0.9 * 1.0
    expected = own[s, a].item() + ALPHA * (target - own[s, a].item())
    assert after[picked, s, a].item() == pytest.approx(expected, abs=1e-6)
    # neither plain Q-learning on the picked table (max 5 or 4.5) nor on the mean would give that target
    for wrong in (own[1].max().item(), other[1].max().item(), before.mean(0)[1].max().item()):
        assert (
            abs(after[picked, s, a].item() - (own[s, a].item() + ALPHA * (r + GAMMA * wrong - own[s, a].item()))) > 0.1
        )
    # the rest of the picked table and the whole other table are unchanged
    mask = torch.ones_like(before, dtype=torch.bool)
    mask[picked, s, a] = False
    assert torch.equal(after[mask], before[mask])
    assert torch.equal(after[1 - picked], before[1 - picked])


def test_a_batch_updates_each_transitions_own_table_and_a_terminal_step_does_not_bootstrap():
    seed = next(s for s in range(100) if coins(s, 4).tolist().count(True) == 2)  # two for A, two for B
    pick = coins(seed, 4)
    q = tables()
    before = q.module.tables.detach().clone()
    s, a, r = [0, 0, 2, 2], [0, 1, 0, 1], [1.0, -2.0, 0.5, 3.0]
    term = [False, False, False, True]
    update(q, seed, batch(s, a, r, [1, 1, 1, 1], term))
    after = q.module.tables.detach()
    expected = before.clone()
    for k in range(4):
        upd = 0 if pick[k] else 1
        best = int(before[upd, 1].argmax())
        target = r[k] + (0.0 if term[k] else GAMMA * before[1 - upd, 1, best].item())
        expected[upd, s[k], a[k]] += ALPHA * (target - before[upd, s[k], a[k]])
    assert torch.allclose(after, expected, atol=1e-6)
    assert not torch.equal(after[0], before[0]) and not torch.equal(after[1], before[1])  # both tables moved
