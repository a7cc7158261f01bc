"""Hungarian matching of predicted slots to goal slots: slot order carries no meaning."""

import numpy as np
import torch
from scipy.optimize import linear_sum_assignment
from torch import Tensor


def match_slots(predicted: Tensor, goal: Tensor) -> Tensor:
    """The goal slot matched to each predicted slot, minimising the summed Euclidean distance.

    Args:
        predicted: slots (..., N, D).
        goal: slots broadcastable to `predicted`.

    Returns:
        (..., N) indices: predicted slot i is matched to goal slot `index[..., i]`. The assignment is solved
        on detached values, one problem per leading index; no gradient flows through it.
    """
    distances = torch.cdist(predicted.detach(), goal.detach())  # (..., N, N)
    problems = distances.reshape(-1, *distances.shape[-2:]).cpu().numpy()
    columns = np.stack([linear_sum_assignment(problem)[1] for problem in problems])
    return torch.from_numpy(columns).to(predicted.device).view(distances.shape[:-1])


def gather_matched(goal: Tensor, index: Tensor) -> Tensor:
    """Reorder goal features (..., N, F) so that entry i belongs to predicted slot i (`index` from `match_slots`)."""
    return torch.take_along_dim(goal, index[..., None], dim=-2)
