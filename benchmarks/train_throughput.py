"""Training throughput of the SAVi and dynamics stages at the paper's model configuration.

Runs full optimisation steps (forward, backward, gradient clipping, Adam) on random 64x64 clips and prints
frames per second per stage; the last line is one JSON object. Usage:

    python benchmarks/train_throughput.py [--batch-size 64] [--steps 5] [--device cuda]
"""

import argparse
import json
import time

import torch
from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot.utils.constants import OBS_IMAGE

from lerobot_slotmpc import GCBCConfig, GCBCPolicy, SlotMPCConfig, SlotMPCPolicy


def make_policy(
    name: str, device: str = "cpu", action_dim: int = 4, **overrides
) -> SlotMPCPolicy | GCBCPolicy:
    """A policy at the paper's configuration (plus `overrides`): a Slot-MPC stage (all stages marked trained)
    or, for `name="gcbc"`, the GC-BC baseline."""
    if name == "gcbc":
        config = GCBCConfig(device=device, push_to_hub=False, **overrides)
    else:
        config = SlotMPCConfig(stage=name, device=device, push_to_hub=False, **overrides)
    config.input_features = {OBS_IMAGE: PolicyFeature(FeatureType.VISUAL, (3, 64, 64))}
    config.output_features = {"action": PolicyFeature(FeatureType.ACTION, (action_dim,))}
    policy = (GCBCPolicy if name == "gcbc" else SlotMPCPolicy)(config).to(device).train()
    if name != "gcbc":
        policy.trained_stages[:] = True
    return policy


def random_batch(policy, batch_size: int, device: str) -> dict[str, torch.Tensor]:
    """Random 64x64 clips, actions and (where SAVi learns from them) object masks in the shapes the policy's
    training step reads."""
    config = policy.config
    frames = len(config.observation_delta_indices)
    steps = [len(config.action_delta_indices)] if config.action_delta_indices else []
    action_dim = config.output_features["action"].shape[0]
    batch = {
        config.image_key: torch.rand(batch_size, frames, 3, 64, 64, device=device),
        "action": torch.rand(batch_size, *steps, action_dim, device=device) * 2 - 1,
    }
    if config.stage == "savi" and (config.savi_mask_loss_weight or config.savi_attention_mask_loss_weight):
        # Random object ids in the layout of the builders' `--masks`: one id per pixel, six objects.
        batch[config.segmentation_key] = torch.randint(
            0, 6, (batch_size, frames, 64, 64), dtype=torch.uint8, device=device
        )
    return batch


def frames_per_second(stage: str, batch_size: int, steps: int, device: str) -> float:
    policy = make_policy(stage, device)
    optimizer = policy.config.get_optimizer_preset().build(list(policy.get_optim_params()))
    batch = random_batch(policy, batch_size, device)

    def train_step():
        loss, _ = policy(batch)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(policy.get_optim_params(), policy.config.grad_clip_norm)
        optimizer.step()
        optimizer.zero_grad()

    train_step()  # warm-up
    if device == "cuda":
        torch.cuda.synchronize()
    start = time.perf_counter()
    for _ in range(steps):
        train_step()
    if device == "cuda":
        torch.cuda.synchronize()
    frames = batch_size * len(policy.config.observation_delta_indices) * steps
    return frames / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    parser.add_argument("--batch-size", type=int, default=None, help="default: 64 on a GPU, 8 on the CPU")
    parser.add_argument("--steps", type=int, default=3)
    args = parser.parse_args()
    batch_size = args.batch_size or (64 if args.device == "cuda" else 8)
    result = {
        "device": torch.cuda.get_device_name() if args.device == "cuda" else "cpu",
        "batch_size": batch_size,
    }
    for stage in ("savi", "dynamics"):
        result[f"{stage}_frames_per_s"] = round(
            frames_per_second(stage, batch_size, args.steps, args.device), 1
        )
        print(f"{stage}: {result[f'{stage}_frames_per_s']} frames/s (batch {batch_size})", flush=True)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
