"""The main job: a small but real Slot-MPC run on Meta-World button-press-v3, end to end.

Builds random-exploration, expert and evaluation datasets, trains the three stages with `lerobot-train`
(the `cpu` profile in configs/cpu/), evaluates with `lerobot-eval` using gradient MPC and the policy prior
alone, prints the success table with Wilson intervals and the planning time per step, and writes a results
page (docs/results.md layout) from those outputs. Every step is a real command, printed before it runs;
finished steps are skipped when the job is run again. A GPU is used when one is present. Run from a
checkout: `make demo` or `python -m lerobot_slotmpc.quickstart`.
"""

import argparse
import json
import os
import shlex
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import torch

from .configuration_slot_mpc import STAGES

TASK = "button-press-v3"
REPO = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
TRAINING_DATA = {"savi": "random", "dynamics": "random", "policy": "expert"}


@dataclass(frozen=True)
class Sizes:
    """How much data, training and evaluation the job does."""

    random_episodes: int = 60
    expert_episodes: int = 20
    eval_episodes: int = 10
    episode_length: int = 150  # evaluation steps per episode (the expert solves the task in about 70)
    savi_steps: int = 400
    dynamics_steps: int = 250
    policy_steps: int = 300


@dataclass(frozen=True)
class Step:
    command: str
    seconds: float


def run(name: str, command: list[str], done: Path, log_dir: Path) -> Step:
    """Run one step of the job unless its output `done` exists; its output goes to a log file.

    The command and its duration are kept beside the log, so a resumed job still reports them.
    """
    record = log_dir / f"{name.replace(' ', '_')}.json"
    if done.exists():
        print(f"[skip] {name}: {done} exists", flush=True)
        seconds = json.loads(record.read_text())["seconds"] if record.exists() else float("nan")
        return Step(shlex.join(command), seconds)
    log = record.with_suffix(".log")
    print(f"[run ] {name}: {shlex.join(command)}\n       log: {log}", flush=True)
    start = time.perf_counter()
    with open(log, "w") as out:
        result = subprocess.run(command, stdout=out, stderr=subprocess.STDOUT, cwd=REPO)
    if result.returncode != 0:
        tail = "".join(log.read_text().splitlines(keepends=True)[-30:])
        sys.exit(f"[fail] {name} (exit {result.returncode}); last lines of {log}:\n{tail}")
    step = Step(shlex.join(command), time.perf_counter() - start)
    record.write_text(json.dumps(vars(step)))
    print(f"[done] {name} in {step.seconds:.0f} s", flush=True)
    return step


def build_dataset(kind: str, split: str, episodes: int, root: Path, log_dir: Path) -> Step:
    command = [str(BIN / "python"), "-m", "dataset_builders", "metaworld", "--task", TASK, "--kind", kind]
    command += ["--split", split, "--episodes", str(episodes), "--root", str(root), "--workers", "2"]
    return run(f"build {kind} {split} data", command, root / "meta" / "info.json", log_dir)


def checkpoint_of(train_dir: Path, stage: str) -> Path:
    return train_dir / stage / "checkpoints" / "last" / "pretrained_model"


def train_stage(stage: str, steps: int, data: Path, train_dir: Path, log_dir: Path) -> Step:
    command = [str(BIN / "lerobot-train"), f"--config_path={REPO / 'configs/cpu' / TASK / f'{stage}.yaml'}"]
    command += [f"--dataset.root={data}", f"--steps={steps}", f"--output_dir={train_dir / stage}"]
    command += [f"--save_freq={steps}", "--log_freq=50"]
    if stage != STAGES[0]:
        command.append(f"--policy.path={checkpoint_of(train_dir, STAGES[STAGES.index(stage) - 1])}")
    return run(f"train {stage}", command, checkpoint_of(train_dir, stage), log_dir)


def evaluate(planner: str, checkpoint: Path, eval_data: Path, sizes: Sizes, out: Path, log_dir: Path) -> Step:
    command = [str(BIN / "lerobot-eval"), f"--policy.path={checkpoint}", f"--policy.planner={planner}"]
    command += ["--env.type=slotmpc_metaworld", f"--env.task={TASK}", f"--env.dataset_root={eval_data}"]
    command += [f"--env.episode_length={sizes.episode_length}", f"--eval.n_episodes={sizes.eval_episodes}"]
    command += ["--eval.batch_size=1", f"--output_dir={out}"]
    command.append(f"--policy.planning_log={out / 'planning_times.jsonl'}")
    return run(f"evaluate {planner}", command, out / "eval_info.json", log_dir)


def hardware() -> str:
    return torch.cuda.get_device_name() if torch.cuda.is_available() else f"{os.cpu_count()}-core CPU, no GPU"


def write_manifest(
    path: Path, preparation: list[Step], evals: dict[str, tuple[Path, Step]], figures: dict
) -> Path:
    """The results page's manifest: each evaluation with the exact commands that produced it."""
    training = sum(step.seconds for step in preparation if "lerobot-train" in step.command)
    rows = [
        {
            "label": "policy prior alone" if planner == "none" else f"slot-mpc ({planner})",
            "eval_dir": str(eval_dir),
            "train_commands": [step.command for step in preparation],
            "eval_commands": [step.command],
            "hardware": hardware(),
            "training_time": f"{training / 60:.0f} min",
        }
        for planner, (eval_dir, step) in evals.items()
    ]
    path.write_text(json.dumps({"rows": rows, "figures": [figures]}, indent=2))
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output", type=Path, default=REPO / "outputs" / "quickstart")
    for name, default in vars(Sizes()).items():
        parser.add_argument(f"--{name.replace('_', '-')}", type=int, default=default)
    args = parser.parse_args()
    if not (REPO / "configs" / "cpu" / TASK).is_dir():
        sys.exit(
            f"configs/cpu/{TASK} not found under {REPO}: run the main job from a lerobot-slotmpc checkout."
        )
    sizes = Sizes(**{name: getattr(args, name) for name in vars(Sizes())})
    out = args.output.resolve()
    data, train_dir, log_dir = out / "data", out / "train", out / "logs"
    log_dir.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()

    preparation = [
        build_dataset("random", "train", sizes.random_episodes, data / "random", log_dir),
        build_dataset("expert", "train", sizes.expert_episodes, data / "expert", log_dir),
        build_dataset("expert", "eval", sizes.eval_episodes, data / "eval", log_dir),
    ]
    steps = {"savi": sizes.savi_steps, "dynamics": sizes.dynamics_steps, "policy": sizes.policy_steps}
    for stage in STAGES:
        preparation.append(train_stage(stage, steps[stage], data / TRAINING_DATA[stage], train_dir, log_dir))
    checkpoint = checkpoint_of(train_dir, "policy")
    evals = {}
    for planner in ("gradient", "none"):
        eval_dir = out / "eval" / planner
        evals[planner] = eval_dir, evaluate(planner, checkpoint, data / "eval", sizes, eval_dir, log_dir)

    figures = {"label": TASK, "checkpoint": str(checkpoint), "dataset_root": str(data / "eval")}
    manifest = write_manifest(out / "manifest.json", preparation, evals, figures)
    results_doc = [str(BIN / "python"), "-m", "lerobot_slotmpc.evaluation.results_doc", str(manifest)]
    run("results page", [*results_doc, "--out", str(out / "docs")], out / "docs" / "results.md", log_dir)
    print(
        f"\nSlot-MPC on {TASK}, {time.perf_counter() - start:.0f} s in all; page: {out / 'docs/results.md'}\n"
    )
    report = [str(BIN / "python"), "-m", "lerobot_slotmpc.evaluation.report"]
    labels = [f"{planner}={eval_dir}" for planner, (eval_dir, _) in evals.items()]
    subprocess.run([*report, *labels], check=True, cwd=REPO)


if __name__ == "__main__":
    main()
