"""The passes through the dynamics model that planning consists of, run eagerly or compiled.

A planning step spends its time in a few rollouts of the dynamics (and the prior), each thousands of small
operator calls. With `compile` each pass becomes one graph with static shapes (torch.compile,
`fullgraph=True`, `dynamic=False`; Inductor generates its forward and, in grad mode, its backward), compiled
at its first call with a new input shape or grad mode. The Hungarian matching of the cost stays outside:
the cost differentiates through the matched pairs, after the compiled forward and before its compiled
backward.
"""

import logging
import time
from collections.abc import Callable
from typing import NamedTuple

import torch
from torch import Tensor

from ..models import ActionConditionedPredictor
from .rollout import rollout_feedback

# (slots, goal slots, per-step inputs) -> (actions, last slots)
Rollout = Callable[[Tensor, Tensor, Tensor], tuple[Tensor, Tensor]]


class PlanningPasses(NamedTuple):
    """The planners' rollouts from slots (B, N, D) over H steps."""

    # (slots, goal slots, offsets (B, H, A)) -> (actions, last slots): the initial action source rolled out
    # toward the goal slots (B, N, D), each action plus its offset; differentiable with respect to the
    # offsets, hence to the plan (gradient MPC).
    prior: Rollout
    # (slots, goal slots, noise (B, H, A)) -> (actions, last slots): the same with each action
    # clip(a + noise) (MPPI).
    noisy_prior: Rollout
    # (slots, actions (B, H, A)) -> last slots (B, N, D): the dynamics under a given plan.
    last_slots: Callable[[Tensor, Tensor], Tensor]


def planning_passes(
    dynamics: ActionConditionedPredictor,
    initial_action: Callable[[Tensor, Tensor], Tensor],
    clip: Callable[[Tensor], Tensor],
    *,
    compile: bool,
) -> PlanningPasses:
    """The passes of `dynamics` with the action source `initial_action` ((slots, goal slots) -> (B, A),
    within bounds).

    Eager passes keep one key/value cache each, whose buffers later rollouts of an episode reuse (a compiled
    pass allocates inside its graph instead).
    """
    caches = [None] * 3 if compile else [dynamics.new_cache() for _ in range(3)]

    def prior(slots: Tensor, goal_slots: Tensor, offsets: Tensor) -> tuple[Tensor, Tensor]:
        def offset_action(state: Tensor, offset: Tensor) -> Tensor:
            with torch.no_grad():
                action = initial_action(state, goal_slots)
            return action + offset

        return rollout_feedback(dynamics, offset_action, slots, offsets, caches[0])

    def noisy_prior(slots: Tensor, goal_slots: Tensor, noise: Tensor) -> tuple[Tensor, Tensor]:
        def noisy_action(state: Tensor, step_noise: Tensor) -> Tensor:
            return clip(initial_action(state, goal_slots) + step_noise)

        return rollout_feedback(dynamics, noisy_action, slots, noise, caches[1])

    def last_slots(slots: Tensor, actions: Tensor) -> Tensor:
        return dynamics.rollout(slots, actions, caches[2])[:, -1]

    passes = PlanningPasses(prior, noisy_prior, last_slots)
    if compile:
        passes = PlanningPasses(*(logging_compile_time(compiled(p), p.__name__) for p in passes))
    return passes


def compiled(function: Callable) -> Callable:
    """`function` compiled as one graph with static shapes, once per input shape and grad mode."""
    return torch.compile(function, fullgraph=True, dynamic=False)


def logging_compile_time(function: Callable, name: str) -> Callable:
    """`function` (compiled) that logs how long its first call with each input shape and grad mode took."""
    seen = set()

    def call(*args: Tensor):
        key = (*(tuple(a.shape) for a in args), torch.is_grad_enabled())
        if key in seen:
            return function(*args)
        start = time.perf_counter()
        result = function(*args)
        seen.add(key)
        logging.info(f"Compiled the planning pass '{name}' for {key} in {time.perf_counter() - start:.1f} s")
        return result

    return call
