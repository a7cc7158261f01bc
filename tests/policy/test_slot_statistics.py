"""Statistics of their training slots that cOCVP and the prior record, and the whitening they define."""

import pytest
import torch

from lerobot_slotmpc.models.slot_metric import whitening_matrix

from .helpers import random_observation, trained_policy
from .test_policy import training_batch


def test_dynamics_training_records_slot_changes_and_can_measure_its_loss_in_their_units():
    policy = trained_policy(stage="dynamics", slot_loss_metric="whitened").train()
    metric = policy.dynamics.change_metric
    metric.batches.zero_()
    batch = training_batch(policy.config)
    _, info = policy(batch)
    with torch.no_grad():
        slots = policy.scene.encode_video(batch["observation.image"])
        predicted = policy.dynamics.rollout(slots[:, 0], batch["action"])
    changes = (slots[:, 1:] - slots[:, :1]).flatten(0, 2)
    torch.testing.assert_close(metric.second_moment, changes.T @ changes / len(changes))
    whitening = metric.whitening(policy.config.slot_whitening_eps)
    expected = ((predicted - slots[:, 1:]) @ whitening).pow(2).mean().item()
    assert info["slot_loss"] == pytest.approx(expected, rel=1e-4)
    assert info["slot_loss"] != pytest.approx((predicted - slots[:, 1:]).pow(2).mean().item(), rel=0.1)
    policy.eval()(batch)
    assert metric.batches == 1  # evaluation does not record


def test_a_prior_with_input_whitening_records_its_training_slots_and_reads_them_whitened():
    policy = trained_policy(stage="policy", policy_input_whitening=True).train()
    whitening = policy.prior.input_whitening
    batch = training_batch(policy.config)
    with torch.no_grad():
        slots = policy.scene.encode_video(batch["observation.image"]).flatten(0, 2)
    policy(batch)
    assert whitening.batches == 1
    torch.testing.assert_close(whitening.mean, slots.mean(0))
    expected = whitening_matrix(torch.cov(slots.T, correction=0), policy.config.slot_whitening_eps)
    torch.testing.assert_close(whitening.matrix, expected, atol=1e-4, rtol=1e-4)
    policy.eval()(batch)
    assert whitening.batches == 1  # evaluation does not record
    policy.prior.input_whitening = type(whitening)(whitening.mean.numel(), eps=0.01)  # as never trained
    with pytest.raises(RuntimeError, match="drop --policy.policy_input_whitening=true"):
        policy.select_action(random_observation())
