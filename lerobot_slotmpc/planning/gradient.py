"""Gradient-based MPC: gradient descent on the actions through the differentiable dynamics."""

from collections.abc import Callable
from typing import NamedTuple

import torch
from torch import Tensor

from .passes import PlanningPasses


class InitialPlan(NamedTuple):
    """The plan gradient MPC starts from, with its cost and the cost's gradient."""

    actions: Tensor  # (B, H, A)
    cost: Tensor  # (B,)
    grad: Tensor  # (B, H, A), of each problem's cost with respect to its own actions


def initial_plan(
    passes: PlanningPasses,
    cost: Callable[[Tensor], Tensor],
    slots: Tensor,
    goal_slots: Tensor,
    horizon: int,
    action_dim: int,
) -> InitialPlan:
    """Roll the initial action source out from `slots` (B, N, D) toward `goal_slots` for `horizon` steps;
    cost the last slots and differentiate with respect to the actions.

    `cost` maps the last predicted slots (B, 1, N, D) to (B, 1). The B problems are independent, so their
    costs are summed for one backward pass. Call in grad mode on tensors that are not inference tensors.
    """
    offsets = slots.new_zeros(slots.shape[0], horizon, action_dim, requires_grad=True)
    actions, last = passes.prior(slots, goal_slots, offsets)
    costs = cost(last[:, None])[:, 0]
    (grad,) = torch.autograd.grad(costs.sum(), offsets)
    return InitialPlan(actions.detach(), costs.detach(), grad)


def normalized(grad: Tensor, eps: float = 1e-12) -> Tensor:
    """Each problem's gradient (B, H, A) divided by its norm over (H, A); zero stays zero."""
    return grad / grad.flatten(1).norm(dim=1).clamp_min(eps)[:, None, None]


def descend(
    actions: Tensor,
    grad: Tensor,
    grad_of: Callable[[Tensor], Tensor],
    *,
    iterations: int,
    step_size: float,
    optimizer: str,
    clip: Callable[[Tensor], Tensor],
) -> Tensor:
    """Take `iterations` clipped steps from a plan (B, H, A) and its gradient; 0 returns the plan unchanged.

    `optimizer` "sgd": a <- a - step_size * g; "adam": Adam with learning rate `step_size`, its moments
    started afresh here; "normalized": a <- a - step_size * g / |g|, the norm over each problem's plan.
    Each step is followed by `clip`.
    """
    plan = actions.detach().clone()
    steps = (torch.optim.Adam if optimizer == "adam" else torch.optim.SGD)([plan], lr=step_size)
    for i in range(iterations):
        plan.grad = normalized(grad) if optimizer == "normalized" else grad
        steps.step()
        plan.copy_(clip(plan))
        if i + 1 < iterations:
            grad = grad_of(plan)
    return plan.detach()  # without the last gradient in .grad


def gradient_mpc(
    passes: PlanningPasses,
    cost: Callable[[Tensor], Tensor],
    slots: Tensor,
    goal_slots: Tensor,
    *,
    horizon: int,
    action_dim: int,
    iterations: int,
    step_size: float,
    optimizer: str,
    clip: Callable[[Tensor], Tensor],
) -> Tensor:
    """Optimise the plan of the initial action source rolled out from `slots` (B, N, D) toward `goal_slots`
    (B, N, D), whose distance `cost` measures: actions (B, H, A).

    That rollout (`initial_plan`) is also the first forward pass; each further iteration rolls the updated
    plan out again. Gradients are taken with respect to the actions only. Call in grad mode on tensors that
    are not inference tensors.
    """

    def grad_of(actions: Tensor) -> Tensor:
        actions = actions.detach().requires_grad_()
        (grad,) = torch.autograd.grad(cost(passes.last_slots(slots, actions)[:, None]).sum(), actions)
        return grad

    start = initial_plan(passes, cost, slots, goal_slots, horizon, action_dim)
    return descend(
        start.actions,
        start.grad,
        grad_of,
        iterations=iterations,
        step_size=step_size,
        optimizer=optimizer,
        clip=clip,
    )
