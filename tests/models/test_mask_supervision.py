"""The weakly supervised mask loss: matched to objects whatever the slot order, zero for perfect masks."""

import math

import pytest
import torch

from lerobot_slotmpc import SlotMPCPolicy
from lerobot_slotmpc.models.mask_supervision import matched_mask_nll
from tests.policy.helpers import tiny_config

IDS = torch.tensor([[0, 0, 1, 1], [0, 0, 1, 1], [2, 2, 2, 2], [2, 2, 2, 2]])[None, None]  # (1, 1, 4, 4)
VALID = torch.ones(1, 1, dtype=torch.bool)


def masks_of(ids: torch.Tensor, order: list[int]) -> torch.Tensor:
    """Hard slot masks (1, 1, N, 1, H, W): slot n covers object `order[n]`."""
    return torch.stack([(ids == k).float() for k in order], dim=2)[:, :, :, None]


def test_perfect_masks_give_zero_in_any_slot_order():
    assert matched_mask_nll(masks_of(IDS, [0, 1, 2]), IDS, VALID) == 0
    assert matched_mask_nll(masks_of(IDS, [2, 0, 1]), IDS, VALID) == 0


def test_uniform_masks_give_log_of_the_slot_count():
    uniform = torch.full((1, 1, 3, 1, 4, 4), 1 / 3)
    torch.testing.assert_close(matched_mask_nll(uniform, IDS, VALID), torch.tensor(math.log(3)))


def test_with_more_objects_than_slots_the_best_fitting_objects_are_matched():
    two_slots = masks_of(IDS, [0, 2]).clamp(min=1e-3)
    two_slots = two_slots / two_slots.sum(dim=2, keepdim=True)
    loss = matched_mask_nll(two_slots, IDS, VALID)  # objects 0 and 2 fit, object 1 stays unmatched
    assert loss < 0.01


def test_invalid_frames_do_not_count_and_the_loss_has_a_gradient():
    ids = torch.cat([IDS, IDS], dim=1)
    logits = torch.zeros(1, 2, 3, 1, 4, 4, requires_grad=True)
    good = masks_of(IDS, [0, 1, 2])
    with torch.no_grad():
        logits[:, :1] += 10 * good  # frame 0 is nearly perfect, frame 1 uniform but padded
    loss = matched_mask_nll(logits.softmax(dim=2), ids, torch.tensor([[True, False]]))
    assert loss < 0.01
    loss.backward()
    assert logits.grad[:, 0].abs().sum() > 0 and logits.grad[:, 1].abs().sum() == 0


def test_savi_stage_adds_the_mask_loss_and_names_the_builder_flag_when_masks_are_missing():
    policy = SlotMPCPolicy(tiny_config(savi_mask_loss_weight=0.5, encoder_downsample=2))
    frames = torch.rand(2, 3, 3, 64, 64)
    ids = torch.zeros(2, 3, 64, 64, dtype=torch.uint8)
    ids[..., 32:] = 1
    loss, info = policy.forward({"observation.image": frames, "observation.segmentation": ids})
    torch.testing.assert_close(loss, torch.tensor(info["reconstruction_loss"] + 0.5 * info["mask_loss"]))
    with pytest.raises(KeyError, match="'observation.segmentation'.*--masks"):
        policy.forward({"observation.image": frames})
