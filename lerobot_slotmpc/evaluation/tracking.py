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

from ..models.blocks import SceneModel
from .command_exit import run_then_exit
from .trajectories import EncodedEpisodes, add_episode_arguments, decoded

FRACTIONS = (0.0, 0.25, 0.5, 0.75, 1.0)


@torch.no_grad()
def slot_norms_and_errors(scene: SceneModel, slots: Tensor, frames: Tensor) -> tuple[Tensor, Tensor]:
    """Mean slot norm (T,) and reconstruction error (T,) of slots (T, N, D) decoded against frames (T, 3, H, W)."""
    images = decoded(scene, slots).image
    return slots.norm(dim=-1).mean(-1), (images - frames).pow(2).flatten(1).mean(-1)


def episode_drift(scene: SceneModel, frames: Tensor, slots: dict[str, Tensor]) -> dict[str, Tensor]:
    """Per step (T,) of one episode: slot norm and reconstruction error of its slots, tracked and afresh."""
    result = {}
    for name in ("tracked", "afresh"):
        result[f"slot_norm_{name}"], result[f"error_{name}"] = slot_norms_and_errors(
            scene, slots[name], frames
        )
    return result


def tracking_drift(episodes: EncodedEpisodes) -> dict:
    """`episode_drift` of encoded episodes at `FRACTIONS` of each episode, averaged over the episodes."""
    sums: dict[str, Tensor] = {}
    for episode in range(episodes.count):
        frames = episodes.frames(episode)
        per_step = episode_drift(episodes.scene, frames, episodes.slots(episode))
        steps = [round(fraction * (len(frames) - 1)) for fraction in FRACTIONS]
        for name, values in per_step.items():
            sums[name] = sums.get(name, 0) + values[steps]
    result = {name: [round(float(v) / episodes.count, 4) for v in total] for name, total in sums.items()}
    return {"fractions": list(FRACTIONS), **result, "episodes": episodes.count}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_episode_arguments(parser, "a local LeRobotDataset of whole episodes")
    args = parser.parse_args(argv)
    print(json.dumps(tracking_drift(EncodedEpisodes.from_arguments(args, "Measuring slot tracking"))))


if __name__ == "__main__":
    run_then_exit(main)
