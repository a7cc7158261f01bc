"""Does the planning objective count recorded episodes as progress? The goal cost along held-out episodes.

    python -m lerobot_slotmpc.evaluation.goal_progress --policy-path CKPT --dataset-root ROOT [--episodes N]
        [--horizon H] [--set FIELD=VALUE ...]

At every step of each episode, the slots are tracked from the recorded frames as `select_action` tracks them
and the episode's last frame is the goal, parsed as `select_action` parses it from the step's slots; the
step's cost is the planner's objective (the checkpoint's, or with `--set`) between the two. No dynamics or
prior is involved, so a SAVi checkpoint suffices (the whitened metric also needs cOCVP's statistics): it
asks, before anything is trained on the slots, whether a planner that lowers this cost over H steps would
follow the episode. Reported, per episode and as means over episodes:

- progress: the fraction of steps whose cost H steps later (the same goal) is lower than their own; near one
  half, lowering the cost does not follow the recorded episode;
- rise at a quarter: whether the cost a quarter of the way through is above the cost at the start;
- the cost at the start, at a quarter, half and three quarters of the way, and at the last frame.

Use expert episodes (a validation split) so that the recorded episode is the behaviour to follow. The last
line is one JSON object.
"""

import argparse
import json

import torch
from torch import Tensor

from ..config_errors import ConfigError
from ..modeling_slot_mpc import SlotMPCPolicy, parse_goal, track_episode
from ..planning import Planner
from .command_exit import run_then_exit
from .planning_quality import parse_settings, planner_with
from .trajectories import EpisodeReader, add_episode_arguments

FRACTIONS = (0.0, 0.25, 0.5, 0.75, 1.0)  # where along an episode its cost is reported


@torch.no_grad()
def episode_costs(planner: Planner, frames: Tensor, horizon: int) -> tuple[Tensor, Tensor]:
    """Per step t of one episode's frames (T, 3, S, S): the planner's goal cost of its slots and of the slots
    at t + horizon, toward the goal parsed at t ((T,) and (max(T - horizon, 0),))."""
    slots = track_episode(planner.scene, frames[None], planner.config)[0]  # (T, N, D)
    goals = parse_goal(
        planner.scene, frames[-1:].expand(len(frames), -1, -1, -1), slots, planner.config.goal_tracking_steps
    )
    later = torch.cat([slots[horizon:], slots[-1:].expand(min(horizon, len(slots)), -1, -1)])
    costs = planner.goal_cost(goals)(torch.stack([slots, later], dim=1))  # (T, 2)
    return costs[:, 0], costs[: len(slots) - horizon, 1]


def summarize_episode(now: Tensor, later: Tensor) -> dict:
    """The reported numbers (module docstring) of one episode's costs."""
    at = [now[round(f * (len(now) - 1))].item() for f in FRACTIONS]
    return {
        "length": len(now),
        "progress": (later < now[: len(later)]).float().mean().item() if len(later) else None,
        "rise_at_quarter": at[1] > at[0],
        "cost_at": at,
    }


def goal_progress(
    policy: SlotMPCPolicy,
    reader: EpisodeReader,
    settings: dict,
    horizon: int | None,
    episodes: int | None = None,
) -> dict:
    """`summarize_episode` of each of the first `episodes` and their means."""
    count = reader.first_episodes(episodes)
    reader.require_image_size(policy.config.image_size)
    planner = planner_with(policy, settings)  # invalid settings fail first
    config = planner.config
    horizon = config.gradient_horizon if horizon is None else horizon
    if horizon < 1:
        raise ValueError(f"horizon must be at least 1, got {horizon}")
    needed = ("savi", "dynamics") if config.cost_metric == "whitened" else ("savi",)
    policy.require_trained(needed, f"The goal cost with cost_metric={config.cost_metric}")
    rows = []
    with torch.random.fork_rng():
        torch.manual_seed(0)  # the same slot initialisations on every run
        for episode in range(count):
            frames = reader.frames(episode).to(next(policy.parameters()).device)
            rows.append(summarize_episode(*episode_costs(planner, frames, horizon)))
    measured = [row["progress"] for row in rows if row["progress"] is not None]
    return {
        "settings": settings,
        "horizon": horizon,
        "episodes": count,
        "progress": sum(measured) / len(measured) if measured else None,
        "rise_at_quarter": sum(row["rise_at_quarter"] for row in rows),
        "median_cost_at": [
            torch.tensor([row["cost_at"][i] for row in rows]).median().item() for i in range(len(FRACTIONS))
        ],
        "per_episode": rows,
    }


def format_result(result: dict) -> str:
    progress = "none" if result["progress"] is None else f"{100 * result['progress']:.0f}%"
    costs = " / ".join(f"{c:.4g}" for c in result["median_cost_at"])
    return (
        f"{result['episodes']} episodes, horizon {result['horizon']}: cost lower {result['horizon']} steps later "
        f"in {progress} of steps; above the start a quarter of the way in {result['rise_at_quarter']} "
        f"episodes; median cost at 0 / 25 / 50 / 75 / 100%: {costs}"
    )


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__.splitlines()[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=__doc__,
    )
    add_episode_arguments(parser, "a local LeRobotDataset of held-out expert episodes")
    parser.add_argument("--horizon", type=int, help="steps ahead (default: the gradient_horizon)")
    parser.add_argument("--set", nargs="+", default=[], metavar="FIELD=VALUE", help="objective settings")
    args = parser.parse_args(argv)
    try:
        settings = parse_settings(args.set)
    except ValueError as error:
        parser.error(str(error))
    policy = SlotMPCPolicy.from_pretrained(args.policy_path).to(args.device).eval()
    reader = EpisodeReader(args.dataset_root, policy.config.image_key)
    try:
        result = goal_progress(policy, reader, settings, args.horizon, args.episodes)
    except ConfigError as error:
        parser.error(str(error))
    print(format_result(result))
    print(json.dumps(result))


if __name__ == "__main__":
    run_then_exit(main)
