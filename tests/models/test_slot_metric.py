"""The slot-change metric and the slots' normalisations: their running statistics, and what they define."""

import pytest
import torch

from lerobot_slotmpc.models.slot_metric import SlotChangeMetric, SlotStandardization, SlotWhitening


def test_the_running_second_moment_pools_equal_batches():
    metric, batches = SlotChangeMetric(3), torch.randn(4, 10, 2, 3)
    for changes in batches:
        metric.observe(changes)
    pooled = batches.reshape(-1, 3)
    torch.testing.assert_close(metric.second_moment, pooled.T @ pooled / len(pooled))
    metric.observe(torch.empty(0, 2, 3))  # a batch without valid steps changes nothing
    assert metric.batches == 4


def test_whitened_changes_weigh_every_direction_alike():
    # Slots move a lot along one direction and little along the others, as the tracked slots do.
    metric, changes = SlotChangeMetric(4), torch.randn(5000, 4) * torch.tensor([3.0, 0.01, 0.02, 0.05])
    rotation = torch.linalg.qr(torch.randn(4, 4))[0]
    metric.observe(changes @ rotation)
    whitened = changes @ rotation @ metric.whitening(eps=1e-6)
    torch.testing.assert_close(whitened.T @ whitened / len(whitened), torch.eye(4), atol=0.05, rtol=0)
    floored = (changes @ rotation @ metric.whitening(eps=1.0)).pow(2).mean(0)
    assert floored.max() < 1.0  # a large floor bounds the rare directions' weight


def test_an_unmeasured_metric_names_the_fix():
    with pytest.raises(RuntimeError, match="train the dynamics stage again"):
        SlotChangeMetric(3).whitening(eps=0.01)


def test_slot_whitening_centres_and_whitens_the_slots_it_observed():
    whitening, scales = SlotWhitening(4, eps=1e-9), torch.tensor([3.0, 0.01, 0.02, 0.05])
    slots = torch.randn(6, 500, 2, 4) * scales + torch.tensor([1.0, -2.0, 0.5, 0.0])
    torch.testing.assert_close(whitening(slots[0]), slots[0])  # the identity until it has seen a batch
    for batch in slots:
        whitening.observe(batch)
    whitened = whitening(slots.reshape(-1, 4))
    torch.testing.assert_close(whitened.mean(0), torch.zeros(4), atol=1e-3, rtol=0)
    torch.testing.assert_close(whitened.T @ whitened / len(whitened), torch.eye(4), atol=0.02, rtol=0)
    assert whitening.batches == 6


def test_slot_standardization_brings_each_slot_to_its_own_mean_and_scale():
    # slot 0 varies a lot around 5, slot 1 little around -3: pooled statistics would hide slot 1's changes
    slots = torch.randn(4, 300, 2, 3) * torch.tensor([[2.0], [0.01]]) + torch.tensor([[5.0], [-3.0]])
    standardization = SlotStandardization(2, 3, eps=1e-9)
    torch.testing.assert_close(standardization(slots[0]), slots[0])  # the identity until it has seen a batch
    for batch in slots:
        standardization.observe(batch)
    standardized = standardization(slots.reshape(-1, 2, 3))
    torch.testing.assert_close(standardized.mean(0), torch.zeros(2, 3), atol=1e-3, rtol=0)
    torch.testing.assert_close(standardized.std(0, correction=0), torch.ones(2, 3), atol=1e-3, rtol=0)
