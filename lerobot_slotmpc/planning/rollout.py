"""Rolling a state-feedback action source through the dynamics model."""

from collections.abc import Callable

import torch
from torch import Tensor

from ..models import ActionConditionedPredictor
from ..models.predictor import KVCache, cleared


def rollout_feedback(
    dynamics: ActionConditionedPredictor,
    act: Callable[[Tensor, Tensor], Tensor],
    slots: Tensor,
    inputs: Tensor,
    cache: KVCache | None = None,
) -> tuple[Tensor, Tensor]:
    """Alternate `act` and one cached dynamics step for each of the H steps of `inputs` (B, H, ...).

    The action at step t is `act(slots_t, inputs[:, t])` (slots (B, N, D) -> action (B, A)), so `inputs`
    carries what each step adds to a feedback policy, such as exploration noise. Returns the actions
    (B, H, A) and the last predicted slots (B, N, D), which in grad mode are differentiable with respect to
    whatever `act` lets through (gradient MPC's first pass differentiates with respect to added offsets).
    A `cache` from an earlier rollout lends its buffers, as in `ActionConditionedPredictor.rollout`.
    """
    actions, cache = [], cleared(cache)
    for step_inputs in inputs.unbind(dim=1):
        action = act(slots, step_inputs)
        actions.append(action)
        slots, cache = dynamics.step(slots, action, cache)
    return torch.stack(actions, dim=1), slots
