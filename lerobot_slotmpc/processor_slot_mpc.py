"""Pre- and post-processing pipelines of the Slot-MPC policy."""

from typing import Any

import torch
from lerobot.processor import PolicyAction, PolicyProcessorPipeline

from .configuration_slot_mpc import SlotMPCConfig
from .image_processor import make_goal_image_pre_post_processors


def make_slot_mpc_pre_post_processors(
    config: SlotMPCConfig, dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None
) -> tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]],
    PolicyProcessorPipeline[PolicyAction, PolicyAction],
]:
    """LeRobot's default pipelines with the camera frame and goal image brought to `image_size`.

    Every normalization mode of Slot-MPC is IDENTITY (images stay in [0, 1], actions in their own bounds),
    so dataset statistics never change what the model sees, whichever stage's dataset they come from.
    """
    return make_goal_image_pre_post_processors(config, dataset_stats)
