"""Statistics of their training slots that cOCVP and the prior record, and the whitening they define."""

from dataclasses import replace

import pytest
import torch

from lerobot_slotmpc import SlotMPCPolicy
from lerobot_slotmpc.config_errors import ConfigError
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


@pytest.mark.parametrize("normalization", ["whitened", "per_slot"])
def test_a_prior_with_input_normalization_records_its_training_slots_and_reads_them_normalised(normalization):
    policy = trained_policy(stage="policy", policy_input_normalization=normalization).train()
    module = policy.prior.input_normalization
    batch = training_batch(policy.config)
    with torch.no_grad():
        slots = policy.scene.encode_video(batch["observation.image"]).flatten(0, 1)  # (M, N, D)
    policy(batch)
    assert module.batches == 1
    eps = policy.config.slot_whitening_eps
    if normalization == "whitened":
        pooled = slots.flatten(0, 1)
        torch.testing.assert_close(module.mean, pooled.mean(0))
        expected = whitening_matrix(torch.cov(pooled.T, correction=0), eps)
        torch.testing.assert_close(module.matrix, expected, atol=1e-4, rtol=1e-4)
    else:
        variance = slots.var(0, correction=0)
        torch.testing.assert_close(module.mean, slots.mean(0))
        torch.testing.assert_close(module.scale, (variance + eps * variance.mean()).rsqrt())
    policy.eval()(batch)
    assert module.batches == 1  # evaluation does not record
    module.batches.zero_()  # as a prior trained without the option
    with pytest.raises(RuntimeError, match=f"drop --policy.policy_input_normalization={normalization}"):
        policy.select_action(random_observation())


def test_a_normalised_prior_loaded_without_its_normalization_names_the_override(tmp_path):
    policy = trained_policy(stage="policy", policy_input_normalization="per_slot")
    policy.save_pretrained(tmp_path)
    config = replace(policy.config, policy_input_normalization="none")
    with pytest.raises(
        ValueError, match=r"no place for \(4, e\.g\. prior\.input_normalization\..*Drop those"
    ):
        SlotMPCPolicy.from_pretrained(tmp_path, config=config)


def test_an_unknown_input_normalization_names_the_choices():
    with pytest.raises(ConfigError, match="per_slot"):
        trained_policy(policy_input_normalization="batch")
