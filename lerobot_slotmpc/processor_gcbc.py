"""Pre- and post-processing pipelines of the GC-BC baseline."""

from typing import Any

import torch
from lerobot.processor import PolicyAction, PolicyProcessorPipeline, make_default_pre_post_processors

from .configuration_gcbc import GCBCConfig


def make_gcbc_pre_post_processors(
    config: GCBCConfig, dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None
) -> tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]],
    PolicyProcessorPipeline[PolicyAction, PolicyAction],
]:
    """LeRobot's default pipelines; every normalization mode is IDENTITY, as for Slot-MPC."""
    return make_default_pre_post_processors(config, dataset_stats)
