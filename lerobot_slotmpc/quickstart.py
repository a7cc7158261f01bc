"""The main job: a small but real Slot-MPC run on Meta-World button-press-v3, end to end.

Builds random-exploration, expert and evaluation datasets, trains the three stages with `lerobot-train`
(the `cpu` profile in configs/cpu/), evaluates with `lerobot-eval` using gradient MPC and the policy prior
alone, prints the success table with Wilson intervals and the planning time per step, and writes a results
page (docs/results.md layout) from those outputs. `--rows all` adds the paper's comparison rows on the same
data and evaluation episodes: w/o policy, MPPI, the non-object-centric auto-encoder ablation and GC-BC.
Every step is a real command, printed before it runs; finished steps are skipped when the job is run again.
A GPU is used when one is present. Run from a checkout: `make demo` or `python -m lerobot_slotmpc.quickstart`.
"""

import argparse
import json
import math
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
TRAINING_DATA = {"savi": "random", "dynamics": "random", "policy": "expert", "gcbc": "expert"}


@dataclass(frozen=True)
class Row:
    """One row of the results table: what is trained for it and how it is evaluated."""

    label: str
    model: str  # "slot_mpc", "autoencoder" (Slot-MPC with the holistic scene model) or "gcbc"
    eval_args: tuple[str, ...]


ROWS = {
    "gradient": Row("slot-mpc (gradient)", "slot_mpc", ("--policy.planner=gradient",)),
    "none": Row("policy prior alone", "slot_mpc", ("--policy.planner=none",)),
    "wo_policy": Row(
        "w/o policy (zero init)", "slot_mpc", ("--policy.planner=gradient", "--policy.plan_init=zeros")
    ),
    "mppi": Row("slot-mpc (mppi)", "slot_mpc", ("--policy.planner=mppi",)),
    "autoencoder": Row("non-object-centric (gradient)", "autoencoder", ("--policy.planner=gradient",)),
    "gcbc": Row("GC-BC", "gcbc", ()),
}
MAIN_ROWS = ("gradient", "none")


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
    gcbc_steps: int = 1000


@dataclass(frozen=True)
class Step:
    command: str
    seconds: float


def run(name: str, command: list[str], done: Path | None, log_dir: Path) -> Step:
    """Run one step of the job unless its output `done` exists (None: always run); output goes to a log file.

    The command and its duration are kept beside the log, so a resumed job still reports them.
    """
    record = log_dir / f"{name.replace(' ', '_')}.json"
    if done is not None and done.exists():
        print(f"[skip] {name}: {done} exists", flush=True)
        return (
            Step(**json.loads(record.read_text())) if record.exists() else Step(shlex.join(command), math.nan)
        )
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


def checkpoint_of(train_dir: Path) -> Path:
    return train_dir / "checkpoints" / "last" / "pretrained_model"


def lerobot_train(
    name: str, config: str, steps: int, data: Path, out: Path, log_dir: Path, *extra: str
) -> Step:
    command = [str(BIN / "lerobot-train"), f"--config_path={REPO / 'configs/cpu' / TASK / f'{config}.yaml'}"]
    command += [f"--dataset.root={data / TRAINING_DATA[config]}", f"--steps={steps}", f"--output_dir={out}"]
    command += [f"--save_freq={steps}", "--log_freq=50", *extra]
    return run(name, command, checkpoint_of(out), log_dir)


def train_model(
    model: str, sizes: Sizes, data: Path, train_dir: Path, log_dir: Path
) -> tuple[Path, list[Step]]:
    """Train what a row evaluates: Slot-MPC's three stages (with SAVi or the auto-encoder) or GC-BC.

    Returns the checkpoint and the training steps. Slot-MPC's stages go to train/<stage>, the auto-encoder
    ablation's to train/autoencoder/<stage>, GC-BC to train/gcbc.
    """
    if model == "gcbc":
        out = train_dir / "gcbc"
        return checkpoint_of(out), [lerobot_train("train gcbc", "gcbc", sizes.gcbc_steps, data, out, log_dir)]
    steps = {"savi": sizes.savi_steps, "dynamics": sizes.dynamics_steps, "policy": sizes.policy_steps}
    root, prefix = (train_dir, "") if model == "slot_mpc" else (train_dir / model, f"{model} ")
    trained, previous = [], ("--policy.scene_model=autoencoder",) if model == "autoencoder" else ()
    for stage in STAGES:
        out = root / stage
        trained.append(
            lerobot_train(f"train {prefix}{stage}", stage, steps[stage], data, out, log_dir, *previous)
        )
        previous = (f"--policy.path={checkpoint_of(out)}",)
    return checkpoint_of(root / STAGES[-1]), trained


def evaluate(row: str, checkpoint: Path, eval_data: Path, sizes: Sizes, out: Path, log_dir: Path) -> Step:
    command = [str(BIN / "lerobot-eval"), f"--policy.path={checkpoint}", *ROWS[row].eval_args]
    command += ["--env.type=slotmpc_metaworld", f"--env.task={TASK}", f"--env.dataset_root={eval_data}"]
    command += [f"--env.episode_length={sizes.episode_length}", f"--eval.n_episodes={sizes.eval_episodes}"]
    command += ["--eval.batch_size=1", f"--output_dir={out}"]
    command.append(f"--policy.planning_log={out / 'planning_times.jsonl'}")
    return run(f"evaluate {row}", command, out / "eval_info.json", log_dir)


def hardware() -> str:
    return torch.cuda.get_device_name() if torch.cuda.is_available() else f"{os.cpu_count()}-core CPU, no GPU"


def manifest_row(
    row: str, data_steps: list[Step], training: list[Step], eval_dir: Path, evaluation: Step
) -> dict:
    """A results-page row: the evaluation with the exact commands that built its data and trained its model."""
    minutes = sum(step.seconds for step in training) / 60
    return {
        "label": ROWS[row].label,
        "eval_dir": str(eval_dir),
        "train_commands": [step.command for step in data_steps + training],
        "eval_commands": [evaluation.command],
        "hardware": hardware(),
        "training_time": f"{minutes:.0f} min",
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output", type=Path, default=REPO / "outputs" / "quickstart")
    parser.add_argument(
        "--rows",
        nargs="+",
        default=list(MAIN_ROWS),
        choices=[*ROWS, "all"],
        help=f"results rows to produce (default: {' '.join(MAIN_ROWS)}; all: {' '.join(ROWS)})",
    )
    for name, default in vars(Sizes()).items():
        parser.add_argument(f"--{name.replace('_', '-')}", type=int, default=default)
    args = parser.parse_args()
    if not (REPO / "configs" / "cpu" / TASK).is_dir():
        sys.exit(
            f"configs/cpu/{TASK} not found under {REPO}: run the main job from a lerobot-slotmpc checkout."
        )
    sizes = Sizes(**{name: getattr(args, name) for name in vars(Sizes())})
    selected = list(ROWS) if "all" in args.rows else list(dict.fromkeys(args.rows))
    out = args.output.resolve()
    data, train_dir, log_dir = out / "data", out / "train", out / "logs"
    log_dir.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()

    data_steps = [
        build_dataset("random", "train", sizes.random_episodes, data / "random", log_dir),
        build_dataset("expert", "train", sizes.expert_episodes, data / "expert", log_dir),
        build_dataset("expert", "eval", sizes.eval_episodes, data / "eval", log_dir),
    ]
    models = {}
    for model in dict.fromkeys(ROWS[row].model for row in selected):
        models[model] = train_model(model, sizes, data, train_dir, log_dir)
    rows = []
    for row in selected:
        checkpoint, training = models[ROWS[row].model]
        eval_dir = out / "eval" / row
        evaluation = evaluate(row, checkpoint, data / "eval", sizes, eval_dir, log_dir)
        rows.append(manifest_row(row, data_steps, training, eval_dir, evaluation))

    figures = []
    if "slot_mpc" in models:  # slot decompositions and predicted rollouts of the Slot-MPC checkpoint
        figures.append(
            {"label": TASK, "checkpoint": str(models["slot_mpc"][0]), "dataset_root": str(data / "eval")}
        )
    manifest = out / "manifest.json"
    manifest.write_text(json.dumps({"rows": rows, "figures": figures}, indent=2))
    results_doc = [str(BIN / "python"), "-m", "lerobot_slotmpc.evaluation.results_doc", str(manifest)]
    run("results page", [*results_doc, "--out", str(out / "docs")], None, log_dir)  # always: rows may change
    print(
        f"\nSlot-MPC on {TASK}, {time.perf_counter() - start:.0f} s in all; page: {out / 'docs/results.md'}\n"
    )
    report = [str(BIN / "python"), "-m", "lerobot_slotmpc.evaluation.report"]
    labels = [f"{row}={out / 'eval' / row}" for row in selected]
    subprocess.run([*report, *labels], check=True, cwd=REPO)


if __name__ == "__main__":
    main()
