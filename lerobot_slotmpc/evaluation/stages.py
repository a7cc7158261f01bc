"""How far robosuite episodes got, read off each episode's highest shaped reward (robosuite's staged reward).

Where no run solves an episode, success rates cannot tell runs apart, but the staged reward can: its
stages (reaching, then grasping, lifting, ...) start at fixed values, and below the grasp the reward is the
reaching term alone, reach_scale * (1 - tanh(10 d)), from which the gripper's closest approach d to the
object follows. The values are those of robosuite's Stack and NutAssemblySquare as the slotmpc_robosuite
envs make them (reward_shaping on, reward_scale 1).
"""

import math
import statistics
from dataclasses import dataclass
from pathlib import Path

from .report import episode_metrics


@dataclass(frozen=True)
class StagedReward:
    """The shaped reward of one robosuite task."""

    reach_scale: float  # the reaching term's value at zero distance
    stages: tuple[tuple[str, float], ...]  # each stage after reaching and the reward from which it is reached

    def closest_approach(self, highest_reward: float) -> float:
        """The gripper's closest approach (metres) in an episode that reached no stage, from its reward."""
        if highest_reward >= self.stages[0][1]:
            raise ValueError(
                f"a reward of {highest_reward} reaches stage {self.stages[0][0]}: no distance in it"
            )
        return math.atanh(1 - highest_reward / self.reach_scale) / 10 if highest_reward > 0 else math.inf


STAGED_REWARDS = {
    # Stack: max(reach + grasp, lift + align, stack) / 2, with reach 0.25 (1 - tanh(10 d)), grasp 0.25, lift 1.
    "stack": StagedReward(reach_scale=0.125, stages=(("grasped", 0.125), ("lifted", 0.5))),
    # Square, one nut: max(reach, grasp, lift, hover), with reach 0.1 (1 - tanh(10 d)), grasp 0.35.
    "square_d1": StagedReward(reach_scale=0.1, stages=(("grasped", 0.35),)),
}


def progress_rows(label: str, eval_dir: Path) -> list[dict]:
    """Per task of one lerobot-eval run that has a staged reward: the episodes that reached each stage, the
    mean highest reward, and the median closest approach (episodes that grasped count as 0)."""
    out = []
    for task, metrics in episode_metrics(eval_dir).items():
        staged, rewards = STAGED_REWARDS.get(task), metrics.get("max_rewards")
        if staged is None or not rewards:
            continue
        first_stage = staged.stages[0][1]
        approaches = [0.0 if r >= first_stage else staged.closest_approach(r) for r in rewards]
        out.append(
            {
                "method": label,
                "task": task,
                "successes": sum(map(bool, metrics["successes"])),
                "n": len(rewards),
                "stages": {name: sum(r >= start for r in rewards) for name, start in staged.stages},
                "mean_reward": sum(rewards) / len(rewards),
                "median_approach_m": statistics.median(approaches),
            }
        )
    return out


def format_progress(table: list[dict]) -> str:
    """A Markdown table of `progress_rows` output, one stage column per stage any of its tasks has."""
    stages = list(dict.fromkeys(name for row in table for name in row["stages"]))
    lines = [
        "| method | task | successes/n | "
        + " | ".join(stages)
        + " | mean highest reward | median closest approach |",
        "| --- | --- | --- | " + " | ".join("---" for _ in stages) + " | --- | --- |",
    ]
    for row in table:
        counts = " | ".join(str(row["stages"].get(name, "n/a")) for name in stages)
        approach = row["median_approach_m"]
        distance = "n/a" if math.isinf(approach) else f"{100 * approach:.1f} cm"
        lines.append(
            f"| {row['method']} | {row['task']} | {row['successes']}/{row['n']} | {counts} "
            f"| {row['mean_reward']:.3f} | {distance} |"
        )
    return "\n".join(lines)
