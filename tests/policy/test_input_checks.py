"""What enters select_action is checked (finite, float32 in [0, 1], channel-first, one goal per frame) and
no non-finite action ever leaves it, in Slot-MPC under every planner and in GC-BC."""

import pytest
import torch

from .helpers import random_observation, trained_policy
from .test_gcbc import tiny_gcbc

FRAME, GOAL = "observation.image", "observation.images.goal"
PLANNERS = ["none", "gradient", "mppi"]


POLICIES = [*(f"slot_mpc-{planner}" for planner in PLANNERS), "gcbc"]


def make_policy(name: str):
    """A tiny goal-image policy of the package, ready to act: Slot-MPC with a planner, or GC-BC."""
    return tiny_gcbc().eval() if name == "gcbc" else trained_policy(planner=name.removeprefix("slot_mpc-"))


@pytest.fixture(params=POLICIES)
def policy(request):
    return make_policy(request.param)


@pytest.mark.parametrize("key", [FRAME, GOAL])
@pytest.mark.parametrize("bad", [float("nan"), float("inf")])
def test_a_non_finite_pixel_is_refused_and_does_not_poison_later_steps(policy, key, bad):
    policy.select_action(random_observation(seed=0))
    observation = random_observation(seed=1)
    observation[key][0, 1, 5, 7] = bad
    with pytest.raises(ValueError, match=f"'{key}' contains NaN or inf pixels"):
        policy.select_action(observation)
    assert torch.isfinite(policy.select_action(random_observation(seed=2))).all()


@pytest.mark.parametrize("key", [FRAME, GOAL])
def test_frames_in_0_255_are_refused(policy, key):
    observation = random_observation()
    observation[key] = observation[key] * 255
    with pytest.raises(ValueError, match=rf"'{key}' has values in \[.*\]; .* \[0, 1\] \(.*divide by 255\)"):
        policy.select_action(observation)


@pytest.mark.parametrize(
    ("dtype", "fix"), [(torch.uint8, r"image.float\(\) / 255"), (torch.float64, r"image.float\(\)`")]
)
def test_other_dtypes_are_refused_with_the_conversion(policy, dtype, fix):
    observation = random_observation()
    observation[FRAME] = (observation[FRAME] * (255 if dtype == torch.uint8 else 1)).to(dtype)
    with pytest.raises(TypeError, match=f"'{FRAME}' is a {dtype} tensor; .* Convert it with `{fix}"):
        policy.select_action(observation)


def test_channel_last_frames_are_refused_with_the_permutation(policy):
    observation = random_observation()
    observation[GOAL] = observation[GOAL].permute(0, 2, 3, 1)
    with pytest.raises(
        ValueError, match=r"channel-first\. It is channel-last: pass image.permute\(0, 3, 1, 2\)"
    ):
        policy.select_action(observation)


def test_one_goal_per_batch_element_is_required(policy):
    observation = {FRAME: random_observation(batch=1)[FRAME], GOAL: random_observation(batch=3)[GOAL]}
    with pytest.raises(
        ValueError, match="1 current frame.* but 3 goal image.*one goal image per batch element"
    ):
        policy.select_action(observation)


@pytest.mark.parametrize("planner", PLANNERS)
def test_non_finite_weights_are_named_before_planning(planner):
    policy = trained_policy(planner=planner)
    with torch.no_grad():
        policy.prior.head[1].bias.fill_(float("nan"))
    with pytest.raises(RuntimeError, match="weight prior.head.1.bias of this checkpoint contains NaN or inf"):
        policy.select_action(random_observation())


@pytest.mark.parametrize("name", POLICIES)
def test_a_non_finite_action_never_leaves_select_action(name):
    policy = make_policy(name)
    policy.select_action(random_observation())
    head = policy.prior.head if name != "gcbc" else policy.net.head  # the layers that output the action
    with torch.no_grad():
        head[-1].bias.fill_(float("nan"))  # weights broken in the middle of an episode
    with pytest.raises((RuntimeError, ValueError)) as error:
        policy.select_action(random_observation(seed=1))
    if name in ("slot_mpc-none", "gcbc"):  # the planners raise earlier, on NaN plan costs
        assert "computed a non-finite action from finite inputs" in str(error.value)
