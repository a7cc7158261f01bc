"""The LeRobot policy contract: save/load, no batch mutation, fixed action scaling, clear input errors."""

import copy
import json

import pytest
import torch

from lerobot_slotmpc import SlotMPCPolicy, make_slot_mpc_pre_post_processors
from lerobot_slotmpc.config_errors import ConfigError

from .helpers import random_observation, tiny_config, train_from_scratch, trained_policy


def training_batch(config, batch=2, seed=0) -> dict[str, torch.Tensor]:
    generator = torch.Generator().manual_seed(seed)
    frames = len(config.observation_delta_indices)
    out = {
        "observation.image": torch.rand(batch, frames, 3, 64, 64, generator=generator),
        "observation.image_is_pad": torch.zeros(batch, frames, dtype=torch.bool),
    }
    if config.action_delta_indices:
        steps = len(config.action_delta_indices)
        out["action"] = torch.rand(batch, steps, 4, generator=generator) * 2 - 1
        out["action_is_pad"] = torch.zeros(batch, steps, dtype=torch.bool)
    return out


@pytest.mark.parametrize("stage", ["savi", "dynamics", "policy"])
def test_forward_does_not_mutate_the_batch(stage):
    policy = trained_policy(stage=stage).train()
    batch = training_batch(policy.config)
    before = copy.deepcopy(batch)
    loss, info = policy(batch)
    assert torch.isfinite(loss) and all(isinstance(v, float) for v in info.values())
    assert batch.keys() == before.keys()
    for key in batch:
        torch.testing.assert_close(batch[key], before[key], rtol=0, atol=0)


def test_select_action_does_not_mutate_the_observation():
    policy = trained_policy(planner="none")
    observation = random_observation()
    before = copy.deepcopy(observation)
    policy.select_action(observation)
    for key in observation:
        torch.testing.assert_close(observation[key], before[key], rtol=0, atol=0)


def test_padded_steps_do_not_count():
    policy = trained_policy(stage="policy").train()
    batch = training_batch(policy.config)
    batch["action_is_pad"][:, -1] = True
    loss, _ = policy(batch)
    batch["action"][:, -1] = 100.0  # a padded step's target must not change the loss
    torch.testing.assert_close(policy(batch)[0], loss)


@pytest.mark.parametrize("planner", ["none", "gradient", "mppi"])
def test_save_load_gives_identical_outputs(tmp_path, planner):
    policy = trained_policy(planner=planner, stage="dynamics")
    policy.save_pretrained(tmp_path)
    loaded = SlotMPCPolicy.from_pretrained(tmp_path).eval()
    assert loaded.trained_stages.tolist() == [True, True, True]
    batch = training_batch(policy.config)
    torch.testing.assert_close(loaded(batch)[0], policy(batch)[0], rtol=0, atol=0)
    observation = random_observation()
    for step in range(2):  # the second step uses the slots tracked (and MPPI's warm start) from the first
        actions = []
        for model in (policy, loaded):
            torch.manual_seed(step)  # the same MPPI draws for both
            actions.append(model.select_action(observation))
        torch.testing.assert_close(*actions, rtol=0, atol=0)


def test_reset_forgets_tracked_slots_and_goal():
    policy = trained_policy(planner="none")
    policy.select_action(random_observation())
    assert policy._slots is not None and policy._goal_slots is not None
    policy.reset()
    assert policy._slots is None and policy._goal_slots is None


def test_action_scaling_ignores_dataset_statistics():
    """Stages train on datasets with different action statistics; actions must be scaled the same way."""
    config = tiny_config()
    random_stats = {
        "action": {"min": -torch.ones(4), "max": torch.ones(4), "mean": torch.zeros(4), "std": torch.ones(4)}
    }
    expert_stats = {
        "action": {
            "min": torch.zeros(4),
            "max": torch.ones(4) * 0.2,
            "mean": torch.ones(4),
            "std": torch.ones(4) * 0.1,
        }
    }
    action = torch.tensor([[0.5, -0.25, 0.1, 1.0]])
    outputs = []
    for stats in (random_stats, expert_stats):
        pre, post = make_slot_mpc_pre_post_processors(config, dataset_stats=stats)
        outputs.append(
            (pre({"action": action, "observation.image": torch.rand(1, 3, 64, 64)})["action"], post(action))
        )
    for processed in outputs:
        torch.testing.assert_close(processed[0], action)
        torch.testing.assert_close(processed[1], action)


@pytest.mark.parametrize(
    ("field", "value", "choices"),
    [
        ("stage", "world_model", "savi, dynamics, policy"),
        ("slot_init", "gaussian", "learned, sampled"),
        ("transition_norm", "sandwich", "pre, post"),
        ("planning_dtype", "float16", "float32, bfloat16"),
        ("gradient_optimizer", "rmsprop", "sgd, adam, normalized"),
        ("cost_reduction", "max", "sum, mean"),
        ("mppi_weighting", "raw", "paper, rescaled"),
    ],
)
def test_unknown_choice_is_a_clear_error(field, value, choices):
    with pytest.raises(ConfigError, match=f"Unknown {field} '{value}': choose one of {choices}"):
        tiny_config(**{field: value})


def test_missing_goal_image_is_a_clear_error():
    policy = trained_policy(planner="none")
    observation = random_observation()
    del observation["observation.images.goal"]
    with pytest.raises(KeyError, match="needs the goal image under 'observation.images.goal'"):
        policy.select_action(observation)


def test_wrongly_sized_goal_image_is_a_clear_error():
    policy = trained_policy(planner="none")
    observation = random_observation()
    observation["observation.images.goal"] = torch.rand(2, 3, 96, 96)
    with pytest.raises(ValueError, match=r"goal image 'observation.images.goal' has shape \(2, 3, 96, 96\)"):
        policy.select_action(observation)


@pytest.mark.slow
def test_dataset_without_image_feature_is_a_clear_error(tmp_path):
    result = train_from_scratch(tmp_path, with_image=False)
    assert result.returncode != 0
    assert "Policy 'slot_mpc' needs a camera image (a VISUAL input feature)" in result.stderr


def test_planning_log_records_every_call(tmp_path):
    log = tmp_path / "eval" / "planning_times.jsonl"
    policy = trained_policy(planner="gradient", planning_log=str(log))
    for _ in range(3):
        policy.select_action(random_observation(batch=2))
    records = [json.loads(line) for line in log.read_text().splitlines()]
    assert len(records) == 3
    assert all(r["batch_size"] == 2 and r["seconds"] > 0 for r in records)
