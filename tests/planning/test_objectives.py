"""Hungarian matching and the matched objectives."""

import pytest
import torch

from lerobot_slotmpc.config_errors import ConfigError
from lerobot_slotmpc.configuration_slot_mpc import SlotMPCConfig
from lerobot_slotmpc.planning.matching import gather_matched, match_slots
from lerobot_slotmpc.planning.objectives import OBJECTIVES, goal_cost


def test_matching_recovers_a_permutation():
    goal = torch.randn(3, 5, 8)
    perm = torch.stack([torch.randperm(5) for _ in range(3)])
    predicted = torch.take_along_dim(goal, perm[..., None], dim=1) + 0.01 * torch.randn(3, 5, 8)
    index = match_slots(predicted, goal)
    assert torch.equal(index, perm)
    torch.testing.assert_close(gather_matched(goal, index), predicted, atol=0.05, rtol=0)


def test_matching_broadcasts_one_goal_over_samples():
    goal, predicted = torch.randn(2, 1, 4, 8), torch.randn(2, 6, 4, 8)
    index = match_slots(predicted, goal)
    assert index.shape == (2, 6, 4)
    torch.testing.assert_close(index[1, 3], match_slots(predicted[1, 3], goal[1, 0]), rtol=0, atol=0)


@pytest.mark.parametrize("name", list(OBJECTIVES))
def test_objective_ignores_slot_order(make_policy, encode, name):
    policy = make_policy(objective=name)
    predicted, goal = encode(policy)
    predicted = predicted[:, None]  # (B, S=1, N, D)
    perm = torch.randperm(goal.shape[1])
    with torch.no_grad():
        cost = goal_cost(name, policy.scene, goal)
        reference = cost(predicted)
        torch.testing.assert_close(cost(predicted[:, :, perm]), reference)
        torch.testing.assert_close(goal_cost(name, policy.scene, goal[:, perm])(predicted), reference)
    assert reference.shape == (2, 1) and (reference >= 0).all()


def test_slot_cost_is_differentiable_through_matched_pairs():
    goal = torch.randn(1, 4, 8)
    predicted = goal[:, [2, 0, 3, 1]][:, None].clone() + 0.1
    predicted.requires_grad_()
    (grad,) = torch.autograd.grad(goal_cost("slot_l2", None, goal)(predicted).sum(), predicted)
    torch.testing.assert_close(grad, torch.full_like(predicted, 0.2))


@pytest.mark.parametrize("name", list(OBJECTIVES))
def test_mean_reduction_averages_the_terms_of_the_sum(make_policy, encode, name):
    """Squared errors have one term per slot and feature (slot dims or mask pixels), the others one per slot."""
    policy = make_policy(objective=name, cost_reduction="mean")
    predicted, goal = encode(policy)
    predicted = predicted[:, None] + 0.3 * torch.randn_like(predicted[:, None])
    slots, features = goal.shape[1], {"slot_l2": goal.shape[2], "mask_l2": 64 * 64}.get(name, 1)
    with torch.no_grad():
        total = goal_cost(name, policy.scene, goal, "sum")(predicted)
        mean = policy.planner.goal_cost(goal)(predicted)
    torch.testing.assert_close(mean, total / (slots * features))


def test_the_whitened_cost_weighs_the_directions_in_which_slots_rarely_moved(make_policy, encode):
    policy = make_policy(cost_metric="whitened")
    predicted, goal = encode(policy)
    dim = goal.shape[-1]
    scale = torch.ones(dim)
    scale[0] = 100.0  # the slots moved 100x as much along dim 0 as along the others
    policy.dynamics.change_metric.observe(torch.randn(20000, dim) * scale)
    rare, common = torch.zeros(dim), torch.zeros(dim)
    rare[1], common[0] = 1.0, 1.0
    with torch.no_grad():
        euclidean = goal_cost("slot_l2", policy.scene, goal)
        whitened = policy.planner.goal_cost(goal)
        for cost in (euclidean, whitened):
            assert cost(goal[:, None]).abs().max() < 1e-6
        assert (euclidean(goal[:, None] + rare) - euclidean(goal[:, None] + common)).abs().max() < 1e-4
        assert (whitened(goal[:, None] + rare) > 50 * whitened(goal[:, None] + common)).all()


def test_an_untrained_slot_metric_is_a_clear_planning_error(make_policy, encode):
    policy = make_policy(cost_metric="whitened")
    _, goal = encode(policy)
    with pytest.raises(RuntimeError, match="no statistics of slot changes"):
        policy.planner.goal_cost(goal)
    with pytest.raises(ConfigError, match="objective .mask_l2. compares decoded masks: use a slot_"):
        SlotMPCConfig(objective="mask_l2", cost_metric="whitened")
