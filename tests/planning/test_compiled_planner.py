"""`compile_planner`: compiled planning passes plan what the eager ones plan, and compile once per shape."""

import pytest
import torch


@pytest.fixture(scope="module")
def compilation():
    """Skip, printing why, where torch.compile cannot build code on this machine (e.g. no C++ compiler)."""
    try:
        torch.compile(lambda x: x * 2, fullgraph=True)(torch.ones(2))
    except Exception as error:  # noqa: BLE001 - any failure to compile means the same here
        print(f"torch.compile is unavailable: {error}")
        pytest.skip(f"torch.compile is unavailable: {type(error).__name__}: {error}")


def plans_of(make_policy, encode, **settings):
    """The first plan of each of two episodes, eager and compiled: {compiled: [plan, plan]}."""
    plans = {}
    for compiled in (False, True):
        policy = make_policy(compile_planner=compiled, **settings)
        slots, goal = encode(policy)
        plans[compiled] = []
        for episode in range(2):
            policy.reset()
            torch.manual_seed(episode)  # MPPI draws the same samples in both
            with torch._dynamo.config.patch(error_on_recompile=episode > 0), torch.inference_mode():
                plans[compiled].append(policy.planner.plan(slots, goal))  # as lerobot-eval plans
    return plans


@pytest.mark.parametrize(
    ("planner", "goal_conditioned"), [("gradient", False), ("mppi", False), ("gradient", True)]
)
def test_compiled_plans_match_the_eager_plans_and_compile_once(
    make_policy, encode, compilation, planner, goal_conditioned
):
    # Horizons of 2: the key/value cache grows once, and compiling takes half as long as at 3 steps.
    horizons = {"gradient_horizon": 2, "mppi_horizon": 2}
    settings = {"planner": planner, "policy_goal_conditioned": goal_conditioned, **horizons}
    plans = plans_of(make_policy, encode, gradient_step_size=0.05, **settings)
    for eager, compiled in zip(plans[False], plans[True], strict=True):
        torch.testing.assert_close(compiled, eager, rtol=1e-4, atol=1e-5)
    if planner == "gradient":  # the plan moved from where it started, so agreeing says something
        policy = make_policy(**settings)
        slots, goal = encode(policy)
        assert (plans[False][0] - policy.planner.initial_plan(slots, goal).actions).abs().max() > 1e-3
