"""Rolling a state-feedback action source through the dynamics model."""

from collections.abc import Callable

import torch
from torch import Tensor

from ..models import ActionConditionedPredictor
from ..models.predictor import KVCache, cleared


def rollout_feedback(
    dynamics: ActionConditionedPredictor,
    act: Callable[[Tensor], Tensor],
    slots: Tensor,
    horizon: int,
    cache: KVCache | None = None,
) -> tuple[list[Tensor], Tensor]:
    """Alternate `act` (slots (B, N, D) -> action (B, A)) and one cached dynamics step, `horizon` times.

    Returns the actions, one (B, A) tensor per step, and the last predicted slots (B, N, D). The actions are
    computed without gradient and, in grad mode, become leaves: the last slots are then differentiable with
    respect to the plan (not through `act`), so this rollout is also gradient MPC's first forward pass.
    A `cache` from an earlier rollout lends its buffers, as in `ActionConditionedPredictor.rollout`.
    """
    actions, cache = [], cleared(cache)
    for _ in range(horizon):
        with torch.no_grad():
            action = act(slots)
        actions.append(action.requires_grad_(torch.is_grad_enabled()))
        slots, cache = dynamics.step(slots, action, cache)
    return actions, slots
