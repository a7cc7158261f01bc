"""Fixtures for the planner tests: a tiny randomly initialised policy and its encoded slots and goal."""

import pytest
import torch

from ..policy.helpers import random_observation, trained_policy


@pytest.fixture(autouse=True)
def one_thread():
    """Tiny models gain nothing from threads, and on shared cores OpenMP waits on preempted ones."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.fixture
def make_policy():
    """A tiny policy whose stages count as trained, identically initialised on every call."""

    def make(**overrides):
        torch.manual_seed(0)
        return trained_policy(**overrides)

    return make


@pytest.fixture
def encode():
    """Slots and goal slots (B, N, D) of a random observation, as `predict_action_chunk` computes them."""

    @torch.no_grad()
    def slots_and_goal(policy, batch: int = 2, seed: int = 0) -> tuple[torch.Tensor, torch.Tensor]:
        observation = random_observation(batch, seed=seed)
        return (
            policy.scene.encode_frame(observation[policy.config.image_key]),
            policy.scene.encode_frame(observation[policy.config.goal_image_key]),
        )

    return slots_and_goal
