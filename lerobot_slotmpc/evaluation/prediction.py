"""Prediction quality of the dynamics model: PSNR, SSIM and (when its weights are on this machine) LPIPS.

    python -m lerobot_slotmpc.evaluation.prediction --policy-path CKPT --dataset-root DIR [--horizon H]

Each episode of the held-out LeRobotDataset is cut into clips of H + 1 frames that overlap by one frame
(starts 0, H, 2H, ...), so every frame after an episode's first is predicted once. The first frame of a clip
is parsed into slots, cOCVP rolls them out under the clip's recorded actions, and the decoded frames are
compared with the real ones, per prediction step and on average. As a baseline, the first frame's slots
held still (decoded without rolling out) are scored by PSNR against the same frames: a dynamics model that
predicts no motion scores exactly that.
"""

import argparse
import json
import math
from pathlib import Path

import torch
import torch.nn.functional as F  # noqa: N812
from torch import Tensor

from ..modeling_slot_mpc import SlotMPCPolicy
from .trajectories import EpisodeReader, episode_metadata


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
def predict_clip(policy: SlotMPCPolicy, frames: Tensor, actions: Tensor) -> tuple[Tensor, Tensor]:
    """Frames (B, H, 3, S, S) predicted from the first of `frames` (B, H + 1, ...) under `actions` (B, H, A),
    and the first frame's slots decoded without rolling out, (B, 3, S, S)."""
    slots = policy.scene.encode_frame(frames[:, 0])
    predicted = policy.scene.decode(policy.dynamics.rollout(slots, actions)).image
    return predicted.clamp(0, 1), policy.scene.decode(slots).image.clamp(0, 1)


def evaluate(
    policy: SlotMPCPolicy, reader: EpisodeReader, horizon: int, max_clips: int | None = None
) -> dict:
    """Mean PSNR / SSIM (/ LPIPS) per prediction step and overall on the clips of `reader`'s episodes, and
    the PSNR of the first frame's slots held still (`psnr_held`)."""
    if horizon < 1:
        raise ValueError(f"horizon must be at least 1, got {horizon}")
    reader.require_image_size(policy.config.image_size)
    splits = {episode["split"] for episode in episode_metadata(reader.root) or []}
    if "train" in splits:
        raise ValueError(f"{reader.root} is training data; measure prediction quality on a val or eval split")
    device = next(policy.parameters()).device
    lpips_fn, lpips_note = load_lpips(str(device))
    metrics = {"psnr": psnr, "ssim": ssim} | ({"lpips": lpips_fn} if lpips_fn else {})
    sums = {name: torch.zeros(horizon, dtype=torch.float64) for name in (*metrics, "psnr_held")}
    clips = 0
    for episode in range(reader.num_episodes):
        frames = reader.frames(episode).to(device)
        actions = reader.actions(episode).to(device)
        for start in range(0, len(frames) - horizon, horizon):
            if max_clips is not None and clips >= max_clips:
                break
            predicted, held = predict_clip(
                policy, frames[None, start : start + horizon + 1], actions[None, start : start + horizon]
            )
            target = frames[start + 1 : start + horizon + 1]
            for name, fn in metrics.items():
                sums[name] += fn(predicted[0], target).double().cpu()
            sums["psnr_held"] += psnr(held.expand_as(target), target).double().cpu()
            clips += 1
    if clips == 0:
        raise ValueError(f"no episode of {reader.root} has the {horizon} steps one clip needs")
    result = {"clips": clips, "horizon": horizon, "lpips_note": lpips_note}
    for name, total in sums.items():
        per_step = (total / clips).tolist()
        result[name] = {"mean": math.fsum(per_step) / horizon, "per_step": per_step}
    return result


def format_result(result: dict) -> str:
    """A Markdown table: one row per prediction step, then the mean."""
    names = [name for name in ("psnr", "ssim", "lpips", "psnr_held") if name in result]
    headers = [n.upper() if n != "psnr_held" else "PSNR, slots held still" for n in names]
    lines = ["| step | " + " | ".join(headers) + " |", "| --- " * (len(names) + 1) + "|"]
    for step in range(result["horizon"]):
        lines.append(
            f"| {step + 1} | " + " | ".join(f"{result[n]['per_step'][step]:.3f}" for n in names) + " |"
        )
    lines.append("| mean | " + " | ".join(f"{result[n]['mean']:.3f}" for n in names) + " |")
    lines.append(f"{result['clips']} clips; " + (result["lpips_note"] or "LPIPS computed with AlexNet"))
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
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--json", type=Path, help="also write the result to this JSON file")
    args = parser.parse_args(argv)
    policy = SlotMPCPolicy.from_trained(
        args.policy_path, ("savi", "dynamics"), "Measuring prediction quality", args.device
    )
    result = evaluate(
        policy,
        EpisodeReader(args.dataset_root, policy.config.image_key),
        args.horizon or policy.config.dynamics_horizon,
        args.max_clips,
    )
    print(format_result(result))
    if args.json:
        args.json.write_text(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
