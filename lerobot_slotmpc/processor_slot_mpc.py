"""Pre- and post-processing pipelines of the Slot-MPC policy."""

from typing import Any

import torch
from lerobot.processor import PolicyAction, PolicyProcessorPipeline, make_default_pre_post_processors

from .configuration_slot_mpc import SlotMPCConfig


def make_slot_mpc_pre_post_processors(
    config: SlotMPCConfig, dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None
) -> tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]],
    PolicyProcessorPipeline[PolicyAction, PolicyAction],
]:
    """LeRobot's default pipelines (rename, batch, device, normalize / unnormalize, back to CPU).

    Every normalization mode of Slot-MPC is IDENTITY (images stay in [0, 1], actions in their own bounds),
    so dataset statistics never change what the model sees, whichever stage's dataset they come from.
    """
    return make_default_pre_post_processors(config, dataset_stats)
