"""The best model is the best: kept as a copy when its evaluation is the best so far, tested as itself, and the
early stop asks for every one of the last evaluations at the threshold."""

import pytest
import torch

from pipeline.algos import reinforce
from pipeline.algos.protocol import last_and_best_plays
from pipeline.algos.record import TrainingRecord
from pipeline.envs import make_env
from pipeline.modules.actor_critic import make_linear_actor


def _set_policy(actor, balance: bool) -> None:
    """In place: the lecture's heuristic (push toward theta + 0.5 theta_dot, 500 on every start) or always left."""
    linear = next(m for m in actor.modules() if isinstance(m, torch.nn.Linear))
    with torch.no_grad():
        linear.weight.zero_()
        linear.bias.zero_()
        if balance:
            linear.weight[1] = torch.tensor([0.0, 0.0, 100.0, 50.0])
            linear.weight[0] = -linear.weight[1]
        else:
            linear.bias[0] = 10.0


def test_the_best_evaluation_before_the_last_is_the_model_kept_and_tested():
    actor = make_linear_actor(make_env("CartPole-v1"))
    record = TrainingRecord(threshold=475.0, early_stop=3)
    _set_policy(actor, balance=True)
    record.add_eval(torch.tensor([500.0, 500.0]), actor)
    best = {k: v.clone() for k, v in actor.state_dict().items()}
    _set_policy(actor, balance=False)  # the weights change in place, as an optimiser step changes them
    record.add_eval(torch.tensor([9.0, 10.0]), actor)
    last = {k: v.clone() for k, v in actor.state_dict().items()}
    assert record.best_mean == 500.0 and record.evals[-1]["mean"] == 9.5
    # a copy, not the live tensors: the best state still holds the balancing weights
    assert all(torch.equal(record.best_state[k], best[k]) for k in best)
    assert not all(torch.equal(record.best_state[k], last[k]) for k in last)

    cfg = reinforce.Config(test_episodes=5)
    test_last, test_best, last_state = last_and_best_plays(cfg, actor, actor, record, torch.device("cpu"), None)
    assert test_best["mean"] == 500.0 and test_best["solved_plays"] == 5
    assert test_last["mean"] < 20 and test_last["solved_plays"] == 0
    # the model is left holding the last weights, which last_model.pt saves
    assert all(torch.equal(actor.state_dict()[k], last[k]) and torch.equal(last_state[k], last[k]) for k in last)


@pytest.mark.parametrize(
    "means,stops",
    [([500, 500, 500], True), ([500, 100, 500], False), ([100, 500, 500], False), ([480, 475, 476], True)],
)
def test_the_early_stop_needs_every_one_of_the_last_evaluations_at_the_threshold(means, stops):
    record = TrainingRecord(threshold=475.0, early_stop=3)
    model = torch.nn.Linear(1, 1)
    for mean in means:
        record.add_eval(torch.tensor([float(mean)]), model)
    assert record.should_stop() is stops
    assert TrainingRecord(threshold=475.0, early_stop=4, evals=record.evals).should_stop() is False
