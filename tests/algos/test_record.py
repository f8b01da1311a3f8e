"""The shared training record: any TorchRL loss module's terms filed by role, not by A2C's key names."""

import pytest
import torch
from tensordict import TensorDict

from pipeline.algos.record import TrainingRecord, loss_role


def _update(record, losses: dict, total: float):
    return record.add_update(
        8,
        torch.tensor([10.0]),
        TensorDict({k: torch.tensor(v) for k, v in losses.items()}, batch_size=[]),
        torch.tensor(total),
        torch.tensor([0.5, -0.5]),
        1.0,
    )


def test_reinforces_own_keys_are_recorded_as_actor_and_critic_without_invented_terms():
    record = TrainingRecord()
    metrics = _update(record, {"loss_actor": 1.0, "loss_value": 3.0}, 4.0)
    _update(record, {"loss_actor": 2.0, "loss_value": 5.0}, 7.0)
    assert {k for k in metrics if k.startswith("loss/")} == {"loss/actor", "loss/critic", "loss/total"}
    s = record.summary()
    assert (s["mean_actor_loss"], s["mean_critic_loss"], s["mean_overall_loss"]) == (1.5, 4.0, 5.5)
    assert "mean_entropy_loss" not in s  # REINFORCE has no entropy term: none is reported


def test_a2cs_keys_and_a_declared_term_its_loss_did_not_return():
    record = TrainingRecord(loss_terms=("actor", "critic", "entropy"))
    metrics = _update(record, {"loss_objective": -1.0, "loss_critic": 2.0, "entropy": 0.7}, 1.0)
    assert metrics["loss/entropy"] == 0.0 and metrics["train/entropy"] == pytest.approx(0.7)
    s = record.summary()
    assert (s["mean_actor_loss"], s["mean_critic_loss"], s["mean_entropy_loss"], s["mean_overall_loss"]) == (
        -1.0,
        2.0,
        0.0,
        1.0,
    )
    # a checkpoint's record (plain data) comes back the same, and so does one written before loss_terms existed
    again = TrainingRecord.from_state(record.state())
    assert again == record
    old = {k: v for k, v in record.state().items() if k != "loss_terms"}
    resumed = TrainingRecord.from_state(old)
    _update(resumed, {"loss_objective": 1.0, "loss_critic": 4.0}, 5.0)
    assert [len(v) for v in resumed.losses.values()] == [2, 2, 2, 2]  # a term seen before stays in step


def test_loss_roles():
    assert [loss_role(k) for k in ("loss_objective", "loss_actor", "loss_critic", "loss_value", "loss_entropy")] == [
        "actor",
        "actor",
        "critic",
        "critic",
        "entropy",
    ]
    assert loss_role("loss_alpha") == "alpha"
