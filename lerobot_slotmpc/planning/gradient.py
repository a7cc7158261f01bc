"""Gradient-based MPC: plain gradient descent on the actions through the differentiable dynamics."""

from collections.abc import Callable

import torch
from torch import Tensor

from ..models import ActionConditionedPredictor
from .rollout import rollout_feedback


def descend(
    actions: Tensor,
    grad: Tensor,
    grad_of: Callable[[Tensor], Tensor],
    *,
    iterations: int,
    step_size: float,
    clip: Callable[[Tensor], Tensor],
) -> Tensor:
    """Take `iterations` steps a <- clip(a - step_size * grad) from a plan (B, H, A) and its gradient."""
    for i in range(iterations):
        actions = clip(actions - step_size * grad)
        if i + 1 < iterations:
            grad = grad_of(actions)
    return actions


def gradient_mpc(
    dynamics: ActionConditionedPredictor,
    cost: Callable[[Tensor], Tensor],
    act: Callable[[Tensor], Tensor],
    slots: Tensor,
    *,
    horizon: int,
    iterations: int,
    step_size: float,
    clip: Callable[[Tensor], Tensor],
) -> Tensor:
    """Optimise the plan of `act` rolled out from `slots` (B, N, D): the optimised actions (B, H, A).

    `cost` maps the last predicted slots (B, 1, N, D) to (B, 1). The rollout of `act` is also the first
    forward pass; each further iteration rolls the updated plan out again. Gradients are taken with respect
    to the actions only; the B problems are independent, so their costs are summed. Call in grad mode on
    tensors that are not inference tensors.
    """

    def grad_of(actions: Tensor) -> Tensor:
        actions = actions.detach().requires_grad_()
        (grad,) = torch.autograd.grad(cost(dynamics.rollout(slots, actions)[:, -1:]).sum(), actions)
        return grad

    steps, last = rollout_feedback(dynamics, act, slots, horizon)
    grad = torch.stack(torch.autograd.grad(cost(last[:, None]).sum(), steps), dim=1)
    actions = torch.stack(steps, dim=1).detach()
    return descend(actions, grad, grad_of, iterations=iterations, step_size=step_size, clip=clip)
