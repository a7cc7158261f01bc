"""The Slot-MPC pipeline for one task, end to end: datasets, training, evaluation, the results page.

Builds random-exploration, expert and evaluation datasets, trains the three stages with `lerobot-train`,
evaluates with `lerobot-eval` using gradient MPC and the policy prior alone, prints the success table with
Wilson intervals and the planning time per step, and writes a results page (the layout of docs/cpu_profile/results.md).
`--rows all` adds the paper's comparison rows on the same data and evaluation episodes: w/o policy, MPPI,
the non-object-centric auto-encoder ablation and GC-BC; `--row-episodes mppi=20` evaluates a slow row on the
first 20 evaluation episodes only. `--set FIELD=VALUE ...` changes slot_mpc config fields in every Slot-MPC
training stage (e.g. `--set num_slots=6`: a lever tried end to end; give it its own `--output`), and the
page's settings note lists them. `--select-seeds 1000 2000 3000` trains the last stage of each model (the
policy prior, GC-BC) once per seed and keeps the one that solves the most episodes of a validation split;
`--select-savi-seeds 1000 2000 3000` trains SAVi once per seed and the later stages on the one whose slots
split that split's frames into objects best (scored on simulator masks); with `--savi-race-steps 400` the
seeds are compared at step 400 of their runs and only the best is trained on.

- `--profile cpu` (default; configs/cpu/<task>/): sized for a 2-core CPU; on button-press-v3 (the default
  task) it is the README's main job, `make demo`.
- `--profile paper` (configs/<task>/): the paper's dataset sizes and training lengths, for a GPU, e.g.
  `python -m lerobot_slotmpc.pipeline --profile paper --task stack --rows all`.

Every step is a real command, printed before it runs; finished steps are skipped when the job is run again
(the page too, unless its rows or commands changed), and a training that was stopped resumes from its last
checkpoint (one every `CHECKPOINT_EVERY` steps).
A GPU is used when one is present. Run from a checkout.
"""

import argparse
import json
import math
import os
import shlex
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field, fields, replace
from itertools import pairwise
from pathlib import Path

import yaml
from lerobot.common.train_utils import get_step_identifier
from lerobot.configs.train import TrainPipelineConfig

from dataset_builders.metadata import MASKS_KEY

from .configuration_slot_mpc import STAGES, SlotMPCConfig
from .envs import TASKS
from .evaluation import decomposition as decomposition_metric, report
from .evaluation.planning_quality import parse_settings
from .evaluation.results_doc import DECOMPOSITION_SCORES, shell_block
from .hardware import describe as describe_hardware

REPO = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
# SAVi loss weights that train on simulator object masks.
MASK_LOSS_WEIGHTS = ("savi_mask_loss_weight", "savi_attention_mask_loss_weight")
TRAINING_DATA = {"savi": "random", "dynamics": "random", "policy": "expert", "gcbc": "expert"}
# How a model's candidates (one per `--select-seeds` seed) are evaluated on the validation split: the policy
# prior alone (its planner would cost far more evaluation time and plans from the prior's proposal anyway).
VALIDATION_ROW = {"slot_mpc": "none", "autoencoder": "none", "gcbc": "gcbc"}
# How `--select-savi-seeds` ranks SAVi seeds: evaluation.decomposition's FG-ARI, then mBO, of the validation
# frames' slots tracked through their episodes as select_action tracks them.
SAVI_SCORE = ("fg_ari_tracked", "mbo_tracked")
# Training steps between the checkpoints of a stage, so that a job stopped mid-training (a session's end)
# resumes from the last one instead of from step 0.
CHECKPOINT_EVERY = 400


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
    """How much data, training and evaluation the job does; None leaves it to the task or the config file."""

    random_episodes: int
    expert_episodes: int
    eval_episodes: int
    episode_length: int | None  # evaluation steps per episode; None: the task's default
    savi_steps: int | None  # training steps; None: the `steps` of the profile's config file
    dynamics_steps: int | None
    policy_steps: int | None
    gcbc_steps: int | None
    val_episodes: int  # validation episodes that choose among `--select-seeds` (built only then)


# A 2-core CPU (the expert solves button-press in about 70 steps; robosuite episodes run to the task's
# limit, 300 steps for stack and 400 for square_d1), and the paper's sizes (Meta-World: 9000 random, 200
# expert and 50 evaluation episodes; robosuite: 1800 expert demonstrations).
PROFILES = {
    "cpu": {
        "metaworld": Sizes(60, 20, 10, 150, 400, 250, 300, 1000, 20),
        "robosuite": Sizes(60, 20, 10, None, 400, 250, 300, 1000, 20),
    },
    "paper": {
        "metaworld": Sizes(9000, 200, 50, None, None, None, None, None, 20),
        "robosuite": Sizes(9000, 1800, 50, None, None, None, None, None, 20),
    },
}


@dataclass(frozen=True)
class Job:
    task: str
    suite: str
    configs: Path  # the profile's config folder for the task
    sizes: Sizes
    out: Path
    eval_batch_size: int  # environments per lerobot-eval batch, planned for in one call
    row_episodes: dict[str, int]  # rows evaluated on the first N evaluation episodes rather than all
    settings: tuple[str, ...] = ()  # `FIELD=VALUE` slot_mpc config fields set in every Slot-MPC stage
    seeds: tuple[int, ...] = ()  # training seeds of each model's last stage, one kept on validation; (): none
    savi_seeds: tuple[int, ...] = ()  # training seeds of Slot-MPC's SAVi, one kept on validation; (): none
    savi_race_steps: int | None = None  # SAVi's seeds compared at this step, only the best trained on

    @property
    def validates(self) -> bool:
        """Whether the job builds a validation split (to select seeds on)."""
        return bool(self.seeds or self.savi_seeds)

    def episodes_of(self, row: str) -> int:
        return self.row_episodes.get(row, self.sizes.eval_episodes)

    @property
    def data(self) -> Path:
        return self.out / "data"

    @property
    def logs(self) -> Path:
        return self.out / "logs"

    @property
    def mask_losses(self) -> list[str]:
        """The weights of the profile's SAVi losses on simulator object masks that are switched on (then the
        random data records the masks)."""
        policy = yaml.safe_load((self.configs / "savi.yaml").read_text())["policy"]
        return [name for name in MASK_LOSS_WEIGHTS if policy.get(name, 0) > 0]


@dataclass(frozen=True)
class Step:
    command: str
    seconds: float
    resumed_from: int = 0  # the training step a resumed training started from; `seconds` is from there on


def run(
    name: str,
    command: list[str],
    done: Path | None,
    log_dir: Path,
    *,
    resume: list[str] | None = None,
    resumed_from: int = 0,
    redo_if_changed: bool = False,
    stop_when: Callable[[], bool] | None = None,
) -> Step:
    """Run one step of the job unless its output `done` exists (None: always run); output goes to a log file.

    The command and its duration are kept beside the log, so a resumed job still reports them. With `resume`,
    that command continues a stopped run of `command` from step `resumed_from`, and `command` is recorded.
    With `redo_if_changed`, a step whose recorded command differs from `command` (an evaluation of another
    checkpoint) runs again over its output. With `stop_when`, the command is stopped (its process group
    terminated) as soon as that returns True, checked every second, and the step counts as done.
    """
    record = log_dir / f"{name.replace(' ', '_')}.json"
    made = done is not None and done.exists() and record.exists()
    if redo_if_changed and made and json.loads(record.read_text())["command"] != shlex.join(command):
        print(f"[redo] {name}: its command changed since {done} was made", flush=True)
        done.unlink()
    if done is not None and done.exists():
        print(f"[skip] {name}: {done} exists", flush=True)
        if record.exists():
            return Step(**json.loads(record.read_text()))
        # Made outside this job (or before it kept records): never claim that this command made it.
        return Step(
            f"{shlex.join(command)}  # not run: {done} was already there, made by an unrecorded command",
            math.nan,
        )
    log = record.with_suffix(".log")
    executed = resume or command
    print(f"[run ] {name}: {shlex.join(executed)}\n       log: {log}", flush=True)
    start = time.perf_counter()
    with open(log, "w") as out:
        process = subprocess.Popen(
            executed, stdout=out, stderr=subprocess.STDOUT, cwd=REPO, start_new_session=True
        )
        returncode = wait_or_stop(process, stop_when)
    if returncode != 0:
        tail = "".join(log.read_text().splitlines(keepends=True)[-30:])
        sys.exit(f"[fail] {name} (exit {returncode}); last lines of {log}:\n{tail}")
    step = Step(shlex.join(command), time.perf_counter() - start, resumed_from)
    record.write_text(json.dumps(vars(step)))
    print(f"[done] {name} in {step.seconds:.0f} s", flush=True)
    return step


def wait_or_stop(process: subprocess.Popen, stop_when: Callable[[], bool] | None) -> int:
    """The exit code of `process`; 0 where `stop_when` turned True first and the process was terminated
    (with its children, e.g. a training's data-loading workers)."""
    if stop_when is None:
        return process.wait()
    while process.poll() is None:
        if stop_when():
            os.killpg(process.pid, signal.SIGTERM)
            process.wait()
            return 0
        time.sleep(1)
    return process.returncode


def build_dataset(job: Job, kind: str, split: str, episodes: int) -> Step:
    root = job.data / (kind if split == "train" else split)
    command = [str(BIN / "python"), "-m", "dataset_builders", job.suite, "--task", job.task, "--kind", kind]
    command += ["--split", split, "--episodes", str(episodes), "--root", str(root)]
    command += ["--workers", str(min(os.cpu_count() or 1, 8))]
    if kind == "random" and job.mask_losses or split == "val" and job.savi_seeds:
        command.append("--masks")
    return run(f"build {kind} {split} data", command, root / "meta" / "info.json", job.logs)


def checkpoint_of(train_dir: Path) -> Path:
    return train_dir / "checkpoints" / "last" / "pretrained_model"


def training_progress(out: Path) -> tuple[int, int] | None:
    """(steps done, steps to do) of the lerobot-train run in `out` at its last checkpoint; None: none yet."""
    last = out / "checkpoints" / "last"
    state = last / "training_state" / "training_step.json"
    if not state.exists():
        return None
    config = last / "pretrained_model" / "train_config.json"
    return json.loads(state.read_text())["step"], json.loads(config.read_text())["steps"]


def training_threads(config_file: Path) -> list[str]:
    """An `env OMP_NUM_THREADS=N` prefix that leaves the training's data-loading workers a core each (N at
    least 1), or none where the config has no workers or OMP_NUM_THREADS is set already. On a 2-core CPU with
    2 workers, one thread trained SAVi, cOCVP and the prior in 19-28% less time than two (README)."""
    workers = yaml.safe_load(config_file.read_text()).get("num_workers", 0)
    if not workers or "OMP_NUM_THREADS" in os.environ:
        return []
    return ["env", f"OMP_NUM_THREADS={max(1, (os.cpu_count() or 1) - workers)}"]


def training_length(config_file: Path, steps: int | None) -> tuple[int, int]:
    """(training steps, steps between checkpoints) of a pipeline training: `steps` with a checkpoint every
    `CHECKPOINT_EVERY`, or where `steps` is None the config file's."""
    if steps is not None:
        return steps, min(steps, CHECKPOINT_EVERY)
    return config_value(config_file, "steps"), config_value(config_file, "save_freq")


def lerobot_train(
    job: Job, name: str, config: str, steps: int | None, out: Path, *extra: str, stop_at: int | None = None
) -> Step:
    """Train one model into `out` (skipped once finished; a stopped run resumes from its last checkpoint).

    With `stop_at` (a checkpoint's step), the run is stopped once it has saved that step's checkpoint: the
    model at that point of the whole run, its schedule included. A later call without it finishes the run.
    """
    config_file = job.configs / f"{config}.yaml"
    threads = training_threads(config_file)
    command = [*threads, str(BIN / "lerobot-train"), f"--config_path={config_file}"]
    command += [f"--dataset.root={job.data / TRAINING_DATA[config]}", f"--output_dir={out}"]
    if steps is not None:
        every = training_length(config_file, steps)[1]
        command += [f"--steps={steps}", f"--save_freq={every}", "--log_freq=50"]
    command += extra
    done, stop = trained_checkpoint(job, config, steps, out, stop_at), None
    if stop_at is not None:

        def stop() -> bool:
            progress = training_progress(out)
            return progress is not None and progress[0] >= stop_at

    progress = training_progress(out)
    if progress is None or progress[0] >= (stop_at or progress[1]):
        return run(name, command, done, job.logs, stop_when=stop)
    print(f"[resume] {name} from step {progress[0]} of {progress[1]}", flush=True)
    resume = [
        *threads,
        str(BIN / "lerobot-train"),
        f"--config_path={checkpoint_of(out) / 'train_config.json'}",
        "--resume=true",
    ]
    return run(name, command, None, job.logs, resume=resume, resumed_from=progress[0], stop_when=stop)


def trained_checkpoint(job: Job, config: str, steps: int | None, out: Path, stop_at: int | None) -> Path:
    """The checkpoint `lerobot_train` leaves in `out`: the last, or with `stop_at` the one saved at that step."""
    if stop_at is None:
        return checkpoint_of(out)
    total = training_length(job.configs / f"{config}.yaml", steps)[0]
    return out / "checkpoints" / get_step_identifier(stop_at, total) / "pretrained_model"


@dataclass(frozen=True)
class Candidate:
    """One seed's training of a stage, and its measure on the validation split."""

    seed: int
    checkpoint: Path
    training: Step
    validation: Step
    result: dict  # the last stage's: report.rows' row of its run alone (successes, n, max_reward, ...);
    # SAVi's: evaluation.decomposition's scores


@dataclass(frozen=True)
class Model:
    """What a row evaluates: its checkpoint, the training steps that made it, every seed's candidate for its
    last stage with `--select-seeds` (the checkpoint is the chosen one's) and for SAVi with
    `--select-savi-seeds` (the later stages are trained on the chosen one)."""

    checkpoint: Path
    training: list[Step]
    candidates: list[Candidate]
    savi_candidates: list[Candidate] = field(default_factory=list)
    savi_kept: Candidate | None = None  # the SAVi kept (with a race, trained on to the end and scored again)


def config_value(config_file: Path, name: str):
    """A top-level field of a lerobot-train config file: its own value, else lerobot-train's default."""
    default = next(field.default for field in fields(TrainPipelineConfig) if field.name == name)
    return yaml.safe_load(config_file.read_text()).get(name, default)


def train_model(job: Job, model: str) -> Model:
    """Train what a row evaluates: Slot-MPC's three stages (with SAVi or the auto-encoder) or GC-BC.

    Slot-MPC's stages go to train/<stage>, the auto-encoder ablation's to train/autoencoder/<stage>, GC-BC to
    train/gcbc. With `--select-seeds`, the last stage is trained once per seed (the config's own seed in
    train/.../<stage>, another in <stage>_seed<seed>) and the candidate that solves the most validation
    episodes alone is kept (ties: the higher mean max reward, then the seed listed first). With
    `--select-savi-seeds`, Slot-MPC's SAVi is trained once per seed (another seed's in
    train/savi_seed<seed>/savi, where its later stages go too) and the one whose slots split the validation
    frames into objects best is kept (`SAVI_SCORE`).
    """
    sizes = job.sizes
    if model == "gcbc":
        root, prefix, steps, settings = job.out / "train", "", {"gcbc": sizes.gcbc_steps}, []
    else:
        root, prefix = (
            (job.out / "train", "") if model == "slot_mpc" else (job.out / "train" / model, f"{model} ")
        )
        steps = {"savi": sizes.savi_steps, "dynamics": sizes.dynamics_steps, "policy": sizes.policy_steps}
        settings = [f"--policy.{setting}" for setting in job.settings]
    previous = ["--policy.scene_model=autoencoder"] if model == "autoencoder" else []
    *earlier, last = steps
    trained, savi_candidates, savi_kept, tag = [], [], None, model
    if model == "slot_mpc" and job.savi_seeds:
        savi_candidates, savi_kept, savi_training = select_savi(job, root, steps["savi"], settings)
        if savi_kept.seed != config_value(job.configs / "savi.yaml", "seed"):
            root, prefix, tag = (
                root / f"savi_seed{savi_kept.seed}",
                f"savi{savi_kept.seed} ",
                f"{model}_savi{savi_kept.seed}",
            )
        earlier, trained = earlier[1:], [savi_training]
        previous = [f"--policy.path={savi_kept.checkpoint}"]
    for stage in earlier:
        out = root / stage
        trained.append(
            lerobot_train(job, f"train {prefix}{stage}", stage, steps[stage], out, *previous, *settings)
        )
        previous = [f"--policy.path={checkpoint_of(out)}"]
    name, extra = f"train {prefix}{last}", [*previous, *settings]
    if not job.seeds:
        out = root / last
        return Model(
            checkpoint_of(out),
            [*trained, lerobot_train(job, name, last, steps[last], out, *extra)],
            [],
            savi_candidates,
            savi_kept,
        )

    def validate(seed: int, checkpoint: Path) -> tuple[Step, dict]:
        out = job.out / "eval" / "val" / f"{tag}_seed{seed}"
        validation = lerobot_eval(
            job,
            f"validate {prefix}{last} seed {seed}",
            VALIDATION_ROW[model],
            checkpoint,
            "val",
            sizes.val_episodes,
            out,
        )
        return validation, report.rows(f"seed {seed}", out)[0]

    def out_of(seed: int, own: bool) -> Path:
        return root / (last if own else f"{last}_seed{seed}")

    candidates = train_seeds(job, name, last, steps[last], job.seeds, extra, out_of, validate)
    chosen = max(candidates, key=lambda c: (c.result["successes"], c.result["max_reward"] or -math.inf))
    return Model(chosen.checkpoint, [*trained, chosen.training], candidates, savi_candidates, savi_kept)


def train_seed(
    job: Job,
    name: str,
    stage: str,
    steps: int | None,
    seed: int,
    extra: list[str],
    out_of: Callable[[int, bool], Path],
    stop_at: int | None = None,
) -> tuple[Path, Step]:
    """Train `stage` with `seed` into `out_of(seed, own)` (own: the config's own seed, trained without
    `--seed`, as without selection), up to `stop_at` if given; the checkpoint it made, and the step."""
    config_file = job.configs / f"{stage}.yaml"
    own = seed == config_value(config_file, "seed")
    out, seeded = out_of(seed, own), [] if own else [f"--seed={seed}"]
    label = (name if own else f"{name} seed {seed}") + ("" if stop_at is None else f" to step {stop_at}")
    training = lerobot_train(job, label, stage, steps, out, *extra, *seeded, stop_at=stop_at)
    return trained_checkpoint(job, stage, steps, out, stop_at), training


def train_seeds(
    job: Job,
    name: str,
    stage: str,
    steps: int | None,
    seeds: tuple[int, ...],
    extra: list[str],
    out_of: Callable[[int, bool], Path],
    measure: Callable[[int, Path], tuple[Step, dict]],
    stop_at: int | None = None,
) -> list[Candidate]:
    """`train_seed` for each seed, each checkpoint measured on the validation split."""
    candidates = []
    for seed in seeds:
        checkpoint, training = train_seed(job, name, stage, steps, seed, extra, out_of, stop_at)
        validation, result = measure(seed, checkpoint)
        candidates.append(Candidate(seed, checkpoint, training, validation, result))
    return candidates


def select_savi(
    job: Job, root: Path, steps: int | None, settings: list[str]
) -> tuple[list[Candidate], Candidate, Step]:
    """SAVi trained once per `--select-savi-seeds` seed (the config's own in <root>/savi, another in
    <root>/savi_seed<seed>/savi), each scored on the validation split; the best by `SAVI_SCORE`; and the
    training step that made it. With `--savi-race-steps N` every seed is trained and scored up to step N
    only, and the best is trained on to the end and scored again (the kept candidate; its training step
    counts the race's time too)."""
    race = job.savi_race_steps

    def out_of(seed: int, own: bool) -> Path:
        return (root if own else root / f"savi_seed{seed}") / "savi"

    candidates = train_seeds(
        job,
        "train savi",
        "savi",
        steps,
        job.savi_seeds,
        settings,
        out_of,
        lambda seed, checkpoint: score_savi(job, seed, checkpoint, race),
        race,
    )
    best = max(candidates, key=lambda c: tuple(c.result[score] for score in SAVI_SCORE))
    if race is None:
        return candidates, best, best.training
    checkpoint, rest = train_seed(job, "train savi", "savi", steps, best.seed, settings, out_of)
    scoring, scores = score_savi(job, best.seed, checkpoint)
    resumed = 0 if rest.resumed_from == race else rest.resumed_from  # else stopped again after the race
    whole = Step(rest.command, best.training.seconds + rest.seconds, resumed)
    return candidates, Candidate(best.seed, checkpoint, rest, scoring, scores), whole


def score_savi(job: Job, seed: int, checkpoint: Path, at_step: int | None = None) -> tuple[Step, dict]:
    """evaluation.decomposition's scores of a SAVi checkpoint (that of step `at_step` of a race) on the
    validation split's object masks."""
    folder, name = job.out / "eval" / "val" / f"savi_seed{seed}", f"score savi seed {seed}"
    scores = folder / ("decomposition.json" if at_step is None else f"decomposition_step{at_step}.json")
    if at_step is not None:
        name += f" at step {at_step}"
    scores.parent.mkdir(parents=True, exist_ok=True)
    command = [str(BIN / "python"), "-m", "lerobot_slotmpc.evaluation.decomposition"]
    command += [f"--policy-path={checkpoint}", f"--dataset-root={job.data / 'val'}", f"--json={scores}"]
    step = run(name, command, scores, job.logs, redo_if_changed=True)
    return step, json.loads(scores.read_text())


def lerobot_eval(
    job: Job, name: str, row: str, checkpoint: Path, split: str, episodes: int, out: Path
) -> Step:
    """Evaluate `checkpoint` as `row` on the first `episodes` episodes of a split's data into `out` (again
    when the command changed, e.g. another seed's checkpoint was chosen)."""
    command = [str(BIN / "lerobot-eval"), f"--policy.path={checkpoint}", *ROWS[row].eval_args]
    command += [f"--env.type=slotmpc_{job.suite}", f"--env.task={job.task}"]
    command += [f"--env.dataset_root={job.data / split}", f"--eval.n_episodes={episodes}"]
    if job.sizes.episode_length is not None:
        command.append(f"--env.episode_length={job.sizes.episode_length}")
    command += [
        f"--eval.batch_size={min(job.eval_batch_size, episodes)}",
        f"--output_dir={out}",
        f"--policy.planning_log={out / 'planning_times.jsonl'}",
    ]
    return run(name, command, out / "eval_info.json", job.logs, redo_if_changed=True)


def evaluate(job: Job, row: str, checkpoint: Path) -> Step:
    out = job.out / "eval" / row
    return lerobot_eval(job, f"evaluate {row}", row, checkpoint, "eval", job.episodes_of(row), out)


def selection_note(job: Job, model: str, trained: Model) -> str:
    """The page's account of one model's seed selection: each seed's validation result and its commands."""
    what = {
        "slot_mpc": "the policy prior",
        "autoencoder": "the auto-encoder ablation's prior",
        "gcbc": "GC-BC",
    }
    candidates = trained.candidates
    kept = next(c for c in candidates if c.checkpoint == trained.checkpoint)
    intro = (
        f"**Seed selection of {what[model]}** (`--select-seeds {' '.join(map(str, job.seeds))}`): trained "
        f"once per seed and evaluated alone on the validation split ({job.sizes.val_episodes} expert "
        f"episodes, disjoint from the evaluation split); the rows use seed {kept.seed}'s, which solved the "
        "most (ties: the higher mean max reward, then the seed listed first)."
    )

    def cells(c: Candidate) -> list[str]:
        reward = "n/a" if c.result["max_reward"] is None else f"{c.result['max_reward']:.2f}"
        return [f"{c.result['successes']}/{c.result['n']}", reward]

    columns = ["validation successes/n", "mean max reward"]
    return candidates_note(intro, columns, cells, candidates, kept.seed)


def savi_selection_note(job: Job, trained: Model) -> str:
    """The page's account of the SAVi seed selection: each seed's slot scores on the validation split and
    the commands."""
    candidates, kept, race = trained.savi_candidates, trained.savi_kept, job.savi_race_steps
    flags = f"--select-savi-seeds {' '.join(map(str, job.savi_seeds))}"
    if race is None:
        trained_for = "once per seed"
    else:
        total = training_length(job.configs / "savi.yaml", job.sizes.savi_steps)[0]
        flags += f" --savi-race-steps {race}"
        trained_for = f"once per seed for {race} of its {total} steps (on the whole run's schedule)"
    intro = (
        f"**Seed selection of SAVi** (`{flags}`): trained {trained_for}, its slots scored against the "
        f"simulator's object masks of the validation split ({job.sizes.val_episodes} expert episodes, "
        "disjoint from the evaluation split; the masks are used to choose, never by select_action); the later "
        f"stages train on seed {kept.seed}'s, the highest FG-ARI of slots tracked through the episodes (ties: "
        "mBO, then the seed listed first)."
    )
    finish = ()
    if race is not None:
        intro += (
            f" Only that seed was trained on to step {total} (lerobot-train --resume from its step-{race} "
            f"checkpoint) and scored again: tracked FG-ARI / mBO {kept.result['fg_ari_tracked']:.3f} / "
            f"{kept.result['mbo_tracked']:.3f}."
        )
        finish = (kept.training, kept.validation)

    def cells(c: Candidate) -> list[str]:
        scores = ("fg_ari_tracked", "mbo_tracked", "fg_ari", "mbo")
        return [f"{c.result[score]:.3f}" for score in scores]

    columns = ["FG-ARI tracked", "mBO tracked", "FG-ARI afresh", "mBO afresh"]
    if race is not None:
        columns = [f"{column} at step {race}" for column in columns]
    return candidates_note(intro, columns, cells, candidates, kept.seed, finish)


def candidates_note(
    intro: str,
    columns: list[str],
    cells: Callable[[Candidate], list[str]],
    candidates: list[Candidate],
    kept_seed: int,
    finish: tuple[Step, ...] = (),
) -> str:
    """A seed selection's note: `intro` and the time, a table of each seed's `cells`, every command (then
    those of `finish`, the kept seed's steps after a race)."""
    steps = [step for c in candidates for step in (c.training, c.validation)] + list(finish)
    minutes = sum(step.seconds for step in steps) / 60
    then = " and the kept seed's finishing steps" if finish else ""
    lines = [
        f"{intro} The {len(candidates)} trainings and validations{then} took {minutes:.0f} min "
        f"({describe_hardware()}).",
        "",
        "| seed | " + " | ".join(columns) + " | kept |",
        "| --- " * (len(columns) + 2) + "|",
    ]
    for c in candidates:
        lines.append(f"| {c.seed} | " + " | ".join(cells(c)) + f" | {'yes' if c.seed == kept_seed else ''} |")
    return "\n".join(lines) + "\n\n" + shell_block([step.command for step in steps])


def check_val_masks(job: Job) -> None:
    """Exit with the fix where the validation split was built without the object masks SAVi's selection
    scores (by a run without `--select-savi-seeds`)."""
    info = json.loads((job.data / "val" / "meta" / "info.json").read_text())
    if MASKS_KEY not in info["features"]:
        sys.exit(
            f"{job.data / 'val'} has no object masks ({MASKS_KEY}): it was built "
            "without --select-savi-seeds, which scores SAVi on them. Delete that folder and run again: the "
            "pipeline builds it anew with --masks."
        )


def settings_off_paper(job: Job) -> list[str]:
    """`field=value` for each setting of the job's Slot-MPC configs that differs from SlotMPCConfig's defaults
    (the paper's settings). Each stage inherits the settings of the one before and its file overrides them
    (`--set` overrides them all); where a later stage changes a setting, the page names it, e.g.
    `slot_burn_in=8 (policy stage: 0)`."""
    defaults = {f.name: f.default for f in fields(SlotMPCConfig) if f.name not in ("stage", "push_to_hub")}
    by_stage, current = {}, {}
    for stage in STAGES:
        policy = yaml.safe_load((job.configs / f"{stage}.yaml").read_text())["policy"]
        current = current | {name: value for name, value in policy.items() if name in defaults}
        by_stage[stage] = current | parse_settings(job.settings)
    listed = []
    for name in dict.fromkeys(name for settings in by_stage.values() for name in settings):
        values = [(None, defaults[name])] + [
            (stage, settings.get(name, defaults[name])) for stage, settings in by_stage.items()
        ]
        changes = [(stage, value) for (_, before), (stage, value) in pairwise(values) if value != before]
        if not changes:
            continue
        (first_stage, first), *later = changes
        notes = [f"from the {first_stage} stage"] if first_stage != STAGES[0] else []
        notes += [f"{stage} stage: {value}" for stage, value in later]
        listed.append(f"{name}={first}" + (f" ({'; '.join(notes)})" if notes else ""))
    return listed


def manifest_row(
    row: str, data_steps: list[Step], training: list[Step], eval_dir: Path, evaluation: Step
) -> dict:
    """A results-page row: the evaluation with the exact commands that built its data and trained its model."""
    minutes = sum(step.seconds for step in training) / 60
    resumed = any(step.resumed_from for step in training)
    return {
        "label": ROWS[row].label,
        "eval_dir": str(eval_dir),
        "train_commands": [step.command for step in data_steps + training],
        "eval_commands": [evaluation.command],
        "hardware": describe_hardware(),
        "training_time": f"{minutes:.0f} min"
        + (" (resumed: the time before not counted)" if resumed else ""),
    }


def parse_job(argv: list[str] | None = None) -> tuple[Job, list[str]]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--profile", choices=sorted(PROFILES), default="cpu")
    all_tasks = [task for tasks in TASKS.values() for task in tasks]
    parser.add_argument("--task", choices=all_tasks, default="button-press-v3")
    parser.add_argument(
        "--output", type=Path, help="default: outputs/quickstart (cpu), outputs/<task> (paper)"
    )
    parser.add_argument(
        "--rows",
        nargs="+",
        default=list(MAIN_ROWS),
        choices=[*ROWS, "all"],
        help=f"results rows to produce (default: {' '.join(MAIN_ROWS)}; all: {' '.join(ROWS)})",
    )
    for size in fields(Sizes):
        parser.add_argument(f"--{size.name.replace('_', '-')}", type=int, help="overrides the profile")
    parser.add_argument(
        "--eval-batch-size",
        type=int,
        default=1,
        help="environments lerobot-eval runs side by side, planned for in one call (default 1: the planning "
        "time is that of one robot's step)",
    )
    parser.add_argument(
        "--row-episodes",
        nargs="+",
        default=[],
        metavar="ROW=N",
        help="evaluate these rows on the first N evaluation episodes only, e.g. mppi=20 (default: all)",
    )
    parser.add_argument(
        "--set",
        nargs="+",
        default=[],
        metavar="FIELD=VALUE",
        help="slot_mpc config fields for every Slot-MPC training stage, over the profile's (e.g. num_slots=6)",
    )
    parser.add_argument(
        "--select-seeds",
        nargs="+",
        type=int,
        default=[],
        metavar="SEED",
        help="train each model's last stage (the policy prior, GC-BC) once per seed and keep the one that "
        "solves the most validation episodes alone (--val-episodes; default: one training, the config's seed)",
    )
    parser.add_argument(
        "--select-savi-seeds",
        nargs="+",
        type=int,
        default=[],
        metavar="SEED",
        help="train Slot-MPC's SAVi once per seed and keep the one whose slots split the validation split's "
        "frames into its simulator objects best (FG-ARI, then mBO, tracked; the split then records object "
        "masks); the later stages train on it (default: one training, the config's seed)",
    )
    parser.add_argument(
        "--savi-race-steps",
        type=int,
        metavar="N",
        help="with --select-savi-seeds: train and score each seed only up to step N of its run (a checkpoint's "
        "step) and train only the best on to the end (default: every seed trained to the end)",
    )
    args = parser.parse_args(argv)
    for flag, seeds in (
        ("--select-seeds", args.select_seeds),
        ("--select-savi-seeds", args.select_savi_seeds),
    ):
        if len(set(seeds)) != len(seeds) or len(seeds) == 1:
            parser.error(f"{flag}: give two or more distinct seeds, got {seeds}")
    try:
        parse_settings(args.set)
    except ValueError as error:
        parser.error(f"--set: {error}")
    suite = next(suite for suite, tasks in TASKS.items() if args.task in tasks)
    configs = REPO / "configs" / ("cpu" if args.profile == "cpu" else "") / args.task
    if not configs.is_dir():
        parser.error(
            f"the {args.profile} profile has no configs for {args.task} ({configs} not found; run from a "
            "lerobot-slotmpc checkout)."
        )
    overrides = {size.name: getattr(args, size.name) for size in fields(Sizes)}
    sizes = replace(PROFILES[args.profile][suite], **{k: v for k, v in overrides.items() if v is not None})
    race = args.savi_race_steps
    if race is not None:
        if not args.select_savi_seeds:
            parser.error("--savi-race-steps races the seeds of --select-savi-seeds: give those too")
        total, every = training_length(configs / "savi.yaml", sizes.savi_steps)
        if not 0 < race < total or race % every:
            parser.error(
                f"--savi-race-steps {race}: give a step at which SAVi saves a checkpoint (a multiple of "
                f"{every}) below its {total} training steps"
            )
    default_out = REPO / "outputs" / ("quickstart" if args.profile == "cpu" else args.task)
    out = (args.output or default_out).resolve()
    rows = list(ROWS) if "all" in args.rows else list(dict.fromkeys(args.rows))
    row_episodes = {}
    for item in args.row_episodes:
        row, _, count = item.partition("=")
        if row not in ROWS or not count.isdigit() or not 1 <= int(count) <= sizes.eval_episodes:
            parser.error(
                f"--row-episodes {item}: give ROW=N with a row of {', '.join(ROWS)} and N from 1 to the "
                f"{sizes.eval_episodes} evaluation episodes."
            )
        row_episodes[row] = int(count)
    job = Job(
        args.task,
        suite,
        configs,
        sizes,
        out,
        args.eval_batch_size,
        row_episodes,
        tuple(args.set),
        tuple(args.select_seeds),
        tuple(args.select_savi_seeds),
        race,
    )
    return job, rows


def main(argv: list[str] | None = None) -> None:
    job, selected = parse_job(argv)
    job.logs.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()

    sizes = job.sizes
    data_steps = [
        build_dataset(job, "random", "train", sizes.random_episodes),
        build_dataset(job, "expert", "train", sizes.expert_episodes),
        build_dataset(job, "expert", "eval", sizes.eval_episodes),
    ]
    if job.validates:
        data_steps.append(build_dataset(job, "expert", "val", sizes.val_episodes))
        if job.savi_seeds:
            check_val_masks(job)
    models = {model: train_model(job, model) for model in dict.fromkeys(ROWS[row].model for row in selected)}
    rows = []
    for row in selected:
        model = models[ROWS[row].model]
        evaluation = evaluate(job, row, model.checkpoint)
        rows.append(manifest_row(row, data_steps, model.training, job.out / "eval" / row, evaluation))

    figures, decomposition = [], []
    if "slot_mpc" in models:  # the Slot-MPC checkpoint's slot decomposition, scores and predicted rollouts
        checkpoint, training = models["slot_mpc"].checkpoint, models["slot_mpc"].training
        entry = {"label": job.task, "checkpoint": str(checkpoint), "dataset_root": str(job.data / "eval")}
        figures.append(entry)
        lever = (
            f"simulator object masks ({', '.join(job.mask_losses)})" if job.mask_losses else "unsupervised"
        )
        if job.savi_seeds:
            lever += "; SAVi seed kept on the validation split's object masks (--select-savi-seeds"
            lever += ")" if job.savi_race_steps is None else f", raced to step {job.savi_race_steps})"
        savi_minutes = training[0].seconds / 60
        decomposition.append(
            entry | {"lever": lever, "training": f"SAVi {savi_minutes:.0f} min, {describe_hardware()}"}
        )
    # Does planning change outcomes? Each planner against its own prior, on the episodes both ran.
    planners = ("gradient", "mppi", "wo_policy")
    paired = [[row, "none"] for row in planners if row in selected] if "none" in selected else []
    content = {
        "rows": rows,
        "paired": [[ROWS[row].label for row in pair] for pair in paired],
        "figures": figures,
        "decomposition": decomposition,
        "notes": [
            f"**Settings.** Every Slot-MPC row uses {job.configs.relative_to(REPO)}, whose settings differ "
            f"from SlotMPCConfig's defaults in: {', '.join(settings_off_paper(job)) or 'none'}.",
            *(savi_selection_note(job, model) for model in models.values() if model.savi_candidates),
            *(selection_note(job, name, model) for name, model in models.items() if model.candidates),
        ],
    }
    manifest, docs = job.out / "manifest.json", job.out / "docs"
    page = docs / "results.md"
    text = json.dumps(content, indent=2)
    if not manifest.is_file() or manifest.read_text() != text:  # new rows or commands: draw the page anew
        manifest.write_text(text)
        page.unlink(missing_ok=True)
    results_doc = [str(BIN / "python"), "-m", "lerobot_slotmpc.evaluation.results_doc", str(manifest)]
    run("results page", [*results_doc, "--out", str(docs)], page, job.logs)
    print(f"\nSlot-MPC on {job.task}, {time.perf_counter() - start:.0f} s in all; page: {page}\n")
    runs = [f"{row}={job.out / 'eval' / row}" for row in selected]
    report.main(runs + [arg for pair in paired for arg in ("--paired", *pair)])
    for entry in decomposition:  # measured for the page; the last line is the machine-readable summary
        scores = json.loads((docs / DECOMPOSITION_SCORES).read_text())[entry["label"]]
        print(f"\nSlot decomposition of {entry['checkpoint']} on the evaluation episodes:")
        print(decomposition_metric.format_result(scores))
        print(json.dumps({key: value for key, value in scores.items() if key != "drift"}))


if __name__ == "__main__":
    main()
