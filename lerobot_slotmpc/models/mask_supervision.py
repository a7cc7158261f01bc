"""Weak supervision of SAVi's slot masks by simulator object masks (an optional auxiliary training loss).

Each ground-truth object of a frame is matched to one slot (Hungarian, on the objects' mean negative log
mask probability), and the loss is that matched negative log probability, averaged over the supervised
objects. With more objects than slots the objects that fit worst stay unmatched: unsupervised, or each joins
the slot that fits it best (`unmatched="best_slot"`), so that every pixel is supervised and no slot can
spread over an unmatched object (such as the background) at no cost. Averaged per object, a small object's
pixels weigh more than a large one's, so a slot may cover a small object generously; averaged per pixel
(`average="pixel"`), the loss is a segmentation cross-entropy, every pixel alike. A soft Dice term
(`dice_weight`), 1 - 2 |mask * object| / (|mask| + |object|), adds what the log probability leaves out: the
cost of a slot spreading beyond its object, relative to the object's size. The masks can be
the decoder's or Slot Attention's (on the coarser feature grid: the object ids are resized to the masks'
grid, nearest pixel). Objects can also be supervised together, as one target (`group_object_ids`), so that
there are no more targets than slots and the matching leaves no object over. Only training uses it: a
trained model still needs nothing but camera frames.
"""

import numpy as np
import torch
from scipy.optimize import linear_sum_assignment
from torch import Tensor

# What happens to the objects the matching leaves over (more objects than slots).
UNMATCHED_OBJECTS = ("unsupervised", "best_slot")
# How the supervised objects' terms are averaged: each object alike, or each pixel alike.
MASK_LOSS_AVERAGES = ("object", "pixel")


def group_object_ids(object_ids: Tensor, groups: list[int]) -> Tensor:
    """Each pixel's object id replaced by the target its object joins (`groups[id]`)."""
    largest = int(object_ids.max())
    if largest >= len(groups):
        raise ValueError(
            f"savi_mask_groups names targets for mask ids 0-{len(groups) - 1}, but the masks hold id "
            f"{largest}: give one target per object of the dataset's meta/slotmpc_masks.json."
        )
    return torch.as_tensor(groups, device=object_ids.device)[object_ids.long()]


def matched_mask_loss(
    slot_masks: Tensor,
    object_ids: Tensor,
    valid: Tensor,
    unmatched: str = "unsupervised",
    average: str = "object",
    dice_weight: float = 0.0,
    eps: float = 1e-6,
) -> Tensor:
    """-log(mask of the object's slot), averaged over each supervised object's pixels, plus `dice_weight`
    times the soft Dice loss of the object and its slot's mask; averaged over the objects of all frames
    ("object"), or weighted by their pixels ("pixel").

    Args:
        slot_masks: (B, T, N, 1, H, W) slot masks summing to 1 over N.
        object_ids: (B, T, H', W') integer object id per pixel (ids index a fixed list of objects), resized
            to (H, W) by the nearest pixel if they differ.
        valid: (B, T) bool, the frames that count.
        unmatched: one of `UNMATCHED_OBJECTS`, for the objects left over when there are more than slots.
        average: one of `MASK_LOSS_AVERAGES`.
        dice_weight: weight of the soft Dice term (0: the log probability alone).
    """
    if object_ids.shape[-2:] != slot_masks.shape[-2:]:
        object_ids = torch.nn.functional.interpolate(
            object_ids.float(), size=slot_masks.shape[-2:], mode="nearest-exact"
        )
    masks = slot_masks.flatten(0, 1).flatten(-3)  # (F, N, H*W)
    ids = object_ids.flatten(0, 1).flatten(-2).long()  # (F, H*W)
    one_hot = torch.nn.functional.one_hot(ids).to(masks.dtype).transpose(1, 2)  # (F, K, H*W)
    pixels = one_hot.sum(-1)  # (F, K)
    mean_nll = -(one_hot @ masks.clamp(min=eps).log().transpose(1, 2)) / pixels.clamp(min=1)[..., None]
    present = ((pixels > 0) & valid.flatten()[:, None]).cpu().numpy()
    costs = mean_nll.detach().cpu().numpy()
    frames, objects, slots = [], [], []
    for frame, rows in enumerate(np.flatnonzero(row) for row in present):
        matched, slot = linear_sum_assignment(costs[frame, rows])
        if unmatched == "best_slot":
            left = np.setdiff1d(np.arange(len(rows)), matched)
            matched, slot = np.append(matched, left), np.append(slot, costs[frame, rows[left]].argmin(-1))
        frames += [frame] * len(slot)
        objects += rows[matched].tolist()
        slots += slot.tolist()
    if not frames:
        return mean_nll.sum() * 0
    supervised = mean_nll[frames, objects, slots]
    if dice_weight:
        slot_mask = masks[frames, slots]
        overlap = (one_hot[frames, objects] * slot_mask).sum(-1)
        dice = 1 - 2 * overlap / (pixels[frames, objects] + slot_mask.sum(-1))
        supervised = supervised + dice_weight * dice
    if average == "object":
        return supervised.mean()
    weights = pixels[frames, objects]
    return (supervised * weights).sum() / weights.sum()
