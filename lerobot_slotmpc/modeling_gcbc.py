"""The GC-BC baseline as a LeRobot policy: behaviour cloning toward hindsight-relabelled goal images."""

import torch
import torch.nn.functional as F  # noqa: N812
from lerobot.policies.pretrained import PreTrainedPolicy
from lerobot.utils.constants import ACTION
from torch import Tensor

from .checkpoint_weights import load_checkpoint
from .configuration_gcbc import GCBCConfig
from .goal_image import GoalPicture, observed_images, timed_first_action
from .models import GoalConditionedPolicy


def hindsight_goals(frames: Tensor, generator: torch.Generator | None = None) -> Tensor:
    """One goal per sample (B, 3, H, W), drawn uniformly from its candidate frames `frames[:, 1:]`."""
    batch, window = frames.shape[:2]
    pick = torch.randint(1, window, (batch,), generator=generator, device=frames.device)
    return frames[torch.arange(batch, device=frames.device), pick]


def _action_dim(config: GCBCConfig) -> int:
    if ACTION not in config.output_features:
        raise ValueError(
            f"GC-BC learns actions, but the dataset has no '{ACTION}' feature. Train it on expert "
            "demonstrations with actions (e.g. built by `python -m dataset_builders ... --kind expert`)."
        )
    return config.output_features[ACTION].shape[0]


class GCBCPolicy(PreTrainedPolicy):
    """Maps the current frame and a goal image to an action; trained on (frame, later frame, action) triples."""

    config_class = GCBCConfig
    name = "gcbc"

    def __init__(self, config: GCBCConfig, **kwargs):
        super().__init__(config)
        config.validate_features()
        self.config = config
        self.goal_picture = GoalPicture(config)  # --policy.goal_image, read now
        self.net = GoalConditionedPolicy(
            image_size=config.image_size,
            channels=config.encoder_channels,
            hidden_dim=config.hidden_dim,
            action_dim=_action_dim(config),
        )

    @classmethod
    def _load_as_safetensor(cls, model, model_file: str, map_location: str, strict: bool):
        """LeRobot's weight loading, with a one-line reason and fix for weights that cannot be used."""
        return load_checkpoint(model, model_file, map_location, strict)

    def get_optim_params(self):
        return self.parameters()

    def reset(self) -> None:
        """Nothing is carried between steps."""

    def forward(self, batch: dict[str, Tensor]) -> tuple[Tensor, dict[str, float]]:
        """Frames (B, 1 + K, 3, H, W): the current frame then its K candidate goals; one goal per sample."""
        frames, key = batch[self.config.image_key], self.config.image_key
        expected = len(self.config.observation_delta_indices)
        if frames.ndim != 5 or frames.shape[1] != expected:
            raise ValueError(
                f"GC-BC trains on '{key}' windows of {expected} frames (the current one and its candidate "
                f"goals), got shape {tuple(frames.shape)}; train it with lerobot-train, which loads them."
            )
        loss = F.mse_loss(self.net(frames[:, 0], hindsight_goals(frames)), batch[ACTION])
        return loss, {"action_loss": loss.item()}

    @torch.no_grad()
    def predict_action_chunk(self, batch: dict[str, Tensor]) -> Tensor:
        """The action (B, 1, A) toward the goal image, within the action bounds."""
        frame, goal = observed_images(self.goal_picture(batch), self.config)
        return self.net(frame, goal).clamp(self.config.action_low, self.config.action_high)[:, None]

    @torch.no_grad()
    def select_action(self, batch: dict[str, Tensor]) -> Tensor:
        """One step toward the goal image: the action (B, A)."""
        return timed_first_action(self, batch)
