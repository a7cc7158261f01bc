"""Does planning change the plan, and does the model predict a gain? The planner against its initial plan.

    python -m lerobot_slotmpc.evaluation.planning_quality --policy-path CKPT --dataset-root ROOT [--episodes N]
        [--steps-per-episode K] [--set FIELD=VALUE ...] [--compare FIELD=VALUE[,FIELD=VALUE ...] ...]
        [--json PATH]

The problems are held-out frames of recorded episodes (a validation or evaluation split): each episode's first
frame and K-1 more steps spread evenly before its last frame, with the last frame as the goal, as in the
`full` evaluation protocol. Slots are tracked through the episode up to the frame, as `select_action` tracks
them (the setting's slot_tracking_window), and the goal is parsed as `select_action` parses it (the
setting's goal_tracking_steps). Each problem is planned alone (batch 1, MPPI without a warm start).

A setting is the checkpoint's planner config with `--set` applied, then one `--compare` entry; without
`--compare` it is the checkpoint's own. Per setting (any planner) it reports:

- initial and planned cost: the median predicted goal cost, in the setting's objective and reduction, of the
  initial plan (the prior's plan, or zeros with plan_init=zeros, rolled out over the planner's horizon; for
  MPPI the prior's noise-free plan) and of the plan the planner returns;
- reduction: the median over problems of 1 - planned / initial cost;
- action change: the mean and max absolute change of the executed (first) action from the initial plan's,
  and in what fraction of problems it changed at all;
- gradient norm: the mean norm of the cost's gradient with respect to the initial plan (H, A);
- toward the recorded action (the episode's own action at that step; a demonstration on an expert split):
  the mean cosine between the executed action's change and the recorded minus the initial action (0 where
  nothing changed: does the planner correct the prior toward the demonstration?), and the mean distance of
  the initial and of the planned executed action to the recorded one;
- recorded plan preferred: the fraction of problems where the recorded actions over the planner's horizon
  have a lower predicted goal cost than the initial plan (problems too near their episode's end not
  counted): whether the model and objective rank a demonstration above the prior at all; and the recorded
  plan's reduction, the median of 1 - its predicted cost / the initial plan's: how much cheaper than the
  prior the model finds a demonstration, the scale of a gain that is not the model's own error;
- recorded progress: the fraction of problems where the episode's own slots the planner's horizon later
  (tracked from the recorded frames, no model involved) have a lower goal cost than the problem's slots:
  whether the objective itself counts the recorded episode's next steps as progress toward its goal (near
  one half, no planner minimising it can follow the demonstration over that horizon); and its reduction, the
  median of 1 - the later slots' cost / the problem's: how much of the goal cost the recorded episode itself
  removes over one horizon, the scale of what following it gains;
- ms per plan: the median time of one plan (not counting the measurements).

One line per setting, then the result as one JSON object on the last line (with `--json`, also written to
PATH, which `results_doc` reads into a page's planning-quality table).
"""

import argparse
import dataclasses
import json
import math
import time
from collections.abc import Iterable
from pathlib import Path

import torch
import torch.nn.functional as F  # noqa: N812
from torch import Tensor

from ..config_errors import ConfigError
from ..configuration_slot_mpc import SlotMPCConfig
from ..modeling_slot_mpc import SlotMPCPolicy, parse_goal, track_episode
from ..planning import Planner
from .command_exit import run_then_exit
from .trajectories import EpisodeReader

CONFIG_FIELDS = {field.name for field in dataclasses.fields(SlotMPCConfig)}


def parse_settings(pairs: Iterable[str]) -> dict:
    """`FIELD=VALUE` pairs -> config overrides; values are read as JSON (numbers, booleans) or else strings."""
    settings = {}
    for pair in pairs:
        field, sep, value = pair.partition("=")
        if not sep or field not in CONFIG_FIELDS:
            raise ValueError(f"expected FIELD=VALUE with a slot_mpc config field as FIELD, got '{pair}'")
        try:
            settings[field] = json.loads(value)
        except json.JSONDecodeError:
            settings[field] = value
    return settings


def planner_with(policy: SlotMPCPolicy, settings: dict) -> Planner:
    """A planner over the policy's models whose config is the policy's with `settings` (validated) applied."""
    config = dataclasses.replace(policy.config, **settings)
    return Planner(config, scene=policy.scene, dynamics=policy.dynamics, prior=policy.prior)


def toward_recorded(initial: Tensor, planned: Tensor, recorded: Tensor) -> dict[str, Tensor]:
    """Per problem, of executed actions (B, A): the cosine between the planner's change of the action and
    the recorded minus the initial action (0 for no change), and both actions' distances to the recorded."""
    return {
        "recorded_cosine": F.cosine_similarity(planned - initial, recorded - initial, dim=-1),
        "recorded_distance_initial": (initial - recorded).norm(dim=-1),
        "recorded_distance_planned": (planned - recorded).norm(dim=-1),
    }


@torch.no_grad()
def predicted_cost(planner: Planner, slots: Tensor, goal_slots: Tensor, plan: Tensor) -> Tensor:
    """The predicted goal cost (B,) of plans (B, H, A) rolled out by the planner's dynamics from slots."""
    return planner.goal_cost(goal_slots)(planner.dynamics.rollout(slots, plan)[:, -1:])[:, 0]


def recorded_progress(
    planner: Planner, slots: Tensor, goal_slots: Tensor, later: Tensor
) -> dict[str, Tensor]:
    """How much nearer the goal the recorded slots `later` (1, N, D), the planner's horizon after a problem's
    slots (1, N, D), are: `recorded_progress` 1 where their goal cost is lower, else 0, and
    `recorded_progress_reduction` 1 - their cost / the problem's (each (1,); NaN where the episode ends
    before, `later` not finite)."""
    if not later.isfinite().all():
        nan = slots.new_full((1,), torch.nan)
        return {"recorded_progress": nan, "recorded_progress_reduction": nan}
    cost = planner.goal_cost(goal_slots)(torch.stack([slots, later], dim=1))[0]
    return {
        "recorded_progress": (cost[1] < cost[0]).float()[None],
        "recorded_progress_reduction": (1 - cost[1] / cost[0])[None],
    }


def measure(
    planner: Planner,
    slots: Tensor,
    goal_slots: Tensor,
    recorded: Tensor | None = None,
    recorded_slots: Tensor | None = None,
) -> dict[str, Tensor]:
    """Plan each of B problems (slots and goal slots (B, N, D)) alone; per problem: the initial and planned
    costs (B,), the executed action's absolute change (B, A), the initial plan's gradient norm (B,), the
    seconds the plan took (B,), and with the `recorded` actions from each problem's step on (B, L, A; NaN
    past the episode's end) `toward_recorded`'s (B,) values and whether the recorded plan is preferred
    (1 or 0) with its `recorded_plan_reduction` (NaN both where fewer than the planner's horizon of actions
    are recorded). With the episodes' tracked `recorded_slots` from each problem's step on (B, L + 1, N, D;
    NaN past the end), also `recorded_progress`'s two values (B,) over the planner's horizon."""
    rows = []
    recorded = [None] * len(slots) if recorded is None else recorded.split(1)
    later = [None] * len(slots)
    if recorded_slots is not None:
        if recorded_slots.shape[1] <= planner.horizon:
            raise ValueError(
                f"recorded_slots hold {recorded_slots.shape[1]} steps: fewer than 1 + the horizon"
            )
        later = recorded_slots[:, planner.horizon].split(1)
    for one, goal, actions, ahead in zip(slots.split(1), goal_slots.split(1), recorded, later, strict=True):
        planner.reset()
        initial = planner.initial_plan(one, goal)
        start = time.perf_counter()
        planned = planner.plan(one, goal)
        seconds = time.perf_counter() - start
        cost = predicted_cost(planner, one, goal, planned)
        rows.append(
            {
                "initial_cost": initial.cost,
                "planned_cost": cost,
                "action_change": (planned[:, 0] - initial.actions[:, 0]).abs(),
                "gradient_norm": initial.grad.flatten(1).norm(dim=1),
                "seconds": torch.tensor([seconds]),
            }
        )
        if actions is not None:
            rows[-1] |= toward_recorded(initial.actions[:, 0], planned[:, 0], actions[:, 0])
            plan, recorded_cost = actions[:, : planner.horizon], initial.cost.new_full((1,), torch.nan)
            if plan.shape[1] == planner.horizon and plan.isfinite().all():
                recorded_cost = predicted_cost(planner, one, goal, plan)
            preferred = (recorded_cost < initial.cost).float()
            rows[-1]["recorded_plan_preferred"] = preferred.where(recorded_cost.isfinite(), recorded_cost)
            rows[-1]["recorded_plan_reduction"] = 1 - recorded_cost / initial.cost
        if ahead is not None:
            rows[-1] |= recorded_progress(planner, one, goal, ahead)
    return {key: torch.cat([row[key] for row in rows]) for key in rows[0]}


RECORDED = (
    "recorded_cosine",
    "recorded_distance_initial",
    "recorded_distance_planned",
    "recorded_plan_preferred",
    "recorded_progress",
)


# Medians over the problems that count (the relative reductions).
RECORDED_MEDIANS = ("recorded_plan_reduction", "recorded_progress_reduction")


def nan_to_none(value: float) -> float | None:
    """JSON has no NaN: a mean over no problems is null."""
    return None if math.isnan(value) else value


def summarize(measures: dict[str, Tensor]) -> dict[str, float]:
    """The reported numbers (module docstring) of `measure`'s per-problem values."""
    reduction = 1 - measures["planned_cost"] / measures["initial_cost"]
    median = lambda values: values.quantile(0.5).item()  # noqa: E731 (the mean of the middle two if even)
    summary = {
        "initial_cost": median(measures["initial_cost"]),
        "planned_cost": median(measures["planned_cost"]),
        "median_reduction": median(reduction),
        "action_change_mean": measures["action_change"].mean().item(),
        "action_change_max": measures["action_change"].max().item(),
        "changed_fraction": (measures["action_change"] > 0).any(-1).float().mean().item(),
        "gradient_norm_mean": measures["gradient_norm"].mean().item(),
        "ms_per_plan": median(measures["seconds"]) * 1000,
    }
    summary |= {
        f"{key}_mean": nan_to_none(measures[key].nanmean().item()) for key in RECORDED if key in measures
    }
    summary |= {
        key: nan_to_none(measures[key].nanquantile(0.5).item()) for key in RECORDED_MEDIANS if key in measures
    }
    return summary


def problem_steps(length: int, count: int) -> list[int]:
    """`count` steps spread evenly from 0 to before the last of `length` frames (fewer in short episodes)."""
    if length < 2:
        raise ValueError(f"an episode of {length} frame(s) has no step before its goal frame")
    return sorted({i * (length - 1) // count for i in range(count)})


@torch.no_grad()
def held_out_problems(
    policy: SlotMPCPolicy,
    config: SlotMPCConfig,
    reader: EpisodeReader,
    episodes: int,
    steps_per_episode: int,
    plan_length: int,
) -> tuple[Tensor, Tensor, Tensor, list[list[int]]]:
    """Of the problems: the slots tracked as `config` says from each problem's step on (P, plan_length + 1,
    N, D; the problem's own first), goal images (P, 3, S, S) and the recorded actions from each problem's
    step on (P, plan_length, A), both recorded ones NaN past the episode's end; and the steps per episode."""
    device = next(policy.parameters()).device
    slots, goals, actions, steps_taken = [], [], [], []
    for episode in range(episodes):
        frames = reader.frames(episode).to(device)
        steps = problem_steps(len(frames), steps_per_episode)
        tracked = track_episode(policy.scene, frames[None, : steps[-1] + plan_length + 1], config)[0]
        slots.append(torch.stack([after(tracked, step, plan_length + 1) for step in steps]))
        goals.append(frames[-1:].expand(len(steps), -1, -1, -1))
        recorded = reader.actions(episode).to(device)
        actions.append(torch.stack([after(recorded, step, plan_length) for step in steps]))
        steps_taken.append(steps)
    return torch.cat(slots), torch.cat(goals), torch.cat(actions), steps_taken


def after(values: Tensor, step: int, length: int) -> Tensor:
    """values[step : step + length] along the first dim, NaN-padded to `length` past the end."""
    window = values[step : step + length]
    padding = window.new_full((length - len(window), *values.shape[1:]), torch.nan)
    return torch.cat([window, padding])


def planning_quality(
    policy: SlotMPCPolicy,
    dataset_root: str | Path,
    settings: list[dict],
    episodes: int | None = None,
    steps_per_episode: int = 4,
) -> dict:
    """`summarize(measure(...))` of each planner setting (config overrides) on the same held-out problems."""
    reader = EpisodeReader(dataset_root, policy.config.image_key)
    reader.require_image_size(policy.config.image_size)
    count = reader.first_episodes(episodes)
    if steps_per_episode < 1:
        raise ValueError(f"steps_per_episode must be at least 1, got {steps_per_episode}")
    planners = [planner_with(policy, setting) for setting in settings]  # invalid settings fail first
    for setting, planner in zip(settings, planners, strict=True):
        needed = ("savi", "dynamics", "policy") if planner.uses_prior else ("savi", "dynamics")
        policy.require_trained(needed, f"Planning with {setting or 'the checkpoint settings'}")
    results, problems = [], {}  # the problems by the tracking settings (track_episode's), which may change
    with torch.random.fork_rng():  # the same slot initialisations and MPPI draws on every run
        length = max(planner.horizon for planner in planners)
        for setting, planner in zip(settings, planners, strict=True):
            tracking = (planner.config.slot_tracking_window, planner.config.slot_burn_in)
            if tracking not in problems:
                torch.manual_seed(0)
                problems[tracking] = held_out_problems(
                    policy, planner.config, reader, count, steps_per_episode, length
                )
            recorded_slots, goal_images, recorded, steps = problems[tracking]
            slots = recorded_slots[:, 0]
            torch.manual_seed(0)
            goals = parse_goal(policy.scene, goal_images, slots, planner.config.goal_tracking_steps)
            measures = measure(planner, slots, goals, recorded, recorded_slots)
            results.append({"setting": setting, "planner": planner.config.planner, **summarize(measures)})
    return {"problems": len(slots), "episodes": count, "steps": steps, "settings": results}


def format_setting(result: dict) -> str:
    """One human-readable line of a setting's numbers."""
    label = " ".join(f"{k}={v}" for k, v in result["setting"].items()) or "checkpoint settings"
    return (
        f"{label} [{result['planner']}]: cost {result['initial_cost']:.4g} -> {result['planned_cost']:.4g} "
        f"(median reduction {100 * result['median_reduction']:.1f}%), first action changed in "
        f"{format_percent(result['changed_fraction'])} of problems, change mean "
        f"{result['action_change_mean']:.4f} max {result['action_change_max']:.4f}, gradient norm "
        f"{result['gradient_norm_mean']:.4g}, {result['ms_per_plan']:.1f} ms per plan; toward the recorded "
        f"action: cosine {result['recorded_cosine_mean']:.3f}, distance "
        f"{result['recorded_distance_initial_mean']:.4f} -> {result['recorded_distance_planned_mean']:.4f}, "
        f"recorded plan preferred in {format_percent(result['recorded_plan_preferred_mean'])} of problems "
        f"(median reduction {format_percent(result['recorded_plan_reduction'], 1)}), "
        f"recorded progress in {format_percent(result['recorded_progress_mean'])} "
        f"(median reduction {format_percent(result['recorded_progress_reduction'], 1)})"
    )


def format_percent(value: float | None, decimals: int = 0) -> str:
    """A fraction as a percentage, or "none" where no problem counted."""
    return "none" if value is None else f"{100 * value:.{decimals}f}%"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__.splitlines()[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=__doc__,
    )
    parser.add_argument(
        "--policy-path", required=True, help="a slot_mpc checkpoint (pretrained_model folder)"
    )
    parser.add_argument("--dataset-root", required=True, help="a local LeRobotDataset of held-out episodes")
    parser.add_argument("--episodes", type=int, help="use the first N episodes (default: all)")
    parser.add_argument("--steps-per-episode", type=int, default=4, help="problems per episode (default: 4)")
    parser.add_argument(
        "--set", nargs="+", default=[], metavar="FIELD=VALUE", help="planner settings for every setting"
    )
    parser.add_argument(
        "--compare",
        action="append",
        default=[],
        metavar="FIELD=VALUE[,FIELD=VALUE...]",
        help="one setting to report (repeat for more); default: the checkpoint's own",
    )
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--threads", type=int, help="torch.set_num_threads (default: torch's)")
    parser.add_argument("--json", type=Path, help="also write the result to this JSON file")
    args = parser.parse_args(argv)
    try:
        common = parse_settings(args.set)
        settings = [{**common, **parse_settings(entry.split(","))} for entry in args.compare] or [common]
    except ValueError as error:
        parser.error(str(error))
    if args.threads:
        torch.set_num_threads(args.threads)
    policy = SlotMPCPolicy.from_pretrained(args.policy_path).to(args.device).eval()
    try:
        result = planning_quality(policy, args.dataset_root, settings, args.episodes, args.steps_per_episode)
    except ConfigError as error:
        parser.error(str(error))
    for setting in result["settings"]:
        print(format_setting(setting))
    print(json.dumps(result))
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    run_then_exit(main)
