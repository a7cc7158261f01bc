"""The results table: success rates with Wilson 95% intervals and planning time, from lerobot-eval outputs.

    python -m lerobot_slotmpc.evaluation.report [LABEL=]EVAL_DIR [[LABEL=]EVAL_DIR ...]

Each EVAL_DIR is a lerobot-eval ``--output_dir``. Its ``eval_info.json`` gives one row per task (the slotmpc_*
envs name their task group after the task); the method column is LABEL, or the directory name. Planning time is
read from ``EVAL_DIR/planning_times.jsonl`` (one JSON object with ``seconds`` per planning call) when the
policy wrote one, and shown as n/a otherwise: eval_info.json's timings include simulation and rendering, so
they are not passed off as planning time.
"""

import argparse
import json
import math
from pathlib import Path

PLANNING_TIMES_FILE = "planning_times.jsonl"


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


def planning_ms_per_step(eval_dir: Path) -> float | None:
    """Mean planning time per call in milliseconds, or None when the run recorded none."""
    path = eval_dir / PLANNING_TIMES_FILE
    if not path.is_file():
        return None
    seconds = [json.loads(line)["seconds"] for line in path.read_text().splitlines() if line.strip()]
    return 1000 * sum(seconds) / len(seconds) if seconds else None


def rows(label: str, eval_dir: Path) -> list[dict]:
    """One row per task of one lerobot-eval run."""
    info_path = eval_dir / "eval_info.json"
    if not info_path.is_file():
        raise FileNotFoundError(f"{info_path} not found: pass lerobot-eval output directories")
    planning_ms = planning_ms_per_step(eval_dir)
    out = []
    for task in json.loads(info_path.read_text())["per_task"]:
        successes = [bool(s) for s in task["metrics"]["successes"]]
        k, n = sum(successes), len(successes)
        low, high = wilson_interval(k, n)
        out.append(
            {
                "method": label,
                "task": task["task_group"],
                "successes": k,
                "n": n,
                "rate": k / n,
                "ci": (low, high),
                "planning_ms": planning_ms,
            }
        )
    return out


def format_table(table: list[dict]) -> str:
    """A Markdown table of `rows` output."""
    lines = [
        "| method | task | successes/n | rate | Wilson 95% CI | planning ms/step |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for row in table:
        low, high = row["ci"]
        planning = "n/a" if row["planning_ms"] is None else f"{row['planning_ms']:.1f}"
        lines.append(
            f"| {row['method']} | {row['task']} | {row['successes']}/{row['n']} | {row['rate']:.2f} "
            f"| [{low:.2f}, {high:.2f}] | {planning} |"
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
    args = parser.parse_args(argv)
    table = [row for run in args.runs for row in rows(*parse_run(run))]
    print(format_table(table))


if __name__ == "__main__":
    main()
