"""MPPI over action sequences, following TD-MPC2's variant, as pure functions of their random draws."""

from collections.abc import Callable
from typing import NamedTuple

import torch
from torch import Tensor


class EliteRule(NamedTuple):
    """How the Gaussian is refitted: to the `num_elites` best plans, weighted by `elite_weights`, std clamped."""

    num_elites: int
    temperature: float
    min_std: float
    max_std: float
    weighting: str  # "paper" or "rescaled", see `elite_weights`


class Distribution(NamedTuple):
    """Per-step diagonal Gaussian over plans after an update, and the elites it was fitted to."""

    mean: Tensor  # (B, H, A)
    std: Tensor  # (B, H, A)
    elites: Tensor  # (B, K, H, A)
    weights: Tensor  # (B, K), sums to 1


def elite_weights(costs: Tensor, temperature: float, weighting: str) -> Tensor:
    """MPPI weights exp(-temperature * c) of elite costs (B, K), normalised to sum to 1 per problem.

    "paper": c is the raw cost (the paper's exp(-tau J), computed as a softmax, which subtracts the best
    elite's cost first and so never overflows). "rescaled": each problem's costs are first rescaled to
    [0, 1] over its elites (best 0, worst 1), so the temperature is the log-ratio of the best to the worst
    elite's weight whatever the objective's scale (a sum of squares over slot dimensions vs. an IoU).
    """
    if weighting == "paper":
        return torch.softmax(-temperature * costs, dim=1)
    best = costs.min(dim=1, keepdim=True).values
    span = costs.max(dim=1, keepdim=True).values - best
    weights = torch.exp(-temperature * (costs - best) / span.clamp_min(1e-8))
    return weights / weights.sum(dim=1, keepdim=True)


def update(actions: Tensor, costs: Tensor, rule: EliteRule) -> Distribution:
    """Fit the Gaussian to the lowest-cost plans among actions (B, S, H, A) with costs (B, S)."""
    elite_costs, index = costs.topk(rule.num_elites, dim=1, largest=False)
    elites = torch.take_along_dim(actions, index[:, :, None, None], dim=1)
    weights = elite_weights(elite_costs, rule.temperature, rule.weighting)
    w = weights[:, :, None, None]
    mean = (w * elites).sum(dim=1)
    std = (w * (elites - mean[:, None]).pow(2)).sum(dim=1).sqrt()
    return Distribution(mean, std.clamp(rule.min_std, rule.max_std), elites, weights)


def shift(mean: Tensor) -> Tensor:
    """Warm start (B, H, A): the previous step's mean advanced by one step, the new last step zero."""
    return torch.cat([mean[:, 1:], torch.zeros_like(mean[:, :1])], dim=1)


def sample_elite(distribution: Distribution, race: Tensor) -> Tensor:
    """One elite plan (B, H, A) per problem, drawn with probability `weights` given Exp(1) draws race (B, K)."""
    index = (distribution.weights / race).argmax(dim=1)
    return distribution.elites[torch.arange(index.shape[0], device=index.device), index]


def mppi(
    plan_cost: Callable[[Tensor], Tensor],
    mean: Tensor,
    std: Tensor,
    noise: Tensor,
    race: Tensor,
    *,
    rule: EliteRule,
    fixed: tuple[Tensor, Tensor] | None,
    clip: Callable[[Tensor], Tensor],
) -> tuple[Tensor, Tensor]:
    """Plan by MPPI from the Gaussian mean, std (B, H, A): the chosen plan (B, H, A) and the final mean.

    Args:
        plan_cost: plans (B, S, H, A) -> costs (B, S).
        noise: standard normal draws (B, iterations, S, H, A), one set of S samples per iteration.
        race: Exp(1) draws (B, K) that pick the returned plan among the final elites.
        rule: how the Gaussian is refitted at every iteration.
        fixed: plans (B, P, H, A) with their costs (B, P) that join the samples at every iteration (the
            policy-prior plans), or None.
        clip: projection of sampled plans onto the action bounds.
    """
    for eps in noise.unbind(dim=1):
        plans = clip(mean[:, None] + std[:, None] * eps)
        costs = plan_cost(plans)
        if fixed is not None:
            plans, costs = torch.cat([fixed[0], plans], dim=1), torch.cat([fixed[1], costs], dim=1)
        distribution = update(plans, costs, rule)
        mean, std = distribution.mean, distribution.std
    return sample_elite(distribution, race), mean
