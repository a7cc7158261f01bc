"""The GC-BC baseline's network: a CNN over the current frame stacked with the goal image."""

import torch
from torch import Tensor, nn

from .blocks import downsampling_encoder


class GoalConditionedPolicy(nn.Module):
    """Regresses an action from the current frame and the goal image, stacked as 6 input channels."""

    def __init__(self, *, image_size: int, channels: int, hidden_dim: int, action_dim: int):
        super().__init__()
        self.encoder = downsampling_encoder(6, channels, image_size, hidden_dim)
        self.head = nn.Sequential(
            nn.ReLU(), nn.Linear(hidden_dim, hidden_dim), nn.ReLU(), nn.Linear(hidden_dim, action_dim)
        )

    def forward(self, frame: Tensor, goal: Tensor) -> Tensor:
        """Frames and goals (B, 3, H, W) in [0, 1] -> actions (B, A)."""
        return self.head(self.encoder(torch.cat([frame, goal], dim=1)))
