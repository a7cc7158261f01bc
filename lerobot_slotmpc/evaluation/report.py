"""The results table: success rates with Wilson 95% intervals and planning time, from lerobot-eval outputs.

    python -m lerobot_slotmpc.evaluation.report [LABEL=]EVAL_DIR [[LABEL=]EVAL_DIR ...] [--paired A B]

Each EVAL_DIR is a lerobot-eval ``--output_dir``. Its ``eval_info.json`` gives one row per task (the slotmpc_*
envs name their task group after the task); the method column is LABEL, or the directory name. Planning time is
read from ``EVAL_DIR/planning_times.jsonl`` (one JSON object with ``seconds`` per planning call) when the
policy wrote one, and shown as n/a otherwise: eval_info.json's timings include simulation and rendering, so
they are not passed off as planning time. The mean over episodes of each episode's highest reward shows how
far runs that fail got (robosuite's staged reward, Meta-World's dense one). ``--paired A B`` adds, for two
runs on the same evaluation episodes, how many episodes only one of them solved in each direction with the
exact McNemar p-value, and in how many each reached the higher highest reward with the sign test's p-value
(which tells runs apart where neither solves an episode).
"""

import argparse
import json
import math
from pathlib import Path

PLANNING_TIMES_FILE = "planning_times.jsonl"
PAIRED_CAPTION = (
    "Two runs on the same evaluation episodes (where one ran fewer, on those: the first episodes of both): "
    "episodes both, only one or neither solved, and the two-sided exact McNemar p-value of the difference (a "
    "binomial test of the discordant episodes); then the episodes in which each run's highest reward was the "
    "higher one (ties left out) and the two-sided sign test of those counts, which tells runs apart where "
    "neither solves an episode (n/a where a run, or a page written before these columns, has none)."
)


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (z = 1.96: 95%)."""
    if n <= 0:
        raise ValueError(f"the number of episodes must be positive, got {n}")
    if not 0 <= successes <= n:
        raise ValueError(f"successes must lie in [0, {n}], got {successes}")
    p = successes / n
    denominator = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denominator
    half_width = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denominator
    return max(0.0, centre - half_width), min(1.0, centre + half_width)


def planning_ms_per_step(eval_dir: Path) -> tuple[float, int] | None:
    """Mean planning time per call in milliseconds and the most environments one call planned for (batched
    evaluation plans for all of them at once), or None when the run recorded none."""
    path = eval_dir / PLANNING_TIMES_FILE
    if not path.is_file():
        return None
    records = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    if not records:
        return None
    seconds = sum(record["seconds"] for record in records)
    return 1000 * seconds / len(records), max(record.get("batch_size", 1) for record in records)


def episode_metrics(eval_dir: Path) -> dict[str, dict[str, list]]:
    """Per task of a lerobot-eval run, its per-episode metrics (successes, max_rewards, ...) in run order."""
    info_path = eval_dir / "eval_info.json"
    if not info_path.is_file():
        raise FileNotFoundError(f"{info_path} not found: pass lerobot-eval output directories")
    return {task["task_group"]: task["metrics"] for task in json.loads(info_path.read_text())["per_task"]}


def rows(label: str, eval_dir: Path) -> list[dict]:
    """One row per task of one lerobot-eval run."""
    planning_ms, planning_batch = planning_ms_per_step(eval_dir) or (None, 1)
    out = []
    for task, metrics in episode_metrics(eval_dir).items():
        successes, max_rewards = metrics["successes"], metrics.get("max_rewards")
        k, n = sum(map(bool, successes)), len(successes)
        low, high = wilson_interval(k, n)
        out.append(
            {
                "method": label,
                "task": task,
                "successes": k,
                "n": n,
                "rate": k / n,
                "ci": (low, high),
                "max_reward": sum(max_rewards) / len(max_rewards) if max_rewards else None,
                "planning_ms": planning_ms,
                "planning_batch": planning_batch,
            }
        )
    return out


def format_table(table: list[dict]) -> str:
    """A Markdown table of `rows` output."""
    lines = [
        "| method | task | successes/n | rate | Wilson 95% CI | mean max reward | planning ms/step |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for row in table:
        low, high = row["ci"]
        reward = "n/a" if row["max_reward"] is None else f"{row['max_reward']:.2f}"
        planning = "n/a" if row["planning_ms"] is None else f"{row['planning_ms']:.1f}"
        if row.get("planning_batch", 1) > 1:
            planning += f" (calls for {row['planning_batch']} envs)"
        lines.append(
            f"| {row['method']} | {row['task']} | {row['successes']}/{row['n']} | {row['rate']:.2f} "
            f"| [{low:.2f}, {high:.2f}] | {reward} | {planning} |"
        )
    return "\n".join(lines)


def sign_test(wins_a: int, wins_b: int) -> float:
    """Two-sided exact sign test: the episodes where the runs differ tested against a fair coin (on the
    episodes only one of them solved, this is the exact McNemar test)."""
    n = wins_a + wins_b
    tail = sum(math.comb(n, i) for i in range(min(wins_a, wins_b) + 1)) / 2**n
    return min(1.0, 2 * tail)


def paired_rows(a: tuple[str, Path], b: tuple[str, Path]) -> list[dict]:
    """Two runs on the same episodes, per task both ran: how many episodes both, only one or neither solved,
    with the exact McNemar p-value of the difference, and in how many episodes each run's highest reward was
    the higher one (ties left out), with the sign test's p-value (None where a run recorded no rewards).

    lerobot-eval seeds episode i of every run alike (its start seed plus i, whatever the batch size), so a
    run of fewer episodes is compared with the other on its episodes, the first ones of both."""
    (label_a, dir_a), (label_b, dir_b) = a, b
    metrics_a, metrics_b = episode_metrics(dir_a), episode_metrics(dir_b)
    out = []
    for task in [task for task in metrics_a if task in metrics_b]:
        episodes = min(len(metrics_a[task]["successes"]), len(metrics_b[task]["successes"]))
        successes_a, successes_b = (m[task]["successes"][:episodes] for m in (metrics_a, metrics_b))
        pairs = [(bool(x), bool(y)) for x, y in zip(successes_a, successes_b, strict=True)]
        only_a = sum(x and not y for x, y in pairs)
        only_b = sum(y and not x for x, y in pairs)
        both = sum(x and y for x, y in pairs)
        row = {
            "a": label_a,
            "b": label_b,
            "task": task,
            "both": both,
            "only_a": only_a,
            "only_b": only_b,
            "neither": len(pairs) - both - only_a - only_b,
            "p_value": sign_test(only_a, only_b),
            "higher_a": None,
            "higher_b": None,
            "reward_p_value": None,
        }
        rewards_a, rewards_b = (m[task].get("max_rewards", [])[:episodes] for m in (metrics_a, metrics_b))
        if rewards_a and rewards_b:
            higher_a = sum(x > y for x, y in zip(rewards_a, rewards_b, strict=True))
            higher_b = sum(y > x for x, y in zip(rewards_a, rewards_b, strict=True))
            row |= {
                "higher_a": higher_a,
                "higher_b": higher_b,
                "reward_p_value": sign_test(higher_a, higher_b),
            }
        out.append(row)
    return out


def format_paired(table: list[dict]) -> str:
    """A Markdown table of `paired_rows` output."""
    lines = [
        "| A | B | task | both solved | only A | only B | neither | exact McNemar p "
        "| reward higher in A | reward higher in B | reward sign test p |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for row in table:
        rewards = (
            "| n/a | n/a | n/a"
            if row["reward_p_value"] is None
            else f"| {row['higher_a']} | {row['higher_b']} | {row['reward_p_value']:.3g}"
        )
        lines.append(
            f"| {row['a']} | {row['b']} | {row['task']} | {row['both']} | {row['only_a']} | {row['only_b']} "
            f"| {row['neither']} | {row['p_value']:.3g} {rewards} |"
        )
    return "\n".join(lines)


def parse_run(argument: str) -> tuple[str, Path]:
    label, sep, path = argument.partition("=")
    if not sep:
        path = argument
        label = Path(argument).resolve().name
    return label, Path(path)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", metavar="[LABEL=]EVAL_DIR", help="lerobot-eval output directories")
    parser.add_argument(
        "--paired",
        nargs=2,
        action="append",
        default=[],
        metavar=("LABEL_A", "LABEL_B"),
        help="also compare two of the runs episode by episode (both on the same evaluation episodes); "
        "repeatable",
    )
    args = parser.parse_args(argv)
    runs = dict(parse_run(run) for run in args.runs)
    print(format_table([row for label, eval_dir in runs.items() for row in rows(label, eval_dir)]))
    unknown = [label for pair in args.paired for label in pair if label not in runs]
    if unknown:
        parser.error(f"--paired names {unknown}, which are not among the runs' labels {list(runs)}")
    if args.paired:
        print(format_paired([row for a, b in args.paired for row in paired_rows((a, runs[a]), (b, runs[b]))]))


if __name__ == "__main__":
    main()
