"""Pre- and post-processing pipelines of the GC-BC baseline."""

from typing import Any

import torch
from lerobot.processor import PolicyAction, PolicyProcessorPipeline

from .configuration_gcbc import GCBCConfig
from .image_processor import make_goal_image_pre_post_processors


def make_gcbc_pre_post_processors(
    config: GCBCConfig, dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None
) -> tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]],
    PolicyProcessorPipeline[PolicyAction, PolicyAction],
]:
    """The pipelines of Slot-MPC: images brought to `image_size`, every normalization mode IDENTITY."""
    return make_goal_image_pre_post_processors(config, dataset_stats)
