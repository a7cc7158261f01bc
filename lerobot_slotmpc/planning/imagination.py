"""Imagined frames for lerobot-eval's predicted-video hook (`last_predicted_latents`, concatenated on dim 2)."""

import torch
from torch import Tensor

from ..models import SceneModel


def decode_predicted_latents(scene: SceneModel, latents: Tensor, chunk: int = 32) -> Tensor:
    """Predicted slots (B, N, T, D), time on dim 2, -> the first environment's frames, uint8 (T, H, W, 3).

    Decodes `chunk` time steps at a time so long episodes fit in memory.
    """
    slots = latents[0].transpose(0, 1)  # (T, N, D)
    images = torch.cat([scene.decode(part).image for part in slots.split(chunk)])
    return (images.clamp(0, 1) * 255).round().to(torch.uint8).permute(0, 2, 3, 1).cpu()
