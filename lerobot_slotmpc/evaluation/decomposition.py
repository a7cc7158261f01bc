"""How well a scene model's slots split frames into objects, measured against the simulator's object masks.

    python -m lerobot_slotmpc.evaluation.decomposition --policy-path CKPT --dataset-root EVAL_ROOT [--episodes N]

Each slot's mask is made hard by giving every pixel to the slot with the largest decoded mask (argmax over
slots). Against the dataset's per-pixel object ids (recorded by ``python -m dataset_builders ... --masks``,
the default for ``--split eval``):

- FG-ARI: the adjusted Rand index of the slot assignment over foreground pixels only (SAVi's ``ari_nobg``),
  per frame, averaged over frames; 1 is a perfect split, 0 is chance (e.g. one slot taking every pixel).
  As in SAVi, a frame whose foreground is one object scores 1 if one slot holds it all.
- mBO: per frame, the mean over the foreground objects in view of the best IoU any slot's hard mask has with
  the object's mask, averaged over frames.
- Per-object IoU: each object's best IoU (every object, background and table included), averaged over the
  frames that show it.

Background: the headline scores count only the ``background`` object (pixels of the simulator's static
scenery: floor, walls, sky) as background, so the table is a foreground object like the robot and the task
objects. ``*_table_as_background`` scores treat the table as background too.

Both are measured three times: with every frame encoded afresh (``encode_frame(frame)``), with slots
tracked recursively through each whole episode (``encode_frame(frame, prev_slots)``, ``*_tracked``), as
``select_action`` tracks them with ``slot_tracking_window`` 0 (the paper's), and as this checkpoint's own
``select_action`` tracks them (``*_planned``: its ``slot_tracking_window`` and ``slot_burn_in``, named under
``planning_tracking``; the slots its planner sees, e.g. each frame parsed afresh with a window of 1, as the
Meta-World `cpu` profiles' priors do). As a reference (``*_fixed_masks``), the masks of the first measured
frame, encoded afresh, are scored against every frame: what slot masks that ignore the image score on these
mostly static scenes. Scores near it mean the masks are a fixed layout, not objects found in each frame. For
SAVi, Slot Attention's own assignment of the encoder's feature grid while tracking (``*_attention_tracked``,
resized to the frame by the nearest location) is scored too: which slot the corrector gave each location,
before decoding. For a checkpoint whose mask loss grouped the objects into targets (``savi_mask_groups``),
the targets themselves are scored as if they were slot masks (``*_targets``): the most its slots can score
by learning their targets exactly, e.g. an object that shares a target with a larger one keeps a small
best IoU however well the slots are trained. Beside the masks, ``reconstruction_error_per_object`` (and
``_tracked``) is the decoded frame's squared error (mean over colour channels, pixels in [0, 1]) on each
object's pixels: whether the decoder draws an object at all, e.g. a small cube that a slot's mask covers but
the reconstruction leaves out. The last printed line is the result as one JSON object.
"""

import argparse
import json
import math
from collections.abc import Iterable
from pathlib import Path

import torch
import torch.nn.functional as F  # noqa: N812
from torch import Tensor

from dataset_builders.metadata import MASKS_KEY, load_mask_names

from ..envs.simulators import BACKGROUND, TABLE
from ..models.mask_supervision import group_object_ids
from .command_exit import run_then_exit
from .trajectories import EncodedEpisodes, EpisodeReader, add_episode_arguments, decoded

# Which masks are scored: (suffix of the result's keys, kind of masks, label in the printed table).
MASK_KINDS = (
    ("", "afresh", "encoded afresh"),
    ("_tracked", "tracked", "tracked through episodes"),
    ("_planned", "planned", "tracked as this checkpoint plans"),
    ("_fixed_masks", "fixed", "first frame's masks for every frame (reference)"),
    ("_attention_tracked", "attention", "Slot Attention's assignment, tracked"),
    ("_targets", "targets", "the mask loss's grouped targets as masks (ceiling)"),
)
# Whose decoded frames' error per object is measured: (suffix of the result's key, kind of slots).
RECONSTRUCTED = {"": "afresh", "_tracked": "tracked"}


def contingency(true_ids: Tensor, pred_masks: Tensor, num_ids: int) -> Tensor:
    """Pixel counts (B, num_ids, K): how many pixels of true object i the hard slot masks give to slot k.

    `true_ids` (B, H, W) holds object ids in [0, num_ids); `pred_masks` (B, K, H, W) holds per-slot masks.
    """
    if pred_masks.shape[-2:] != true_ids.shape[-2:]:
        raise ValueError(
            f"slot masks are {tuple(pred_masks.shape[-2:])}, object ids {tuple(true_ids.shape[-2:])}"
        )
    true = F.one_hot(true_ids.flatten(1).long(), num_ids).double()
    pred = F.one_hot(pred_masks.flatten(2).argmax(1), pred_masks.shape[1]).double()
    return true.transpose(1, 2) @ pred


def ari(counts: Tensor) -> Tensor:
    """Adjusted Rand index (B,) of contingency tables (B, I, K); NaN where fewer than two pixels are counted."""
    pairs = lambda x: x * (x - 1)  # noqa: E731 (ordered pairs; the factor 1/2 cancels)
    rows, cols, total = counts.sum(2), counts.sum(1), counts.sum((1, 2))
    index = pairs(counts).sum((1, 2))
    row_pairs, col_pairs = pairs(rows).sum(1), pairs(cols).sum(1)
    expected = row_pairs * col_pairs / pairs(total)
    score = (index - expected) / ((row_pairs + col_pairs) / 2 - expected)
    one_cluster_each = ((rows > 0).sum(1) == 1) & ((cols > 0).sum(1) == 1)
    score = torch.where(one_cluster_each, torch.ones_like(score), score)
    return torch.where(total < 2, torch.full_like(score, math.nan), score)


def best_iou(counts: Tensor) -> Tensor:
    """Best IoU (B, I) of any slot's hard mask with each object, from contingency tables (B, I, K) over all
    pixels; NaN for objects not in the frame."""
    union = counts.sum(2, keepdim=True) + counts.sum(1, keepdim=True) - counts
    best = (counts / union.clamp(min=1)).amax(2)
    return torch.where(counts.sum(2) > 0, best, torch.full_like(best, math.nan))


def _foreground(num_ids: int, background_ids: Iterable[int]) -> list[int]:
    background = set(background_ids)
    return [i for i in range(num_ids) if i not in background]


def _num_ids(true_ids: Tensor, background_ids: Iterable[int]) -> int:
    return max(int(true_ids.max()), *background_ids, 0) + 1


def fg_ari(true_ids: Tensor, pred_masks: Tensor, background_ids: Iterable[int]) -> Tensor:
    """FG-ARI (B,) of slot masks (B, K, H, W) against object ids (B, H, W), ignoring `background_ids` pixels;
    NaN for frames with fewer than two foreground pixels."""
    background_ids = tuple(background_ids)
    num_ids = _num_ids(true_ids, background_ids)
    counts = contingency(true_ids, pred_masks, num_ids)
    return ari(counts[:, _foreground(num_ids, background_ids)])


def mbo(true_ids: Tensor, pred_masks: Tensor, background_ids: Iterable[int]) -> Tensor:
    """mBO (B,): per frame, the mean best IoU of the foreground objects in view; NaN if none is in view."""
    background_ids = tuple(background_ids)
    num_ids = _num_ids(true_ids, background_ids)
    ious = best_iou(contingency(true_ids, pred_masks, num_ids))
    return ious[:, _foreground(num_ids, background_ids)].nanmean(1)


def target_masks(true_ids: Tensor, groups: list[int]) -> Tensor:
    """Hard masks (B, targets, H, W) of the mask loss's targets: object ids (B, H, W) grouped by `groups`."""
    return F.one_hot(group_object_ids(true_ids, groups), max(groups) + 1).movedim(-1, 1)


def object_squared_errors(images: Tensor, frames: Tensor, true_ids: Tensor, num_ids: int) -> Tensor:
    """(2, num_ids): per object id, the summed squared error (mean over colour channels) of decoded images
    (T, 3, H, W) against frames on the object's pixels, and its pixel count."""
    ids = true_ids.flatten().long()
    errors = (images - frames).pow(2).mean(-3).flatten().double()
    return torch.stack(
        [torch.bincount(ids, errors, num_ids), torch.bincount(ids, minlength=num_ids).double()]
    )


def _mean(values: Tensor) -> float | None:
    """Mean over frames, skipping frames where a score is undefined (None if it is undefined everywhere)."""
    mean = values.nanmean()
    return None if mean.isnan() else float(mean)


def decomposition_metrics(episodes: EncodedEpisodes) -> dict:
    """FG-ARI, mBO and per-object IoU of encoded episodes of a dataset with object masks, tracked and
    afresh; definitions in the module docstring."""
    names = mask_names(episodes.reader)
    groups = None if episodes.planning is None else episodes.planning.savi_mask_groups
    tables: dict[str, list[Tensor]] = {}
    squared_errors = {suffix: torch.zeros(2, len(names), dtype=torch.float64) for suffix in RECONSTRUCTED}
    first_masks = None
    for episode in range(episodes.count):
        slots = episodes.slots(episode)
        true_ids = episodes.reader.column(episode, MASKS_KEY).to(episodes.device)  # (T, H, W)
        decodings = {kind: decoded(episodes.scene, slots[kind]) for kind in slots}
        masks = {kind: decoding.slot_masks[:, :, 0] for kind, decoding in decodings.items()}
        episode_frames = episodes.frames(episode)
        for suffix, kind in RECONSTRUCTED.items():
            squared_errors[suffix] += object_squared_errors(
                decodings[kind].image, episode_frames, true_ids, len(names)
            ).cpu()
        first_masks = masks["afresh"][:1] if first_masks is None else first_masks
        masks["fixed"] = first_masks.expand_as(masks["afresh"])
        attention = episodes.attention(episode)
        if attention is not None:
            masks["attention"] = F.interpolate(attention[:, :, 0], size=true_ids.shape[-2:], mode="nearest")
        if groups is not None:
            masks["targets"] = target_masks(true_ids, groups)
        for suffix, kind, _ in MASK_KINDS:
            if kind in masks:
                tables.setdefault(suffix, []).append(contingency(true_ids, masks[kind], len(names)))
    variants = {"": [names.index(BACKGROUND)]}
    if TABLE in names:
        variants["_table_as_background"] = [names.index(BACKGROUND), names.index(TABLE)]
    result = {}
    for suffix, parts in tables.items():
        counts = torch.cat(parts)
        ious = best_iou(counts)
        for variant, background_ids in variants.items():
            foreground = _foreground(len(names), background_ids)
            result[f"fg_ari{suffix}{variant}"] = _mean(ari(counts[:, foreground]))
            result[f"mbo{suffix}{variant}"] = _mean(ious[:, foreground].nanmean(1))
        result[f"per_object_iou{suffix}"] = {
            name: round(float(iou), 4)
            for name, iou in zip(names, ious.nanmean(0), strict=True)
            if not iou.isnan()
        }
    for suffix, (error_sums, pixels) in squared_errors.items():
        result[f"reconstruction_error_per_object{suffix}"] = {
            name: round(float(total / count), 5)
            for name, total, count in zip(names, error_sums, pixels, strict=True)
            if count
        }
    frames = sum(len(part) for part in tables[""])
    result |= {"frames": frames, "episodes": episodes.count, "background": [BACKGROUND]}
    if episodes.planning is not None:
        result["planning_tracking"] = {
            "slot_tracking_window": episodes.planning.slot_tracking_window,
            "slot_burn_in": episodes.planning.slot_burn_in,
        }
    return result


def mask_names(reader: EpisodeReader) -> list[str]:
    """Object names by id of a dataset's masks; a clear error for datasets built without them."""
    if MASKS_KEY not in reader.dataset.features:
        raise ValueError(
            f"{reader.root} has no object masks ('{MASKS_KEY}'): rebuild it with `python -m dataset_builders "
            "... --masks` (the default for --split eval)"
        )
    return load_mask_names(reader.root)


def format_result(result: dict) -> str:
    """A Markdown table of the scores (headline, then with the table as background), then the per-object IoU."""
    variants = ("", "_table_as_background") if "fg_ari_table_as_background" in result else ("",)
    header = ["FG-ARI", "mBO"] + (
        ["FG-ARI, table as background", "mBO, table as background"] * (len(variants) > 1)
    )
    lines = ["| slots | " + " | ".join(header) + " |", "| --- " * (len(header) + 1) + "|"]
    for suffix, _, label in MASK_KINDS:
        if f"fg_ari{suffix}" not in result:
            continue
        scores = [result[f"{name}{suffix}{variant}"] for variant in variants for name in ("fg_ari", "mbo")]
        lines.append(f"| {label} | " + " | ".join("n/a" if v is None else f"{v:.3f}" for v in scores) + " |")
    lines.append(
        f"{result['frames']} frames, {result['episodes']} episode(s); background: {result['background']}"
    )
    if "planning_tracking" in result:
        lines.append(f"tracked as this checkpoint plans: {result['planning_tracking']}")
    for suffix in (suffix for suffix, kind, _ in MASK_KINDS if kind != "fixed"):
        if f"per_object_iou{suffix}" not in result:
            continue
        ious = ", ".join(f"{name} {iou:.3f}" for name, iou in result[f"per_object_iou{suffix}"].items())
        lines.append(f"best IoU per object{suffix.replace('_', ' ')}: {ious}")
    for suffix in RECONSTRUCTED:
        errors = ", ".join(
            f"{name} {error:.4f}"
            for name, error in result[f"reconstruction_error_per_object{suffix}"].items()
        )
        lines.append(f"reconstruction error per object{suffix.replace('_', ' ')} (mean squared): {errors}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_episode_arguments(parser, "a LeRobotDataset with object masks (an eval split)")
    parser.add_argument("--json", type=Path, help="also write the result to this JSON file")
    args = parser.parse_args(argv)
    result = decomposition_metrics(EncodedEpisodes.from_arguments(args, "Measuring decomposition"))
    print(format_result(result))
    if args.json:
        args.json.write_text(json.dumps(result, indent=2))
    print(json.dumps(result))


if __name__ == "__main__":
    run_then_exit(main)
