"""The weakly supervised mask loss: matched to objects whatever the slot order, zero for perfect masks."""

import math

import pytest
import torch

from lerobot_slotmpc import SlotMPCPolicy
from lerobot_slotmpc.config_errors import ConfigError
from lerobot_slotmpc.models.mask_supervision import group_object_ids, matched_mask_loss
from tests.policy.helpers import tiny_config

IDS = torch.tensor([[0, 0, 1, 1], [0, 0, 1, 1], [2, 2, 2, 2], [2, 2, 2, 2]])[None, None]  # (1, 1, 4, 4)
VALID = torch.ones(1, 1, dtype=torch.bool)


def masks_of(ids: torch.Tensor, order: list[int]) -> torch.Tensor:
    """Hard slot masks (1, 1, N, 1, H, W): slot n covers object `order[n]`."""
    return torch.stack([(ids == k).float() for k in order], dim=2)[:, :, :, None]


def halves_ids() -> torch.Tensor:
    """Object ids (2, 3, 64, 64) of clips whose left and right halves are two objects."""
    ids = torch.zeros(2, 3, 64, 64, dtype=torch.uint8)
    ids[..., 32:] = 1
    return ids


def test_perfect_masks_give_zero_in_any_slot_order():
    assert matched_mask_loss(masks_of(IDS, [0, 1, 2]), IDS, VALID) == 0
    assert matched_mask_loss(masks_of(IDS, [2, 0, 1]), IDS, VALID) == 0


def test_uniform_masks_give_log_of_the_slot_count():
    uniform = torch.full((1, 1, 3, 1, 4, 4), 1 / 3)
    torch.testing.assert_close(matched_mask_loss(uniform, IDS, VALID), torch.tensor(math.log(3)))


def test_the_dice_term_is_one_minus_twice_the_overlap_over_the_sizes():
    assert matched_mask_loss(masks_of(IDS, [1, 2, 0]), IDS, VALID, dice_weight=1.0) == 0
    # Uniform masks over 16 pixels: each slot's mask sums to 16/3 and holds a third of its object.
    dice = [1 - 2 * (size / 3) / (size + 16 / 3) for size in (4, 4, 8)]
    uniform = torch.full((1, 1, 3, 1, 4, 4), 1 / 3)
    loss = matched_mask_loss(uniform, IDS, VALID, dice_weight=0.5)
    torch.testing.assert_close(loss, torch.tensor(math.log(3) + 0.5 * sum(dice) / 3))
    with pytest.raises(ConfigError, match="savi_mask_loss_dice_weight must be >= 0"):
        tiny_config(savi_mask_loss_dice_weight=-1.0)


def test_with_more_objects_than_slots_the_best_fitting_objects_are_matched():
    two_slots = masks_of(IDS, [0, 2]).clamp(min=1e-3)
    two_slots = two_slots / two_slots.sum(dim=2, keepdim=True)
    loss = matched_mask_loss(two_slots, IDS, VALID)  # objects 0 and 2 fit, object 1 stays unmatched
    assert loss < 0.01


def test_best_slot_supervises_the_objects_left_over_and_a_slot_that_spreads_over_them():
    # Two slots, three objects: slot 0 covers object 0 and spreads over object 1, slot 1 covers object 2.
    spread = masks_of(IDS, [0, 2]).clamp(min=1e-3)
    spread[:, :, 0][:, :, :, IDS[0, 0] == 1] = 1.0
    spread = spread / spread.sum(dim=2, keepdim=True)
    assert matched_mask_loss(spread, IDS, VALID, "best_slot") < 0.01  # object 1 joins slot 0: no cost
    confined = masks_of(IDS, [0, 2]).clamp(min=1e-3)  # no slot covers object 1
    confined = confined / confined.sum(dim=2, keepdim=True)
    assert matched_mask_loss(confined, IDS, VALID) < 0.01  # left unsupervised: no cost either
    # Supervised: object 1's pixels are split evenly between the slots, -log(1/2), averaged over 3 objects.
    loss = matched_mask_loss(confined, IDS, VALID, "best_slot")
    torch.testing.assert_close(loss, torch.tensor(math.log(2) / 3), atol=0.01, rtol=0)


def test_grouped_objects_are_one_target_so_none_is_left_over():
    grouped = group_object_ids(IDS, [0, 0, 1])  # objects 0 and 1 one target, object 2 the other
    assert grouped.tolist() == [[[[0, 0, 0, 0], [0, 0, 0, 0], [1, 1, 1, 1], [1, 1, 1, 1]]]]
    # Two slots that draw objects 0 and 1 and miss object 2: free while object 2 is left over, not grouped.
    missing = masks_of(IDS, [0, 1]).clamp(min=1e-3)
    missing = missing / missing.sum(dim=2, keepdim=True)
    assert matched_mask_loss(missing, IDS, VALID) < 0.01
    assert matched_mask_loss(missing, grouped, VALID) > 1
    assert matched_mask_loss(masks_of(grouped, [1, 0]), grouped, VALID) == 0


def test_mask_groups_must_name_every_id_of_the_masks():
    with pytest.raises(ValueError, match="ids 0-1, but the masks hold id 2.*slotmpc_masks.json"):
        group_object_ids(IDS, [0, 1])
    with pytest.raises(ConfigError, match="savi_mask_groups.*non-negative"):
        tiny_config(savi_mask_groups=[0, -1])


def test_pixel_averaging_weighs_every_pixel_alike():
    # Object 1 (4 pixels) split evenly between two slots, objects 0 (4 pixels) and 2 (8 pixels) perfect.
    confined = masks_of(IDS, [0, 2]).clamp(min=1e-3)
    confined = confined / confined.sum(dim=2, keepdim=True)
    loss = matched_mask_loss(confined, IDS, VALID, "best_slot", "pixel")
    torch.testing.assert_close(loss, torch.tensor(math.log(2) * 4 / 16), atol=0.01, rtol=0)


@pytest.mark.parametrize(
    ("field", "choice"), [("savi_mask_loss_unmatched", "best_slot"), ("savi_mask_loss_average", "pixel")]
)
def test_an_unknown_mask_loss_choice_names_the_choices(field, choice):
    with pytest.raises(ConfigError, match=f"{field}.*{choice}"):
        tiny_config(**{field: "ignore"})


def test_invalid_frames_do_not_count_and_the_loss_has_a_gradient():
    ids = torch.cat([IDS, IDS], dim=1)
    logits = torch.zeros(1, 2, 3, 1, 4, 4, requires_grad=True)
    good = masks_of(IDS, [0, 1, 2])
    with torch.no_grad():
        logits[:, :1] += 10 * good  # frame 0 is nearly perfect, frame 1 uniform but padded
    loss = matched_mask_loss(logits.softmax(dim=2), ids, torch.tensor([[True, False]]))
    assert loss < 0.01
    loss.backward()
    assert logits.grad[:, 0].abs().sum() > 0 and logits.grad[:, 1].abs().sum() == 0


def test_object_ids_at_a_finer_resolution_are_resized_to_the_masks():
    fine_ids = IDS.repeat_interleave(2, dim=-1).repeat_interleave(2, dim=-2)  # (1, 1, 8, 8)
    masks = masks_of(IDS, [2, 0, 1]).clamp(min=1e-3).softmax(dim=2)
    torch.testing.assert_close(
        matched_mask_loss(masks, fine_ids, VALID), matched_mask_loss(masks, IDS, VALID)
    )


def test_savi_stage_adds_the_mask_loss_and_names_the_builder_flag_when_masks_are_missing():
    policy = SlotMPCPolicy(tiny_config(savi_mask_loss_weight=0.5, encoder_downsample=2))
    frames = torch.rand(2, 3, 3, 64, 64)
    loss, info = policy.forward({"observation.image": frames, "observation.segmentation": halves_ids()})
    torch.testing.assert_close(loss, torch.tensor(info["reconstruction_loss"] + 0.5 * info["mask_loss"]))
    policy.config.savi_mask_groups = [0, 0]  # both halves one target, which one slot cannot cover alone
    _, grouped = policy.forward({"observation.image": frames, "observation.segmentation": halves_ids()})
    assert grouped["mask_loss"] != info["mask_loss"]
    with pytest.raises(KeyError, match="'observation.segmentation'.*--masks"):
        policy.forward({"observation.image": frames})


def test_attention_mask_loss_supervises_slot_attention_on_the_feature_grid():
    policy = SlotMPCPolicy(tiny_config(savi_attention_mask_loss_weight=2.0, encoder_downsample=2))
    frames = torch.rand(2, 3, 3, 64, 64)
    loss, info = policy.forward({"observation.image": frames, "observation.segmentation": halves_ids()})
    assert "mask_loss" not in info
    torch.testing.assert_close(
        loss, torch.tensor(info["reconstruction_loss"] + 2.0 * info["attention_mask_loss"])
    )
    slots, attention = policy.scene.attend_video(frames)
    assert attention.shape == (2, 3, policy.config.num_slots, 1, 32, 32)
    torch.testing.assert_close(attention.sum(dim=2), torch.ones(2, 3, 1, 32, 32))
    torch.testing.assert_close(slots, policy.scene.encode_video(frames))
    loss.backward()
    assert policy.scene.corrector.to_q.weight.grad.abs().sum() > 0
    with pytest.raises(KeyError, match="savi_attention_mask_loss_weight=2.0.*--masks"):
        policy.forward({"observation.image": frames})


def test_attention_mask_loss_needs_slot_attention():
    with pytest.raises(ConfigError, match="scene_model 'autoencoder'"):
        tiny_config(scene_model="autoencoder", savi_attention_mask_loss_weight=1.0)
