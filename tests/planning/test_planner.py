"""The planner inside the policy: gradient MPC improves its initial plan, inference mode, batch independence,
reset, and the imagined frames for lerobot-eval's predicted-video hook."""

import pytest
import torch

from lerobot_slotmpc.planning import decode_predicted_latents
from lerobot_slotmpc.planning.gradient import descend
from lerobot_slotmpc.planning.objectives import goal_cost
from lerobot_slotmpc.planning.rollout import rollout_feedback

from ..policy.helpers import random_observation

PLANNERS = [
    ("gradient", "policy"),
    ("gradient", "zeros"),
    ("mppi", "policy"),
    ("mppi", "zeros"),
    ("none", "policy"),
]


def prior_plan(policy, slots, goal, horizon):
    """The initial action source rolled out through the dynamics: the plan gradient MPC starts from."""
    act = policy.planner.initial_action
    offsets = slots.new_zeros(slots.shape[0], horizon, policy.planner.action_dim)
    with torch.no_grad():
        return rollout_feedback(policy.dynamics, lambda s, offset: act(s, goal) + offset, slots, offsets)


def final_cost(policy, slots, goal, actions):
    with torch.no_grad():
        cost = goal_cost(policy.config.objective, policy.scene, goal)
        return cost(policy.dynamics.rollout(slots, actions)[:, -1:])[:, 0]


@pytest.mark.parametrize("plan_init", ["policy", "zeros"])
def test_gradient_mpc_lowers_the_objective_of_its_initial_plan(make_policy, encode, plan_init):
    policy = make_policy(planner="gradient", plan_init=plan_init)
    slots, goal = encode(policy)
    initial, _ = prior_plan(policy, slots, goal, policy.config.gradient_horizon)
    planned = policy.planner.plan(slots, goal)
    assert planned.shape == initial.shape
    assert (final_cost(policy, slots, goal, planned) < final_cost(policy, slots, goal, initial)).all()


@pytest.mark.parametrize(("optimizer", "step_size"), [("sgd", 0.05), ("adam", 0.2), ("normalized", 0.5)])
def test_each_gradient_optimizer_lowers_the_cost_of_the_initial_plan(
    make_policy, encode, optimizer, step_size
):
    policy = make_policy(planner="gradient", gradient_optimizer=optimizer, gradient_step_size=step_size)
    slots, goal = encode(policy)
    initial = policy.planner.initial_plan(slots, goal)
    planned = policy.planner.plan(slots, goal)
    torch.testing.assert_close(initial.cost, final_cost(policy, slots, goal, initial.actions))
    assert (final_cost(policy, slots, goal, planned) < 0.9 * initial.cost).all()


def test_zero_gradient_iterations_return_the_initial_plan(make_policy, encode):
    policy = make_policy(planner="gradient", gradient_iterations=0, gradient_step_size=0.5)
    slots, goal = encode(policy)
    initial = policy.planner.initial_plan(slots, goal)
    assert initial.grad.abs().sum() > 0
    torch.testing.assert_close(policy.planner.plan(slots, goal), initial.actions, rtol=0, atol=0)


def test_rollout_feedback_reuses_a_lent_cache_without_changing_the_rollout(make_policy, encode):
    policy = make_policy()
    slots, goal = encode(policy)
    noise = torch.randn(slots.shape[0], policy.config.mppi_horizon, policy.planner.action_dim)

    def act(state, step_noise):
        return policy.planner.initial_action(state, goal) + step_noise

    cache = policy.dynamics.new_cache()
    with torch.no_grad():
        rollout_feedback(policy.dynamics, act, slots.flip(0), noise, cache)  # another problem first
        buffer = cache[0]._keys.data_ptr()
        lent_actions, lent_last = rollout_feedback(policy.dynamics, act, slots, noise, cache)
        actions, last = rollout_feedback(policy.dynamics, act, slots, noise)
    assert cache[0]._keys.data_ptr() == buffer
    torch.testing.assert_close(lent_actions, actions)
    torch.testing.assert_close(lent_last, last)


def test_descend_takes_clipped_gradient_steps():
    target = torch.tensor([[[0.2, 3.0]]])

    def grad_of(actions):  # of |actions - target|^2
        return 2 * (actions - target)

    actions = torch.zeros(1, 1, 2)
    planned = descend(
        actions,
        grad_of(actions),
        grad_of,
        iterations=2,
        step_size=0.25,
        optimizer="sgd",
        clip=lambda a: a.clamp(-1, 1),
    )
    # a1 = a0 - 0.5 (a0 - t) = (0.1, 1.5) -> clipped (0.1, 1.0); a2 = a1 - 0.5 (a1 - t) = (0.15, 2.0) -> (0.15, 1.0)
    torch.testing.assert_close(planned, torch.tensor([[[0.15, 1.0]]]))


def test_adam_and_normalized_steps():
    """First steps from a plan of two problems whose gradients differ in scale by 100."""
    grad = torch.tensor([[[3.0, -4.0]], [[0.03, 0.04]]])
    actions = torch.zeros(2, 1, 2)
    steps = {
        name: descend(
            actions, grad, None, iterations=1, step_size=0.1, optimizer=name, clip=lambda a: a.clamp(-1, 1)
        )
        for name in ("adam", "normalized")
    }
    # Adam's first step is the step size against each gradient entry's sign; normalized steps have length 0.1
    torch.testing.assert_close(steps["adam"], -0.1 * grad.sign())
    torch.testing.assert_close(steps["normalized"], -0.1 * torch.tensor([[[0.6, -0.8]], [[0.6, 0.8]]]))


@pytest.mark.parametrize("planning_dtype", ["float32", "bfloat16"])
@pytest.mark.parametrize(("planner", "plan_init"), PLANNERS)
def test_select_action_plans_under_inference_mode(make_policy, planner, plan_init, planning_dtype):
    policy = make_policy(planner=planner, plan_init=plan_init, planning_dtype=planning_dtype)
    observation = random_observation()
    with torch.inference_mode():
        for _ in range(2):
            chunk = policy.predict_action_chunk(observation)
    horizon = {"gradient": policy.config.gradient_horizon, "mppi": policy.config.mppi_horizon, "none": 1}
    assert chunk.shape == (2, horizon[planner], 4)
    assert chunk.abs().max() <= 1.0
    assert all(p.grad is None for p in policy.parameters())


def test_bfloat16_planning_follows_the_float32_plan(make_policy, encode):
    """With a step size that moves the plan far, the bfloat16 copies still land close to the float32 plan."""
    plans = {}
    for dtype in ("float32", "bfloat16"):
        policy = make_policy(planner="gradient", planning_dtype=dtype, gradient_step_size=0.05)
        slots, goal = encode(policy)
        plans[dtype] = policy.planner.plan(slots, goal)
    initial, _ = prior_plan(policy, slots, goal, policy.config.gradient_horizon)
    moved = (plans["float32"] - initial).abs().max()
    assert (plans["bfloat16"] - plans["float32"]).abs().max() < 0.1 * moved
    assert all(p.dtype == torch.float32 for p in policy.parameters())  # checkpoints stay float32


def test_reset_refreshes_the_reduced_precision_copies(make_policy):
    policy = make_policy(planning_dtype="bfloat16")
    copy = policy.planner.dynamics
    assert copy is not policy.dynamics and copy.head[1].weight.dtype == torch.bfloat16
    with torch.no_grad():
        policy.dynamics.head[1].weight.add_(1.0)  # e.g. other weights loaded between episodes
    assert policy.planner.dynamics is copy
    policy.reset()
    torch.testing.assert_close(
        policy.planner.dynamics.head[1].weight, policy.dynamics.head[1].weight.bfloat16()
    )


@pytest.mark.parametrize(
    ("planner", "optimizer"),
    [("gradient", "sgd"), ("gradient", "adam"), ("gradient", "normalized"), ("none", "sgd")],
)
def test_deterministic_planners_plan_each_element_as_if_alone(make_policy, encode, planner, optimizer):
    """Also: Adam's moments start afresh at every plan, and normalized steps use each problem's own norm."""
    policy = make_policy(planner=planner, gradient_optimizer=optimizer, gradient_step_size=0.2)
    slots, goal = encode(policy, batch=3)
    batched = policy.planner.plan(slots, goal)
    for b in range(3):
        torch.testing.assert_close(policy.planner.plan(slots[b : b + 1], goal[b : b + 1]), batched[b : b + 1])


def test_mppi_element_does_not_depend_on_the_others(make_policy, encode):
    policy = make_policy(planner="mppi")
    slots, goal = encode(policy)
    other_slots, other_goal = encode(policy, seed=1)
    plans = []
    for second in (slice(1, 2), slice(0, 1)):  # element 0 planned next to two different second problems
        torch.manual_seed(0)
        both = policy.planner.plan(
            torch.cat([slots[:1], other_slots[second]]), torch.cat([goal[:1], other_goal[second]])
        )
        plans.append(both)
        policy.planner.reset()
    torch.testing.assert_close(plans[0][0], plans[1][0])
    assert not torch.allclose(plans[0][1], plans[1][1])


def test_mppi_plans_with_the_configured_weighting(make_policy, encode):
    means = {}
    for weighting in ("paper", "rescaled"):
        policy = make_policy(planner="mppi", mppi_weighting=weighting)
        slots, goal = encode(policy)
        torch.manual_seed(0)
        policy.planner.plan(slots, goal)
        means[weighting] = policy.planner._prev_mean
    assert not torch.allclose(means["paper"], means["rescaled"])


def test_reset_restarts_the_warm_start_and_the_slot_tracking(make_policy):
    policy = make_policy(planner="mppi")
    observation = random_observation()

    def act():
        torch.manual_seed(0)
        with torch.inference_mode():
            return policy.select_action(observation)

    first, warm = act(), act()
    assert not torch.allclose(first, warm)  # the second step starts from the first step's mean and slots
    policy.reset()
    assert policy.planner._prev_mean is None
    assert policy._slots is None and policy._goal_slots is None
    torch.testing.assert_close(act(), first)


def test_imagined_frames_follow_the_predicted_video_contract(make_policy, encode):
    """lerobot-eval concatenates `last_predicted_latents` on dim 2 and decodes them to uint8 (T, H, W, 3)."""
    policy = make_policy(planner="gradient")
    slots, goal = encode(policy)
    latents = []
    with torch.inference_mode():
        for _ in range(3):
            actions = policy.planner.plan(slots, goal)
            latents.append(policy.planner.imagine(slots, actions))
            slots = latents[-1][:, :, 0]
        video = decode_predicted_latents(policy.scene, torch.cat(latents, dim=2))
        expected = policy.scene.decode(slots[:1]).image[0].clamp(0, 1).permute(1, 2, 0) * 255
    assert latents[0].shape == (2, policy.config.num_slots, 1, policy.config.slot_dim)
    assert video.shape == (3, 64, 64, 3) and video.dtype == torch.uint8
    torch.testing.assert_close(video[-1].float(), expected.round(), atol=1, rtol=0)


def test_mppi_prior_samples_are_distinct_noisy_rollouts_of_the_prior(make_policy, encode):
    policy = make_policy(planner="mppi")
    slots, goal = encode(policy)
    cost = goal_cost(policy.config.objective, policy.scene, goal)
    with torch.no_grad():
        plans, costs = policy.planner._prior_plans(slots, goal, cost)
        prior_first = policy.planner.initial_action(slots, goal)
    copies = policy.config.mppi_policy_samples
    assert plans.shape == (2, copies, policy.config.mppi_horizon, 4) and costs.shape == (2, copies)
    assert not torch.allclose(plans[:, 0], plans[:, 1])
    # the first step is the prior's action plus noise of std mppi_min_std
    deviation = plans[:, :, 0] - prior_first[:, None]
    assert deviation.abs().max() < 6 * policy.config.mppi_min_std
