"""Do tracked slots stay valid through a whole episode? Slot norm and reconstruction error by step.

    python -m lerobot_slotmpc.evaluation.tracking --policy-path CKPT --dataset-root ROOT [--episodes N]

SAVi trains on short clips, while `select_action` tracks slots recursively for a whole episode (150-500
steps). For each episode this encodes the frames both ways, tracked (`encode_frame(frame, prev_slots)`) and
each afresh, and reports the mean slot norm and reconstruction error (mean squared, pixels in [0, 1]) at
evenly spaced fractions of the episode, averaged over episodes. Tracked values that grow away from the
afresh ones are drift. The last printed line is the result as one JSON object.
"""

import argparse
import json

import torch
from torch import Tensor

from ..modeling_slot_mpc import SlotMPCPolicy
from ..models.blocks import SceneModel
from .trajectories import EpisodeReader

FRACTIONS = (0.0, 0.25, 0.5, 0.75, 1.0)
_BATCH = 32  # frames encoded or decoded at once


@torch.no_grad()
def slot_norms_and_errors(scene: SceneModel, slots: Tensor, frames: Tensor) -> tuple[Tensor, Tensor]:
    """Mean slot norm (T,) and reconstruction error (T,) of slots (T, N, D) decoded against frames (T, 3, H, W)."""
    images = torch.cat([scene.decode(chunk).image for chunk in slots.split(_BATCH)])
    return slots.norm(dim=-1).mean(-1), (images - frames).pow(2).flatten(1).mean(-1)


@torch.no_grad()
def episode_drift(scene: SceneModel, frames: Tensor) -> dict[str, Tensor]:
    """Per step (T,) of one episode: slot norm and reconstruction error, tracked and encoded afresh."""
    tracked = scene.encode_video(frames[None])[0]
    afresh = torch.cat([scene.encode_frame(chunk) for chunk in frames.split(_BATCH)])
    result = {}
    for name, slots in (("tracked", tracked), ("afresh", afresh)):
        result[f"slot_norm_{name}"], result[f"error_{name}"] = slot_norms_and_errors(scene, slots, frames)
    return result


def tracking_drift(policy: SlotMPCPolicy, dataset_root, episodes: int | None = None) -> dict:
    """`episode_drift` of the first `episodes` episodes (default: all), at `FRACTIONS` of each episode."""
    reader = EpisodeReader(dataset_root, policy.config.image_key)
    reader.require_image_size(policy.config.image_size)
    count = reader.first_episodes(episodes)
    sums: dict[str, Tensor] = {}
    with torch.random.fork_rng():  # sampled slot initialisations draw the same slots on every run
        torch.manual_seed(0)
        for episode in range(count):
            per_step = episode_drift(policy.scene, reader.frames(episode))
            last = len(next(iter(per_step.values()))) - 1
            steps = [round(fraction * last) for fraction in FRACTIONS]
            for name, values in per_step.items():
                sums[name] = sums.get(name, 0) + values[steps]
    result = {name: [round(float(v) / count, 4) for v in total] for name, total in sums.items()}
    return {"fractions": list(FRACTIONS), **result, "episodes": count}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policy-path", required=True, help="a slot_mpc pretrained_model folder")
    parser.add_argument("--dataset-root", required=True, help="a local LeRobotDataset of whole episodes")
    parser.add_argument("--episodes", type=int, default=None, help="first N episodes (default: all)")
    args = parser.parse_args(argv)
    policy = SlotMPCPolicy.from_pretrained(args.policy_path).to("cpu").eval()
    policy.require_trained(("savi",), "Measuring slot tracking")
    print(json.dumps(tracking_drift(policy, args.dataset_root, args.episodes)))


if __name__ == "__main__":
    main()
