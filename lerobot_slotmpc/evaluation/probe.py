"""What do the slots hold, and does the prior read it? Linear probes from the tracked slots.

    python -m lerobot_slotmpc.evaluation.probe --policy-path CKPT --dataset-root ROOT [--episodes N]

For each value of the dataset's recorded state (``observation.environment_state``: the hand's and the task
objects' positions, named in the feature) and of its recorded action, a ridge regression from the slots,
tracked through each episode as `select_action` tracks them, is fitted on the frames of the first episodes
and scored on those of the rest, by R² (1: the slots hold the value linearly; 0: no better than its mean;
below 0: worse). Two probes per value: all slots together (concatenated in slot order, which learned slot
initialisations keep from episode to episode) and each slot alone, the best of which is named. Values
constant over the training frames are left out. Where the checkpoint's prior is trained, the prior's own
actions are scored alike on the held-out frames (R² against the recorded actions, on demonstrations: what
it learned to read), from the tracked slots and from each frame's slots parsed afresh. The last printed
line is the result as one JSON object.
"""

import argparse
import json

import torch
from lerobot.utils.constants import ACTION, OBS_ENV_STATE
from torch import Tensor

from ..configuration_slot_mpc import STAGES
from ..modeling_slot_mpc import SlotMPCPolicy, parse_goal
from ..models.policy_net import SlotPolicy
from .command_exit import run_then_exit
from .trajectories import EncodedEpisodes, add_episode_arguments

HELD_OUT_FRACTION = 0.3  # of the episodes, the last ones: the probes are scored there


def ridge_r2(train_x: Tensor, train_y: Tensor, test_x: Tensor, test_y: Tensor, ridge: float) -> Tensor:
    """R² (K,) on the test rows of a ridge regression from features (M, F) to targets (M, K) fitted on the
    training rows; features are standardised by their training statistics, `ridge` weighs the penalty."""
    mean, std = train_x.mean(0), train_x.std(0).clamp(min=1e-6)
    train_x, test_x = (train_x - mean) / std, (test_x - mean) / std
    target_mean = train_y.mean(0)
    gram = train_x.T @ train_x + ridge * torch.eye(train_x.shape[1], dtype=train_x.dtype)
    weights = torch.linalg.solve(gram, train_x.T @ (train_y - target_mean))
    return r2_score(target_mean + test_x @ weights, test_y)


def value_names(episodes: EncodedEpisodes, key: str, default: str) -> list[str]:
    """The names of a recorded feature's values (``default[i]`` where the dataset names none)."""
    feature = episodes.reader.dataset.features.get(key)
    if feature is None:
        raise KeyError(
            f"{episodes.reader.root} has no '{key}' feature to probe for; build the dataset with "
            "`python -m dataset_builders`"
        )
    return feature["names"] or [f"{default}[{i}]" for i in range(feature["shape"][0])]


def r2_score(prediction: Tensor, target: Tensor) -> Tensor:
    """R² (K,) of predictions (M, K) of targets (M, K)."""
    residual = (target - prediction).pow(2).sum(0)
    return 1 - residual / (target - target.mean(0)).pow(2).sum(0).clamp(min=1e-12)


def probe_r2(slots: list[Tensor], states: list[Tensor], held_out: int, ridge: float) -> dict[str, Tensor]:
    """Probes of episodes' states (T, K) from their slots (T, N, D), fitted on all but the last `held_out`
    episodes and scored on those: R² (K,) from all slots, the best single slot's R² (K,) and its index (K,),
    and which of the K values vary over the training frames (the others' entries are meaningless)."""
    split = len(slots) - held_out
    if split < 1 or held_out < 1:
        raise ValueError(f"probes need at least 2 episodes (some to fit, some to score), got {len(slots)}")
    train_x, test_x = torch.cat(slots[:split]).double(), torch.cat(slots[split:]).double()
    train_y, test_y = torch.cat(states[:split]).double(), torch.cat(states[split:]).double()
    per_slot = torch.stack(
        [ridge_r2(train_x[:, n], train_y, test_x[:, n], test_y, ridge) for n in range(train_x.shape[1])]
    )
    best, slot = per_slot.max(0)
    all_slots = ridge_r2(train_x.flatten(1), train_y, test_x.flatten(1), test_y, ridge)
    return {"all_slots": all_slots, "best_slot": best, "slot": slot, "varying": train_y.std(0) > 1e-6}


def slot_probes(
    episodes: EncodedEpisodes,
    held_out_fraction: float = HELD_OUT_FRACTION,
    ridge: float = 1.0,
    prior: SlotPolicy | None = None,
    goal_tracking_steps: int = 0,
) -> dict:
    """`probe_r2` of the recorded state and actions from the tracked slots of encoded episodes, by value
    name; with a `prior`, its actions' R² on the held-out frames from the tracked and the afresh slots (a
    goal-conditioned prior's goal: each episode's last frame, parsed from the slots as `goal_tracking_steps`
    says, as select_action parses a goal image)."""
    action_names = value_names(episodes, ACTION, "action")
    names = value_names(episodes, OBS_ENV_STATE, "state") + action_names
    held_out = max(1, round(held_out_fraction * episodes.count))
    slots = [episodes.slots(episode) for episode in range(episodes.count)]
    values = [
        torch.cat([episodes.reader.column(episode, key) for key in (OBS_ENV_STATE, ACTION)], 1)
        for episode in range(episodes.count)
    ]
    r2 = probe_r2([episode["tracked"].cpu() for episode in slots], values, held_out, ridge)
    result = {
        "r2": {
            name: {
                "all_slots": round(float(r2["all_slots"][k]), 3),
                "best_slot": round(float(r2["best_slot"][k]), 3),
                "slot": int(r2["slot"][k]),
            }
            for k, name in enumerate(names)
            if r2["varying"][k]
        },
        "fit_episodes": episodes.count - held_out,
        "scored_episodes": held_out,
        "scored_frames": sum(len(episode) for episode in values[-held_out:]),
    }
    if prior is not None:
        actions = torch.cat(values[-held_out:])[:, -len(action_names) :]
        scores = {}
        with torch.no_grad():
            for kind in ("tracked", "afresh"):
                predicted = torch.cat(
                    [
                        prior_actions(prior, episodes, episode, slots[episode][kind], goal_tracking_steps)
                        for episode in range(episodes.count - held_out, episodes.count)
                    ]
                )
                scores[kind] = r2_score(predicted.double(), actions.double())
        result["prior_r2"] = {
            name: {kind: round(float(score[k]), 3) for kind, score in scores.items()}
            for k, name in enumerate(action_names)
            if name in result["r2"]
        }
    return result


def prior_actions(
    prior: SlotPolicy, episodes: EncodedEpisodes, episode: int, slots: Tensor, goal_tracking_steps: int
) -> Tensor:
    """The prior's actions (T, A) for an episode's slots (T, N, D); a goal-conditioned prior's goal is the
    episode's last frame, parsed from each step's slots."""
    goal_slots = None
    if prior.goal_conditioned:
        goal = episodes.frames(episode)[-1:].expand(len(slots), -1, -1, -1)
        goal_slots = parse_goal(episodes.scene, goal, slots, goal_tracking_steps)
    return prior(slots, goal_slots).cpu()


def format_result(result: dict) -> str:
    lines = [
        f"R² on {result['scored_frames']} frames of {result['scored_episodes']} held-out episodes "
        f"(fitted on {result['fit_episodes']}):",
        f"{'value':<20} {'all slots':>10} {'best slot':>10}",
    ]
    for name, r2 in result["r2"].items():
        lines.append(f"{name:<20} {r2['all_slots']:>10.3f} {r2['best_slot']:>10.3f} (slot {r2['slot']})")
    if "prior_r2" in result:
        lines.append(f"The prior's actions: {'value':<20} {'tracked':>10} {'afresh':>10}")
        for name, r2 in result["prior_r2"].items():
            lines.append(f"{'':<21}{name:<20} {r2['tracked']:>10.3f} {r2['afresh']:>10.3f}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_episode_arguments(parser, "a LeRobotDataset of whole episodes (an eval split)")
    parser.add_argument("--held-out-fraction", type=float, default=HELD_OUT_FRACTION)
    parser.add_argument("--ridge", type=float, default=1.0, help="weight of the ridge penalty")
    args = parser.parse_args(argv)
    policy = SlotMPCPolicy.from_trained(args.policy_path, ("savi",), "Probing slots", args.device)
    episodes = EncodedEpisodes.of_policy(policy, args.dataset_root, args.episodes)
    prior = policy.prior if policy.trained_stages[STAGES.index("policy")] else None
    result = slot_probes(
        episodes, args.held_out_fraction, args.ridge, prior, policy.config.goal_tracking_steps
    )
    print(format_result(result))
    print(json.dumps(result))


if __name__ == "__main__":
    run_then_exit(main)
