"""Helpers for the policy tests: tiny model sizes, a synthetic dataset, and lerobot-train invocations."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import torch
from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from lerobot_slotmpc import SlotMPCConfig, SlotMPCPolicy

TINY = {
    "slot_dim": 16,
    "slot_mlp_dim": 32,
    "encoder_channels": 8,
    "encoder_layers": 2,
    "decoder_channels": 8,
    "transition_mlp_dim": 32,
    "autoencoder_latent_dim": 32,
    "predictor_token_dim": 32,
    "predictor_layers": 1,
    "predictor_heads": 2,
    "predictor_head_dim": 16,
    "predictor_mlp_dim": 64,
    "policy_token_dim": 32,
    "policy_layers": 1,
    "policy_heads": 2,
    "policy_head_dim": 16,
    "policy_mlp_dim": 64,
    "savi_frames": 3,
    "dynamics_horizon": 2,
    "policy_frames": 2,
    "gradient_horizon": 3,
    "mppi_horizon": 3,
    "mppi_samples": 8,
    "mppi_elites": 4,
    "mppi_policy_samples": 2,
    "savi_warmup_steps": 1,
}
ACTION_DIM = 4
IMAGE_SIZE = 64


def tiny_config(actions: bool = True, **overrides) -> SlotMPCConfig:
    """A tiny config with the features of a synthetic dataset (with or without `action`)."""
    config = SlotMPCConfig(**{**TINY, "device": "cpu", "push_to_hub": False, **overrides})
    size = overrides.get("image_size", IMAGE_SIZE)
    config.input_features = {"observation.image": PolicyFeature(FeatureType.VISUAL, (3, size, size))}
    config.output_features = {"action": PolicyFeature(FeatureType.ACTION, (ACTION_DIM,))} if actions else {}
    return config


def trained_policy(**overrides) -> SlotMPCPolicy:
    """A randomly initialised tiny policy whose stages count as trained (for planning and I/O tests)."""
    policy = SlotMPCPolicy(tiny_config(**overrides))
    policy.trained_stages[:] = True
    return policy.eval()


def render(agent: np.ndarray, obstacle: np.ndarray, size: int) -> np.ndarray:
    """A grey scene with a red square (the agent) and a blue square (an object)."""
    image = np.full((size, size, 3), 60, dtype=np.uint8)
    for (y, x), color in ((agent, (220, 40, 40)), (obstacle, (40, 60, 220))):
        y0, x0 = int(y * (size - 8)), int(x * (size - 8))
        image[y0 : y0 + 8, x0 : x0 + 8] = color
    return image


def write_synthetic_dataset(
    root: Path,
    episodes: int = 3,
    length: int = 12,
    size: int = IMAGE_SIZE,
    seed: int = 0,
    with_image=True,
    with_action=True,
    camera: str = "observation.image",
) -> Path:
    """A small LeRobotDataset in the layout of `dataset_builders` (its one camera under `camera`): the agent
    square moves with the action."""
    features = {
        "observation.environment_state": {"dtype": "float32", "shape": (4,), "names": None},
        "next.reward": {"dtype": "float32", "shape": (1,), "names": None},
        "next.success": {"dtype": "bool", "shape": (1,), "names": None},
    }
    if with_action:
        features["action"] = {"dtype": "float32", "shape": (ACTION_DIM,), "names": None}
    if with_image:
        features[camera] = {
            "dtype": "image",
            "shape": (size, size, 3),
            "names": ["height", "width", "channels"],
        }
    dataset = LeRobotDataset.create("local/synthetic", fps=10, features=features, root=root, use_videos=False)
    rng = np.random.default_rng(seed)
    for _ in range(episodes):
        agent, obstacle = rng.uniform(0, 1, 2), rng.uniform(0, 1, 2)
        for _ in range(length):
            action = rng.uniform(-1, 1, ACTION_DIM).astype(np.float32)
            frame = {
                "observation.environment_state": np.concatenate([agent, obstacle]).astype(np.float32),
                "next.reward": np.zeros(1, np.float32),
                "next.success": np.zeros(1, bool),
                "task": "move the red square",
            }
            if with_image:
                frame[camera] = render(agent, obstacle, size)
            if with_action:
                frame["action"] = action
            dataset.add_frame(frame)
            agent = np.clip(agent + 0.1 * action[:2], 0, 1)
        dataset.save_episode()
    dataset.finalize()
    return root


def tiny_cli_overrides() -> list[str]:
    return [f"--policy.{key}={value}" for key, value in TINY.items()]


def lerobot_train(output_dir: Path, dataset_root: Path, *policy_args: str, steps: int = 2):
    """Run the real `lerobot-train` entry point; returns the finished process."""
    command = [
        str(Path(sys.executable).with_name("lerobot-train")),
        *policy_args,
        "--policy.device=cpu",
        "--dataset.repo_id=local/synthetic",
        f"--dataset.root={dataset_root}",
        f"--output_dir={output_dir}",
        f"--steps={steps}",
        "--batch_size=2",
        "--num_workers=0",
        f"--save_freq={steps}",
        "--log_freq=1",
        "--wandb.enable=false",
    ]
    return subprocess.run(command, capture_output=True, text=True, timeout=600)


def train_from_scratch(tmp_path: Path, *policy_args: str, with_image: bool = True, with_action: bool = True):
    """One `lerobot-train` step of a fresh tiny slot_mpc policy on a one-episode synthetic dataset."""
    root = write_synthetic_dataset(
        tmp_path / "data", episodes=1, with_image=with_image, with_action=with_action
    )
    fresh = ["--policy.type=slot_mpc", "--policy.push_to_hub=false", *tiny_cli_overrides()]
    return lerobot_train(tmp_path / "out", root, *fresh, *policy_args, steps=1)


def checkpoint(output_dir: Path) -> Path:
    return output_dir / "checkpoints" / "last" / "pretrained_model"


def random_observation(
    batch: int = 2, size: int = IMAGE_SIZE, seed: int = 0, camera: str = "observation.image"
) -> dict[str, torch.Tensor]:
    generator = torch.Generator().manual_seed(seed)
    return {
        camera: torch.rand(batch, 3, size, size, generator=generator),
        "observation.images.goal": torch.rand(batch, 3, size, size, generator=generator),
    }
