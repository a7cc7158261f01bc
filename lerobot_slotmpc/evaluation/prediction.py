"""Prediction quality of the dynamics model: PSNR, SSIM and (when its weights are on this machine) LPIPS,
and whether it uses its actions.

    python -m lerobot_slotmpc.evaluation.prediction --policy-path CKPT --dataset-root DIR [--horizon H]
        [--seeds episode|clip] [--set FIELD=VALUE ...]

Each episode of the held-out LeRobotDataset is cut into clips of H + 1 frames that overlap by one frame
(starts 0, H, 2H, ...), so every frame after an episode's first is predicted once. The slots are tracked
through the whole episode as `select_action` tracks them (`--seeds episode`, the default; `--set
slot_tracking_window=0 slot_burn_in=8` tracks them as another checkpoint config would), or each clip is
parsed from its own first frame (`--seeds clip`, as cOCVP's training clips without slot_burn_in). cOCVP rolls
a clip's first slots out under its recorded actions, and the decoded frames are compared with the real ones,
per prediction step and on average. Three references bound these scores:
SAVi's own decoding of the slots it tracks through the real clip (what a dynamics model that predicts
those slots exactly scores; a blurrier prediction can score a higher PSNR), the first frame's slots held
still (a model that predicts no motion scores exactly that), and the rollout under another clip's actions.
In slot space, the error against the tracked slots (cOCVP's training target) is reported for the rollout,
the held slots and the other actions. `action_effect` is the rise of the slot error under another clip's
actions, as a fraction of the held slots' error (how far the slots move): about 0 for a model that ignores
its actions, about 1 for one whose every predicted change comes from them.
"""

import argparse
import dataclasses
import json
import math
from pathlib import Path

import torch
import torch.nn.functional as F  # noqa: N812
from torch import Tensor

from ..config_errors import ConfigError
from ..modeling_slot_mpc import SlotMPCPolicy, track_episode
from .command_exit import run_then_exit
from .planning_quality import parse_settings
from .trajectories import EpisodeReader, episode_metadata

# Where the slots a rollout starts from, and its targets, come from: tracked through the whole episode, as
# select_action tracks them ("episode"), or each clip parsed from its own first frame ("clip", the paper's
# training clips).
SEEDS = ("episode", "clip")


def psnr(prediction: Tensor, target: Tensor) -> Tensor:
    """Peak signal-to-noise ratio (dB) per image of (B, C, H, W) batches in [0, 1]."""
    mse = (prediction - target).pow(2).flatten(1).mean(1)
    return 10 * torch.log10(1 / mse)


def ssim(prediction: Tensor, target: Tensor, window: int = 11, sigma: float = 1.5) -> Tensor:
    """Structural similarity (Wang et al., 2004) per image of (B, C, H, W) batches in [0, 1].

    Gaussian-weighted local statistics over `window` x `window` patches (valid positions only), averaged
    over channels and positions.
    """
    channels = prediction.shape[1]
    offsets = torch.arange(window, dtype=prediction.dtype, device=prediction.device) - (window - 1) / 2
    gauss = torch.exp(-offsets.pow(2) / (2 * sigma**2))
    gauss = gauss / gauss.sum()
    kernel = (gauss[:, None] * gauss[None, :]).expand(channels, 1, window, window)

    def local_mean(x: Tensor) -> Tensor:
        return F.conv2d(x, kernel, groups=channels)

    mu_x, mu_y = local_mean(prediction), local_mean(target)
    var_x = local_mean(prediction * prediction) - mu_x.pow(2)
    var_y = local_mean(target * target) - mu_y.pow(2)
    cov = local_mean(prediction * target) - mu_x * mu_y
    c1, c2 = 0.01**2, 0.03**2
    score = ((2 * mu_x * mu_y + c1) * (2 * cov + c2)) / (
        (mu_x.pow(2) + mu_y.pow(2) + c1) * (var_x + var_y + c2)
    )
    return score.flatten(1).mean(1)


def load_lpips(device: str):
    """LPIPS (AlexNet) as a function of two [0, 1] batches, or None and why it is unavailable.

    Nothing is downloaded: it needs the `lpips` package (which ships its linear layers) and torchvision's
    AlexNet weights already in torch's hub cache.
    """
    try:
        import lpips
    except ImportError:
        return None, "LPIPS not computed: the `lpips` package is not installed"
    from torchvision.models import AlexNet_Weights

    weights = Path(torch.hub.get_dir()) / "checkpoints" / Path(AlexNet_Weights.IMAGENET1K_V1.url).name
    if not weights.is_file():
        return None, f"LPIPS not computed: AlexNet weights not found at {weights} (nothing is downloaded)"
    model = lpips.LPIPS(net="alex", verbose=False).to(device).eval()
    return lambda x, y: model(x, y, normalize=True).flatten(), None


@torch.no_grad()
def predict_clip(policy: SlotMPCPolicy, frames: Tensor, actions: Tensor) -> Tensor:
    """Frames (B, H, 3, S, S) predicted from the first of `frames` (B, H + 1, ...), parsed as an episode's
    first frame, under `actions` (B, H, A)."""
    first = track_episode(policy.scene, frames[:, :1], policy.config)[:, 0]
    slots = policy.dynamics.rollout(first, actions)
    return policy.scene.decode(slots).image.clamp(0, 1)


def slot_error(predicted: Tensor, target: Tensor) -> Tensor:
    """Mean squared slot difference per clip and step of (B, H, N, D) slots -> (B, H)."""
    return (predicted - target).pow(2).mean((-2, -1))


def clip_starts(reader: EpisodeReader, horizon: int, max_clips: int | None) -> list[tuple[int, int]]:
    """(episode, first step) of every clip, at most `max_clips`."""
    starts = [
        (episode, start)
        for episode in range(reader.num_episodes)
        for start in range(0, reader.length(episode) - horizon, horizon)
    ]
    return starts[:max_clips]


def clip_scores(
    policy: SlotMPCPolicy,
    clips: Tensor,
    tracked: Tensor,
    actions: Tensor,
    other_actions: Tensor | None,
    metrics: dict,
) -> dict[str, Tensor]:
    """Scores (B, H) of clips (B, H + 1, 3, S, S) whose tracked slots are `tracked` (B, H + 1, N, D):
    `metrics` and the slot error of the rollout from the first slots under the clips' `actions` (B, H, A),
    and the references of the module docstring."""
    batch, horizon = actions.shape[:2]
    target = clips[:, 1:].flatten(0, 1)
    future, held = tracked[:, 1:], tracked[:, :1].expand_as(tracked[:, 1:])

    def frame_scores(slots: Tensor, fns: dict, suffix: str = "") -> dict[str, Tensor]:
        """`fns` of the frames decoded from slots (B, H or 1, N, D); one step is decoded once for all H."""
        decoded = policy.scene.decode(slots).image.clamp(0, 1)
        decoded = decoded.expand(batch, horizon, *decoded.shape[2:]).flatten(0, 1)
        return {name + suffix: fn(decoded, target).view(batch, horizon) for name, fn in fns.items()}

    rollout = policy.dynamics.rollout(tracked[:, 0], actions)
    scores = frame_scores(rollout, metrics) | frame_scores(future, {"psnr": psnr}, "_savi")
    scores |= frame_scores(tracked[:, :1], {"psnr": psnr}, "_held")
    scores |= {"slot_error": slot_error(rollout, future), "slot_error_held": slot_error(held, future)}
    if other_actions is not None:
        other = policy.dynamics.rollout(tracked[:, 0], other_actions)
        scores |= frame_scores(other, {"psnr": psnr}, "_other_actions")
        scores["slot_error_other_actions"] = slot_error(other, future)
    return scores


@torch.no_grad()
def evaluate(
    policy: SlotMPCPolicy,
    reader: EpisodeReader,
    horizon: int,
    max_clips: int | None = None,
    seeds: str = "episode",
) -> dict:
    """Per prediction step and on average over the clips of `reader`'s episodes: PSNR / SSIM (/ LPIPS) of
    the predicted frames and the references (module docstring), slot errors, and the action effect."""
    if seeds not in SEEDS:
        raise ValueError(f"Unknown seeds '{seeds}': choose one of {', '.join(SEEDS)}.")
    if horizon < 1:
        raise ValueError(f"horizon must be at least 1, got {horizon}")
    reader.require_image_size(policy.config.image_size)
    splits = {episode["split"] for episode in episode_metadata(reader.root) or []}
    if "train" in splits:
        raise ValueError(f"{reader.root} is training data; measure prediction quality on a val or eval split")
    starts = clip_starts(reader, horizon, max_clips)
    if not starts:
        raise ValueError(f"no episode of {reader.root} has the {horizon} steps one clip needs")
    device = next(policy.parameters()).device
    lpips_fn, lpips_note = load_lpips(str(device))
    metrics = {"psnr": psnr, "ssim": ssim} | ({"lpips": lpips_fn} if lpips_fn else {})
    actions = {episode: reader.actions(episode).to(device) for episode, _ in starts}
    clip_actions = torch.stack([actions[episode][start : start + horizon] for episode, start in starts])
    # Another clip's actions for every clip: half the clips away, so from another episode where there are two.
    other_actions = clip_actions.roll(len(starts) // 2, dims=0) if len(starts) > 1 else None
    references = ["psnr_savi", "psnr_held", "slot_error", "slot_error_held"]
    references += ["psnr_other_actions", "slot_error_other_actions"] if other_actions is not None else []
    sums = {name: torch.zeros(horizon, dtype=torch.float64) for name in (*metrics, *references)}
    for episode in dict.fromkeys(episode for episode, _ in starts):
        rows = [i for i, (e, _) in enumerate(starts) if e == episode]
        frames = reader.frames(episode).to(device)
        windows = [slice(starts[i][1], starts[i][1] + horizon + 1) for i in rows]
        clips = torch.stack([frames[window] for window in windows])
        if seeds == "episode":
            episode_slots = track_episode(policy.scene, frames[None], policy.config)[0]
            tracked = torch.stack([episode_slots[window] for window in windows])
        else:
            tracked = policy.scene.encode_video(clips)
        others = other_actions[rows] if other_actions is not None else None
        scores = clip_scores(policy, clips, tracked, clip_actions[rows], others, metrics)
        for name, value in scores.items():
            sums[name] += value.double().sum(0).cpu()
    result = {"clips": len(starts), "horizon": horizon, "seeds": seeds, "lpips_note": lpips_note}
    for name, total in sums.items():
        per_step = (total / len(starts)).tolist()
        result[name] = {"mean": math.fsum(per_step) / horizon, "per_step": per_step}
    held_error = result["slot_error_held"]["mean"]
    if other_actions is not None and held_error > 0:
        lost = result["slot_error_other_actions"]["mean"] - result["slot_error"]["mean"]
        result["action_effect"] = lost / held_error
    return result


HEADERS = {
    "psnr": "PSNR",
    "ssim": "SSIM",
    "lpips": "LPIPS",
    "psnr_savi": "PSNR, SAVi reconstruction",
    "psnr_held": "PSNR, slots held still",
    "psnr_other_actions": "PSNR, another clip's actions",
    "slot_error": "slot error",
    "slot_error_held": "slot error, held still",
    "slot_error_other_actions": "slot error, another clip's actions",
}


def format_result(result: dict) -> str:
    """A Markdown table: one row per prediction step, then the mean; then the action effect."""
    names = [name for name in HEADERS if name in result]
    lines = ["| step | " + " | ".join(HEADERS[n] for n in names) + " |", "| --- " * (len(names) + 1) + "|"]
    digits = {n: 5 if n.startswith("slot_error") else 3 for n in names}
    for step in range(result["horizon"]):
        values = [f"{result[n]['per_step'][step]:.{digits[n]}f}" for n in names]
        lines.append(f"| {step + 1} | " + " | ".join(values) + " |")
    lines.append("| mean | " + " | ".join(f"{result[n]['mean']:.{digits[n]}f}" for n in names) + " |")
    lines.append(f"{result['clips']} clips; " + (result["lpips_note"] or "LPIPS computed with AlexNet"))
    if "action_effect" in result:
        lines.append(
            f"Action effect {result['action_effect']:.4f}: the slot error's rise under another clip's "
            "actions, as a fraction of the error of the slots held still (about 0 when the dynamics ignores "
            "actions)."
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--policy-path", required=True, help="a slot_mpc checkpoint (pretrained_model folder)"
    )
    parser.add_argument("--dataset-root", required=True, help="a held-out LeRobotDataset (e.g. a val split)")
    parser.add_argument(
        "--horizon", type=int, help="prediction steps per clip (default: the dynamics_horizon)"
    )
    parser.add_argument("--max-clips", type=int, help="stop after this many clips")
    parser.add_argument(
        "--seeds",
        choices=SEEDS,
        default="episode",
        help="slots tracked through the episode, as select_action has them (default), or each clip parsed "
        "from its own first frame",
    )
    parser.add_argument(
        "--set",
        nargs="+",
        default=[],
        metavar="FIELD=VALUE",
        help="slot_mpc config fields to measure with instead of the checkpoint's, e.g. how the slots are "
        "tracked: slot_tracking_window=0 slot_burn_in=8",
    )
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--json", type=Path, help="also write the result to this JSON file")
    args = parser.parse_args(argv)
    policy = SlotMPCPolicy.from_trained(
        args.policy_path, ("savi", "dynamics"), "Measuring prediction quality", args.device
    )
    try:
        settings = parse_settings(args.set)
        policy.config = dataclasses.replace(policy.config, **settings)
    except (ValueError, ConfigError) as error:
        parser.error(str(error))
    result = evaluate(
        policy,
        EpisodeReader(args.dataset_root, policy.config.image_key),
        args.horizon or policy.config.dynamics_horizon,
        args.max_clips,
        args.seeds,
    )
    print(format_result(result))
    if args.json:
        args.json.write_text(json.dumps(result | {"settings": settings}, indent=2))


if __name__ == "__main__":
    run_then_exit(main)
