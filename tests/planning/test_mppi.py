"""MPPI's pure pieces against direct computations, and its batched loop."""

import math

import torch

from lerobot_slotmpc.planning.mppi import (
    Distribution,
    EliteRule,
    elite_weights,
    mppi,
    sample_elite,
    shift,
    update,
)

RULE = EliteRule(num_elites=2, temperature=1.0, min_std=0.05, max_std=2.0, weighting="rescaled")


def test_update_matches_a_direct_computation():
    # One problem, 4 plans of 1 step x 1 action dim; the two cheapest are plans 1 (cost 1) and 2 (cost 2).
    actions = torch.tensor([0.5, -1.0, 1.0, 0.0]).view(1, 4, 1, 1)
    costs = torch.tensor([[3.0, 1.0, 2.0, 10.0]])
    fit = update(actions, costs, RULE)
    w1, w2 = 1.0, math.exp(-1.0)  # costs rescaled over the elites to 0 and 1
    mean = (w1 * -1.0 + w2 * 1.0) / (w1 + w2)
    std = math.sqrt((w1 * (-1.0 - mean) ** 2 + w2 * (1.0 - mean) ** 2) / (w1 + w2))
    torch.testing.assert_close(fit.elites.flatten(), torch.tensor([-1.0, 1.0]))
    torch.testing.assert_close(fit.weights, torch.tensor([[w1, w2]]) / (w1 + w2))
    torch.testing.assert_close(fit.mean, torch.tensor([[[mean]]]))
    torch.testing.assert_close(fit.std, torch.tensor([[[std]]]))


def test_update_clamps_the_std_and_keeps_problems_apart():
    actions = torch.tensor([[0.3, 0.3, 0.9], [0.0, 2.0, 4.0]]).view(2, 3, 1, 1)
    costs = torch.tensor([[1.0, 1.0, 5.0], [1.0, 2.0, 3.0]])
    fit = update(actions, costs, RULE)
    torch.testing.assert_close(fit.mean.flatten(), torch.tensor([0.3, 2 * math.exp(-1) / (1 + math.exp(-1))]))
    torch.testing.assert_close(fit.std[0], torch.full((1, 1), RULE.min_std))  # identical elites
    assert RULE.min_std < fit.std[1].item() < RULE.max_std
    torch.testing.assert_close(update(actions * 10, costs, RULE).std[1], torch.full((1, 1), RULE.max_std))


def test_rescaled_weights_do_not_depend_on_the_cost_scale():
    costs = torch.tensor([[2.0, 3.0, 7.0], [0.1, 0.1, 0.1]])
    weights = elite_weights(costs, temperature=1.0, weighting="rescaled")
    torch.testing.assert_close(elite_weights(100 * costs + 5, temperature=1.0, weighting="rescaled"), weights)
    torch.testing.assert_close(weights.sum(1), torch.ones(2))
    torch.testing.assert_close(weights[1], torch.full((3,), 1 / 3))
    torch.testing.assert_close(weights[0, 0] / weights[0, 2], torch.tensor(math.e))


def test_paper_weights_are_a_softmax_of_the_raw_costs():
    costs = torch.tensor([[2.0, 3.0, 7.0], [400.0, 900.0, 901.0]])  # spans 5 and 501, not 1
    for temperature in (1.0, 0.1):
        weights = elite_weights(costs, temperature=temperature, weighting="paper")
        direct = torch.exp(-temperature * costs.double())
        torch.testing.assert_close(weights, (direct / direct.sum(1, keepdim=True)).float())
        rescaled = elite_weights(costs, temperature=temperature, weighting="rescaled")
        assert not torch.allclose(weights, rescaled, atol=1e-3)
    span_one = torch.tensor([[3.0, 3.5, 4.0]])
    torch.testing.assert_close(
        elite_weights(span_one, 1.0, "paper"), elite_weights(span_one, 1.0, "rescaled")
    )
    # a common offset leaves them unchanged, and costs far beyond exp's range stay finite
    torch.testing.assert_close(elite_weights(costs + 1e4, 1.0, "paper"), elite_weights(costs, 1.0, "paper"))
    assert torch.isfinite(elite_weights(costs * 1e3, 1.0, "paper")).all()


def test_shift_advances_the_mean_by_one_step():
    mean = torch.arange(6.0).view(1, 3, 2)
    torch.testing.assert_close(shift(mean), torch.tensor([[[2.0, 3.0], [4.0, 5.0], [0.0, 0.0]]]))


def test_sample_elite_draws_with_the_weights():
    generator = torch.Generator().manual_seed(0)
    draws = 20000
    weights = torch.tensor([[0.7, 0.2, 0.1]]).expand(draws, -1)
    elites = torch.arange(3.0).view(1, 3, 1, 1).expand(draws, -1, -1, -1)
    distribution = Distribution(elites.mean(1), elites.std(1), elites, weights)
    race = torch.empty(draws, 3).exponential_(generator=generator)
    chosen = sample_elite(distribution, race).flatten().long()
    torch.testing.assert_close(torch.bincount(chosen, minlength=3) / draws, weights[0], atol=0.01, rtol=0)


def quadratic_cost(targets):
    """Plans (B, S, H, A) -> (B, S): problem b wants every action at targets[b]."""
    return lambda plans: (plans - targets.view(-1, 1, 1, 1)).pow(2).sum((-2, -1))


def test_mppi_batches_independent_problems():
    generator = torch.Generator().manual_seed(0)
    batch, iterations, samples, horizon, dim = 2, 4, 32, 3, 2
    noise = torch.randn(batch, iterations, samples, horizon, dim, generator=generator)
    race = torch.empty(batch, 8).exponential_(generator=generator)
    mean, std = torch.zeros(batch, horizon, dim), torch.full((batch, horizon, dim), 2.0)
    targets = torch.tensor([0.0, 0.5])
    args = {"rule": RULE._replace(num_elites=8), "fixed": None, "clip": lambda a: a.clamp(-1, 1)}
    plan, final_mean = mppi(quadratic_cost(targets), mean, std, noise, race, **args)
    for b in range(batch):
        alone = slice(b, b + 1)
        plan_b, mean_b = mppi(
            quadratic_cost(targets[alone]), mean[alone], std[alone], noise[alone], race[alone], **args
        )
        torch.testing.assert_close(plan_b, plan[alone])
        torch.testing.assert_close(mean_b, final_mean[alone])
    torch.testing.assert_close(final_mean, targets.view(2, 1, 1).expand(-1, horizon, dim), atol=0.15, rtol=0)


def test_mppi_keeps_fixed_plans_among_the_candidates():
    """A fixed plan at the optimum stays an elite at every iteration and pulls the mean onto it."""
    batch, horizon, dim = 1, 2, 1
    noise = torch.randn(batch, 3, 16, horizon, dim, generator=torch.Generator().manual_seed(1))
    target = torch.tensor([0.7])
    best = torch.full((batch, 4, horizon, dim), 0.7)
    fixed = (best, torch.zeros(batch, 4))
    mean, std = torch.zeros(batch, horizon, dim), torch.full((batch, horizon, dim), 2.0)
    rule = RULE._replace(num_elites=4)
    plan, final_mean = mppi(
        quadratic_cost(target),
        mean,
        std,
        noise,
        torch.ones(batch, 4),
        rule=rule,
        fixed=fixed,
        clip=lambda a: a,
    )
    torch.testing.assert_close(plan, best[:, 0])
    torch.testing.assert_close(final_mean, best[:, 0])
