"""Planning objectives: the distance from the last predicted slots to the goal slots, after matching."""

from collections.abc import Callable

import torch.nn.functional as F  # noqa: N812
from torch import Tensor

from ..models import SceneModel
from .matching import gather_matched, match_slots


def squared_error(x: Tensor, target: Tensor) -> Tensor:
    """Squared differences of matched pairs (..., N, F), one term per slot and feature."""
    return (x - target).pow(2)


def cosine_distance(x: Tensor, target: Tensor) -> Tensor:
    """One minus the cosine similarity of matched pairs (..., N, F) -> (..., N), one term per slot."""
    return 1 - F.cosine_similarity(x, target, dim=-1)


def iou_distance(x: Tensor, target: Tensor, eps: float = 1e-6) -> Tensor:
    """One minus the intersection over union of matched soft masks (..., N, P) in [0, 1] -> (..., N)."""
    intersection = (x * target).sum(-1)
    union = (x + target - x * target).sum(-1)
    return 1 - intersection / (union + eps)


# name -> (compare decoded slot masks instead of slots, the terms of the distance between matched pairs)
OBJECTIVES = {
    "slot_l2": (False, squared_error),
    "slot_cosine": (False, cosine_distance),
    "mask_l2": (True, squared_error),
    "mask_iou": (True, iou_distance),
}


def goal_cost(
    name: str, scene: SceneModel, goal_slots: Tensor, reduction: str = "sum", whitening: Tensor | None = None
) -> Callable[[Tensor], Tensor]:
    """The planning cost toward `goal_slots` (B, N, D): predicted slots (B, S, N, D) -> (B, S), lower is better.

    Predicted slots are matched to the goal slots in slot space; the distance is then taken between matched
    slots ("slot_*") or between their decoded masks ("mask_*"), and is differentiable through the matched
    pairs. Its terms (per slot and feature for the squared errors, per slot otherwise) are summed
    (`reduction` "sum") or averaged ("mean"). With a `whitening` matrix (D, D), a slot objective matches and
    compares slots @ whitening. The goal side is prepared once here.
    """
    if whitening is not None:
        cost = goal_cost(name, scene, goal_slots @ whitening, reduction)
        return lambda predicted: cost(predicted @ whitening)
    on_masks, distance = OBJECTIVES[name]

    def features(slots: Tensor) -> Tensor:  # (..., N, D) -> (..., N, F)
        return scene.decode(slots).slot_masks.flatten(-3) if on_masks else slots

    goal = goal_slots[:, None]
    goal_features = features(goal)

    def cost(predicted: Tensor) -> Tensor:
        index = match_slots(predicted, goal)
        terms = distance(features(predicted), gather_matched(goal_features, index)).flatten(2)
        return terms.sum(-1) if reduction == "sum" else terms.mean(-1)

    return cost
