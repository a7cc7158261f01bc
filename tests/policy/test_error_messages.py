"""The plugin's own reason and fix reach the user: config validation through every way LeRobot builds a config,
a dataset without actions, checkpoints for another action size, and an unreadable weights file."""

import json
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from lerobot.configs.types import FeatureType, PolicyFeature

from lerobot_slotmpc import GCBCPolicy, SlotMPCConfig, SlotMPCPolicy

from .helpers import ACTION_DIM, tiny_config, train_from_scratch, trained_policy
from .test_gcbc import tiny_gcbc

LEROBOT_TRAIN = str(Path(sys.executable).with_name("lerobot-train"))


def last_lines(command: list[str]) -> str:
    """The last lines a user sees of a command that must fail."""
    result = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert result.returncode != 0
    return "\n".join(result.stderr.strip().splitlines()[-3:])


@pytest.mark.slow
@pytest.mark.parametrize("way", ["--policy.type", "--policy.path", "--config_path"])
def test_config_validation_reaches_the_last_lines_whichever_way_the_config_is_built(tmp_path, way):
    if way == "--policy.type":
        args = ["--policy.type=slot_mpc", "--policy.planner=bogus", "--dataset.repo_id=local/x"]
        message = "Unknown planner 'bogus': choose one of gradient, mppi, none."
    elif way == "--policy.path":
        SlotMPCConfig().save_pretrained(tmp_path / "checkpoint")
        args = [f"--policy.path={tmp_path / 'checkpoint'}", "--policy.gradient_iterations=-1"]
        args.append("--dataset.repo_id=local/x")
        message = "gradient_iterations must be at least 0, got -1."
    else:
        config = {"dataset": {"repo_id": "local/x"}, "policy": {"type": "slot_mpc", "mppi_elites": 100}}
        (tmp_path / "train.json").write_text(json.dumps(config))
        args = [f"--config_path={tmp_path / 'train.json'}"]
        message = "mppi_elites (100) must not exceed mppi_samples (64)."
    assert message in last_lines([LEROBOT_TRAIN, *args])


@pytest.mark.slow
def test_stage_savi_trains_on_a_dataset_without_actions(tmp_path):
    result = train_from_scratch(tmp_path, "--policy.stage=savi", with_action=False)
    assert result.returncode == 0, result.stderr[-4000:]
    savi = tmp_path / "out" / "checkpoints" / "last" / "pretrained_model"
    # The next stage learns from actions: its untrained modules start afresh at the data's action size.
    config = tiny_config(stage="dynamics")
    policy = SlotMPCPolicy.from_pretrained(savi, config=config)
    assert policy.trained_stages.tolist() == [True, False, False]
    assert policy.dynamics.action_proj.in_features == ACTION_DIM
    saved = SlotMPCPolicy.from_pretrained(savi, config=tiny_config(stage="savi", actions=False))
    for a, b in zip(saved.scene.state_dict().values(), policy.scene.state_dict().values(), strict=True):
        torch.testing.assert_close(a, b, rtol=0, atol=0)


@pytest.mark.parametrize("stage", ["dynamics", "policy"])
def test_a_stage_that_learns_from_actions_names_the_missing_feature(stage):
    with pytest.raises(
        ValueError, match=f"Stage '{stage}' learns from actions, but the dataset has no 'action'"
    ):
        SlotMPCPolicy(tiny_config(stage=stage, actions=False))


def test_gcbc_without_actions_names_the_missing_feature():
    config = tiny_gcbc().config
    config.output_features = {}
    with pytest.raises(ValueError, match="GC-BC learns actions, but the dataset has no 'action' feature"):
        GCBCPolicy(config)


def with_action_dim(config, dim: int):
    config.output_features = {"action": PolicyFeature(FeatureType.ACTION, (dim,))}
    return config


def test_trained_weights_for_another_action_size_give_the_reason_and_fix(tmp_path):
    trained_policy().save_pretrained(tmp_path)  # every stage trained, 4-d actions
    with pytest.raises(ValueError, match=r"trained on 4-d actions, but this run's 'action' has 7 dims\. Use"):
        SlotMPCPolicy.from_pretrained(tmp_path, config=with_action_dim(tiny_config(), 7))


def test_untrained_stages_of_another_action_size_start_afresh(tmp_path):
    savi = SlotMPCPolicy(tiny_config())
    savi.trained_stages[0] = True
    savi.save_pretrained(tmp_path)
    policy = SlotMPCPolicy.from_pretrained(tmp_path, config=with_action_dim(tiny_config(stage="dynamics"), 7))
    assert policy.dynamics.action_proj.in_features == 7 and policy.prior.head[-1].out_features == 7


def test_untrained_stages_start_from_the_loading_policys_initialisation(tmp_path):
    savi = SlotMPCPolicy(tiny_config())  # its dynamics head at PyTorch's default initialisation
    savi.trained_stages[0] = True
    savi.save_pretrained(tmp_path)
    policy = SlotMPCPolicy.from_pretrained(
        tmp_path, config=tiny_config(stage="dynamics", predictor_zero_init_head=True)
    )
    assert not policy.dynamics.head[-1].weight.any()
    for a, b in zip(savi.scene.state_dict().values(), policy.scene.state_dict().values(), strict=True):
        torch.testing.assert_close(a, b, rtol=0, atol=0)


def test_gcbc_for_another_action_size_gives_the_reason_and_fix(tmp_path):
    tiny_gcbc().save_pretrained(tmp_path)
    with pytest.raises(ValueError, match=r"trained on 4-d actions, but this run's 'action' has 7 dims"):
        GCBCPolicy.from_pretrained(tmp_path, config=with_action_dim(tiny_gcbc().config, 7))


@pytest.mark.parametrize("make", [trained_policy, tiny_gcbc], ids=["slot_mpc", "gcbc"])
def test_a_truncated_weights_file_gives_the_reason_and_fix(tmp_path, make):
    policy = make()
    policy.save_pretrained(tmp_path)
    weights = tmp_path / "model.safetensors"
    weights.write_bytes(weights.read_bytes()[:1000])
    with pytest.raises(OSError, match="model.safetensors .*: the file is damaged or incomplete"):
        type(policy).from_pretrained(tmp_path, config=policy.config)
