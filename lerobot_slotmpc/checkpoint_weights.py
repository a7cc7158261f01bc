"""Loading a checkpoint's weights into a policy, with a one-line reason and fix when they cannot be used:
an unreadable weights file, weights of other shapes (another action size, other model sizes), or weights the
model has no place for (an override that drops a trained module)."""

import json
import logging
from collections.abc import Callable
from pathlib import Path

from lerobot.configs.policies import PreTrainedConfig
from lerobot.policies.utils import log_model_loading_keys
from lerobot.utils.constants import ACTION
from lerobot.utils.device_utils import resolve_safetensors_device
from safetensors import SafetensorError
from safetensors.torch import load_file
from torch import Tensor, nn


def load_checkpoint(
    model: nn.Module,
    model_file: str,
    map_location: str,
    strict: bool,
    starts_afresh: Callable[[str, dict[str, Tensor], bool], bool] | None = None,
) -> nn.Module:
    """`PreTrainedPolicy._load_as_safetensor` with clear errors. A weight for which `starts_afresh(name,
    weights, shape_differs)` holds is not loaded: its module keeps `model`'s fresh initialisation. Any other
    weight of another shape is an error."""
    weights = read_weights(model_file, resolve_safetensors_device(map_location))
    if starts_afresh is not None:
        own = model.state_dict()
        fresh = [
            name
            for name in weights
            if name in own and starts_afresh(name, weights, weights[name].shape != own[name].shape)
        ]
        weights |= {name: own[name] for name in fresh}
        if fresh:
            logging.info(f"{len(fresh)} weights of {model_file} start afresh (a stage it never trained)")
    mismatched = mismatched_shapes(model, weights)
    if mismatched:
        raise shape_mismatch_error(model, model.config, model_file, weights, mismatched)
    unused = sorted(set(weights) - set(model.state_dict()))
    if unused:
        raise ValueError(
            f"The checkpoint {Path(model_file).parent} has weights this model has no place for ({len(unused)}, "
            f"e.g. {unused[0]}): it was trained with settings that this run's --policy.* overrides change (such "
            "as an input normalisation turned off). Drop those overrides when loading it."
        )
    missing, unexpected = model.load_state_dict(weights, strict=strict)
    log_model_loading_keys(missing, unexpected)
    return model


def read_weights(model_file: str, device: str) -> dict[str, Tensor]:
    try:
        return load_file(model_file, device=device)
    except (SafetensorError, OSError) as error:
        raise OSError(
            f"Cannot read the weights {model_file} ({error}): the file is damaged or incomplete (an interrupted "
            "save, copy or download). Save, copy or download the checkpoint again, or use an earlier one."
        ) from error


def mismatched_shapes(model: nn.Module, weights: dict[str, Tensor]) -> list[str]:
    """Names of the checkpoint's weights whose shapes differ from the model's weights of the same name."""
    own = model.state_dict()
    return [name for name, weight in weights.items() if name in own and weight.shape != own[name].shape]


def shape_mismatch_error(
    model: nn.Module, config: PreTrainedConfig, model_file: str, weights: dict, names: list[str]
) -> ValueError:
    """The error for checkpoint weights `names` that do not fit `model`: another action size, or a model size
    changed by an override."""
    checkpoint = Path(model_file).parent
    action = config.output_features.get(ACTION)
    action_dim = None if action is None else action.shape[0]
    trained_for = _checkpoint_action_dim(checkpoint)
    if trained_for is not None and trained_for != action_dim:
        this_run = f"has no '{ACTION}'" if action is None else f"'s '{ACTION}' has {action_dim} dims"
        return ValueError(
            f"The checkpoint {checkpoint} was trained on {trained_for}-d actions, but this run{this_run}. "
            f"Use data and environments with {trained_for}-d actions (the same robot), or train anew with "
            f"--policy.type={config.type} instead of --policy.path."
        )
    name = names[0]
    return ValueError(
        f"The checkpoint {checkpoint} does not fit this model: its weight {name} has shape "
        f"{tuple(weights[name].shape)} but the model's has {tuple(model.state_dict()[name].shape)}. Drop the "
        "--policy.* overrides of model sizes when continuing from a checkpoint."
    )


def _checkpoint_action_dim(checkpoint: Path) -> int | None:
    """The action size recorded in the checkpoint's config.json, if it records one."""
    try:
        features = json.loads((checkpoint / "config.json").read_text())["output_features"]
        return features[ACTION]["shape"][0]
    except (OSError, KeyError, IndexError, TypeError, ValueError) as error:
        logging.debug(f"no action size in {checkpoint}/config.json: {error}")
        return None
