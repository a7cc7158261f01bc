"""Regenerate a results page (results.md) and its pictures from evaluation outputs, with no hand edits.

    python -m lerobot_slotmpc.evaluation.results_doc MANIFEST.json --out docs/cpu_profile/<task>

The manifest is a JSON object; relative paths in it are resolved against the manifest's folder.

- ``rows``: one object per lerobot-eval run, giving the table's rows (one per task of the run) and a
  section with how the run was produced (a manifest without rows gives a page of pictures only):
    - ``label``: the method column, e.g. ``"slot-mpc (gradient)"``;
    - ``eval_dir``: the run's lerobot-eval ``--output_dir`` (``eval_info.json``, optional
      ``planning_times.jsonl``);
    - ``train_commands``: the exact commands that trained the evaluated checkpoint, in order;
    - ``eval_commands`` (optional): the exact commands that produced ``eval_dir``;
    - ``hardware``, ``training_time``: free text, e.g. ``"2-core CPU, no GPU"``, ``"2 h 10 min"``.
- ``figures``: a list of objects, one per environment, each drawing a checkpoint on one episode:
    - ``label``: the section heading and the PNG names (``slots_<label>.png``, ``rollout_<label>.png``);
    - ``checkpoint``: a slot_mpc ``pretrained_model`` folder with trained SAVi and dynamics;
    - ``dataset_root``: a local LeRobotDataset with the checkpoint's image feature and ``action``;
    - ``episode`` (default 0), ``frames`` (default 6: frames of the slot decomposition, evenly spaced over
      the episode), ``horizon`` (default 6: steps of the predicted rollout from the episode's first frame).
- ``decomposition``: a list of objects, one per SAVi checkpoint, each a row of the decomposition table
  (`evaluation.decomposition` and `evaluation.tracking` on a dataset with object masks):
    - ``label``: the row's name; ``lever``: what the checkpoint's training changed (say so where it uses
      simulator masks or cues);
    - ``checkpoint``: a slot_mpc ``pretrained_model`` folder with trained SAVi;
    - ``dataset_root``: a local LeRobotDataset with object masks (an eval split by default);
    - ``training``: free text, e.g. ``"800 steps, 31 min, 2-core Xeon"``; ``episodes`` (optional): how many.
- ``paired`` (optional): pairs of row labels, e.g. ``[["slot-mpc (gradient)", "policy prior alone"]]``,
  compared episode by episode (both runs on the same evaluation episodes): successes with the exact McNemar
  test, highest rewards with the sign test.
- ``planning`` (optional): a list of objects, one per `evaluation.planning_quality` run, giving a table of
  its planner settings:
    - ``label``: the run's name (checkpoint and split); ``result``: the JSON its ``--json`` wrote;
    - ``commands``: the exact commands that produced it; ``hardware``: free text, as for rows.
- ``prediction`` (optional): a list of objects, one per `evaluation.prediction` run, giving a table of its
  slot errors against the slots held still; keys as for ``planning`` (``result``: the JSON its ``--json``
  wrote).
- ``notes`` (optional): markdown paragraphs shown under the success table, e.g. what limited the runs.

At least one row, figure, decomposition, planning or prediction entry is required. Rows of robosuite tasks
also get a table of how far their episodes got (`evaluation.stages`). Writes OUT/results.md, OUT/success.png
(the table as a bar plot, when there are rows), OUT/decomposition.json (each decomposition entry's scores by
label, when there are entries) and each figure's PNGs. The markdown holds no timestamps and only the paths
written in the manifest, so the same inputs give the same file.
"""

import argparse
import json
import re
import shlex
import sys
from pathlib import Path

import numpy as np
import torch
from torch import Tensor

from ..modeling_slot_mpc import SlotMPCPolicy
from .command_exit import run_then_exit
from .decomposition import decomposition_metrics
from .figures import rollout_comparison, save_png, slot_decomposition, success_bar_plot
from .prediction import predict_clip, psnr, ssim
from .report import PAIRED_CAPTION, format_paired, format_table, paired_rows, rows
from .stages import format_progress, progress_rows
from .tracking import tracking_drift
from .trajectories import EncodedEpisodes, EpisodeReader, episode_metadata

ROW_KEYS = ("label", "eval_dir", "train_commands", "hardware", "training_time")
FIGURE_KEYS = ("label", "checkpoint", "dataset_root")
FIGURE_DEFAULTS = {"episode": 0, "frames": 6, "horizon": 6}
DECOMPOSITION_KEYS = ("label", "lever", "checkpoint", "dataset_root", "training")
# A planning or prediction entry: a measurement's JSON and how it was made.
MEASUREMENT_KEYS = ("label", "result", "commands", "hardware")
SUCCESS_PLOT = "success.png"
DECOMPOSITION_SCORES = "decomposition.json"


def file_stem(label: str) -> str:
    """`label` as a file-name part: runs of other characters than letters, digits, '.', '_', '-' become '-'."""
    return re.sub(r"[^A-Za-z0-9._-]+", "-", label).strip("-")


def require_keys(entry: dict, keys: tuple[str, ...], where: str) -> None:
    missing = [key for key in keys if key not in entry]
    if missing:
        raise ValueError(f"{where} {entry.get('label', '')!r} lacks {', '.join(missing)}")


def load_manifest(path: Path) -> dict:
    """The manifest at `path`, checked, with the figure defaults filled in."""
    manifest = json.loads(path.read_text())
    runs = manifest.get("rows", [])
    figures = [FIGURE_DEFAULTS | entry for entry in manifest.get("figures", [])]
    decomposition = manifest.get("decomposition", [])
    planning, prediction = manifest.get("planning", []), manifest.get("prediction", [])
    if not runs and not figures and not decomposition and not planning and not prediction:
        raise ValueError(
            f"{path}: list at least one lerobot-eval run in 'rows', or one entry in 'figures', "
            "'decomposition', 'planning' or 'prediction'"
        )
    for row in runs:
        require_keys(row, ROW_KEYS, f"{path}: row")
    for entry in figures:
        require_keys(entry, FIGURE_KEYS, f"{path}: figure")
    for entry in decomposition:
        require_keys(entry, DECOMPOSITION_KEYS, f"{path}: decomposition entry")
    for kind, entries in (("planning", planning), ("prediction", prediction)):
        for entry in entries:
            require_keys(entry, MEASUREMENT_KEYS, f"{path}: {kind} entry")
    stems = [file_stem(entry["label"]) for entry in figures]
    if len(set(stems)) != len(stems):
        raise ValueError(f"{path}: figure labels must give distinct file names, got {stems}")
    names = [entry["label"] for entry in decomposition]
    if len(set(names)) != len(names):
        raise ValueError(
            f"{path}: decomposition labels must be distinct (decomposition.json keys), got {names}"
        )
    labels = [row["label"] for row in runs]
    paired = manifest.get("paired", [])
    for pair in paired:
        if len(pair) != 2 or any(label not in labels for label in pair):
            raise ValueError(f"{path}: each 'paired' entry names two row labels among {labels}, got {pair}")
    return {
        "rows": runs,
        "paired": paired,
        "figures": figures,
        "decomposition": decomposition,
        "planning": planning,
        "prediction": prediction,
        "notes": manifest.get("notes", []),
    }


def shell_block(commands: list[str]) -> str:
    return "```bash\n" + "\n".join(commands) + "\n```"


def run_section(row: dict) -> str:
    """How one table run was produced: its evaluation output, hardware, training time and commands."""
    parts = [
        f"### {row['label']}",
        f"- evaluation output: `{row['eval_dir']}`\n- hardware: {row['hardware']}\n"
        f"- training time: {row['training_time']}",
        "Training:",
        shell_block(row["train_commands"]),
    ]
    if row.get("eval_commands"):
        parts += ["Evaluation:", shell_block(row["eval_commands"])]
    return "\n\n".join(parts)


def spaced_steps(length: int, count: int) -> list[int]:
    """`count` (at most `length`) distinct steps evenly spaced over [0, length - 1]."""
    return np.linspace(0, length - 1, min(count, length)).round().astype(int).tolist()


@torch.no_grad()
def slot_picture(policy: SlotMPCPolicy, frames: Tensor, steps: list[int]) -> np.ndarray:
    """Slot decomposition of `frames[steps]`, with slots tracked through the episode up to the last step."""
    slots = policy.scene.encode_video(frames[None, : steps[-1] + 1])[0, steps]
    return slot_decomposition(frames[steps], policy.scene.decode(slots))


@torch.no_grad()
def rollout_picture(
    policy: SlotMPCPolicy, frames: Tensor, actions: Tensor, horizon: int
) -> tuple[np.ndarray, Tensor, Tensor]:
    """Real versus predicted frames of steps 1..horizon from frame 0, and their PSNR and SSIM per step."""
    if len(frames) <= horizon:
        raise ValueError(f"a rollout of horizon {horizon} needs more than {len(frames)} frames")
    predicted = predict_clip(policy, frames[None, : horizon + 1], actions[None, :horizon])[0]
    real = frames[1 : horizon + 1]
    return rollout_comparison(real, predicted), psnr(predicted, real), ssim(predicted, real)


def metric_table(psnrs: Tensor, ssims: Tensor) -> str:
    """PSNR and SSIM per prediction step as a Markdown table with one column per step."""
    steps = range(1, len(psnrs) + 1)
    return "\n".join(
        [
            "| step | " + " | ".join(str(step) for step in steps) + " |",
            "| --- " * (len(psnrs) + 1) + "|",
            "| PSNR (dB) | " + " | ".join(f"{value:.2f}" for value in psnrs.tolist()) + " |",
            "| SSIM | " + " | ".join(f"{value:.3f}" for value in ssims.tolist()) + " |",
        ]
    )


def split_of(root: Path, episode: int) -> str | None:
    """The `dataset_builders` split of `episode`, or None for other datasets."""
    episodes = episode_metadata(root)
    return episodes[episode]["split"] if episodes else None


def figure_section(entry: dict, base: Path, out: Path) -> str:
    """Draw one figures entry into `out` and return its Markdown (with a fixed seed: SAVi's sampled initial
    slots give the same pictures every time)."""
    with torch.random.fork_rng():
        torch.manual_seed(0)
        return draw_figure(entry, base, out)


def draw_figure(entry: dict, base: Path, out: Path) -> str:
    policy = SlotMPCPolicy.from_trained(
        base / entry["checkpoint"], ("savi", "dynamics"), "Drawing slot decompositions and predicted rollouts"
    )
    reader = EpisodeReader(base / entry["dataset_root"], policy.config.image_key)
    episode = entry["episode"]
    if not 0 <= episode < reader.num_episodes:
        raise ValueError(f"{reader.root} has {reader.num_episodes} episodes; there is no episode {episode}")
    frames, actions = reader.frames(episode), reader.actions(episode)
    steps = spaced_steps(len(frames), entry["frames"])
    rollout, psnrs, ssims = rollout_picture(policy, frames, actions, entry["horizon"])
    stem = file_stem(entry["label"])
    save_png(slot_picture(policy, frames, steps), out / f"slots_{stem}.png")
    save_png(rollout, out / f"rollout_{stem}.png")
    split = split_of(reader.root, episode)
    source = f"episode {episode} of `{entry['dataset_root']}`" + (f" ({split} split)" if split else "")
    return "\n\n".join(
        [
            f"### {entry['label']}",
            f"Checkpoint `{entry['checkpoint']}` on {source}.",
            f"Slot decomposition of frames {', '.join(map(str, steps))} (one row each): the input frame, its "
            "reconstruction, then per slot its mask and its masked RGB.",
            f"![Slot decomposition, {entry['label']}](slots_{stem}.png)",
            f"Predicted versus real rollout: the top row is the recorded frames 1 to {entry['horizon']}, the "
            "bottom row the frames decoded from the dynamics model's rollout of frame 0's slots under the "
            "recorded actions.",
            f"![Predicted versus real rollout, {entry['label']}](rollout_{stem}.png)",
            "PSNR and SSIM of each predicted frame against the recorded one:",
            metric_table(psnrs, ssims),
        ]
    )


def table_row(cells: list[str]) -> str:
    return "| " + " | ".join(cells) + " |"


def separator_below(header: str) -> str:
    """The Markdown line under a table's `header` row."""
    return "| --- " * (header.count("|") - 1) + "|"


def score(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.3f}"


def pair_or_none(scores: dict, first: str, second: str) -> str:
    """ "a / b" of two scores, or "n/a" where the model has none (e.g. attention scores of an
    auto-encoder)."""
    return f"{score(scores[first])} / {score(scores[second])}" if first in scores else "n/a"


def measure_decomposition(entry: dict, base: Path) -> dict:
    """The entry's FG-ARI and mBO scores (`evaluation.decomposition`) and tracking drift
    (`evaluation.tracking`, under ``drift``)."""
    policy = SlotMPCPolicy.from_trained(base / entry["checkpoint"], ("savi",), "Measuring slot decomposition")
    episodes = EncodedEpisodes.of_policy(policy, base / entry["dataset_root"], entry.get("episodes"))
    return decomposition_metrics(episodes) | {"drift": tracking_drift(episodes)}


def decomposition_row(entry: dict, scores: dict) -> str:
    """One table row: FG-ARI and mBO afresh and tracked, and the tracked slots' drift over the episodes."""
    drift = scores["drift"]
    cells = [
        entry["label"],
        entry["lever"],
        entry["training"],
        *(score(scores[key]) for key in ("fg_ari", "mbo", "fg_ari_tracked", "mbo_tracked")),
        pair_or_none(scores, "fg_ari_planned", "mbo_planned"),
        pair_or_none(scores, "fg_ari_fixed_masks", "mbo_fixed_masks"),
        pair_or_none(scores, "fg_ari_attention_tracked", "mbo_attention_tracked"),
        pair_or_none(scores, "fg_ari_targets", "mbo_targets"),
        f"{drift['slot_norm_tracked'][0]:.1f} / {drift['slot_norm_tracked'][-1]:.1f}",
        f"{drift['error_tracked'][-1]:.4f} / {drift['error_afresh'][-1]:.4f}",
        str(scores["frames"]),
    ]
    return table_row(cells)


def decomposition_section(entries: list[dict], measured: dict[str, dict]) -> list[str]:
    """The decomposition table, `measured` holding each entry's scores by label."""
    header = (
        "| checkpoint | lever | training | FG-ARI | mBO | FG-ARI tracked | mBO tracked | "
        "FG-ARI / mBO, tracked as it plans | FG-ARI / mBO, first frame's masks | "
        "FG-ARI / mBO, Slot Attention tracked | FG-ARI / mBO, grouped targets (ceiling) | "
        "slot norm tracked, first / last step | "
        "error tracked / afresh, last step | frames |"
    )
    table = [header, separator_below(header)]
    return [
        "## Slot decomposition",
        "\n".join(table + [decomposition_row(entry, measured[entry["label"]]) for entry in entries]),
        "FG-ARI and mBO of the hard slot masks against the simulator's object masks "
        "(`python -m lerobot_slotmpc.evaluation.decomposition`; background is the static scenery, the table "
        "counts as an object), for every frame encoded afresh, for slots tracked recursively through whole "
        "episodes (`select_action` with slot_tracking_window 0, the paper's), and tracked as the "
        "checkpoint's own `select_action` tracks them (its window and burn-in: the slots its planner sees); "
        "as a reference, the first frame's masks scored against every frame "
        "(what masks that ignore the image score), and Slot Attention's own assignment of the feature grid "
        "while tracking (before decoding); for a SAVi trained with `savi_mask_groups`, those grouped "
        "targets scored as masks: the most its slots reach by learning their targets exactly. "
        "Drift (`python -m lerobot_slotmpc.evaluation.tracking`): "
        "the mean slot norm at the first and last step of the episodes, and the reconstruction error (mean "
        "squared, pixels in [0, 1]) at the last step, tracked against encoded afresh.",
    ]


def percent(value: float | None) -> str:
    return "n/a" if value is None else f"{100 * value:.1f}%"


def planning_row(label: str, result: dict) -> str:
    """One table row of a planning_quality setting; n/a for what an older run did not record."""
    setting = " ".join(f"{key}={value}" for key, value in result["setting"].items()) or "its own"
    get = result.get
    cells = [
        label,
        f"{setting} ({result['planner']})",
        f"{result['initial_cost']:.4g} -> {result['planned_cost']:.4g}",
        percent(result["median_reduction"]),
        f"{result['action_change_mean']:.4f} / {result['action_change_max']:.4f}",
        score(get("recorded_cosine_mean")),
        f"{score(get('recorded_distance_initial_mean'))} -> {score(get('recorded_distance_planned_mean'))}",
        percent(get("recorded_plan_preferred_mean")),
        percent(get("recorded_plan_reduction")),
        percent(get("recorded_progress_mean")),
        percent(get("recorded_progress_reduction")),
        f"{result['ms_per_plan']:.0f}",
    ]
    return table_row(cells)


def planning_section(entries: list[dict], base: Path) -> list[str]:
    """The planning-quality table of every entry's settings, then how each entry was produced."""
    header = (
        "| run | setting (planner) | predicted goal cost, prior -> planned | median reduction | "
        "executed action change, mean / max | cosine toward the demonstration | "
        "distance to the demonstration's action, prior -> planned | demonstration preferred | "
        "demonstration's median reduction | recorded progress | recorded median reduction | ms per plan |"
    )
    body = [
        planning_row(entry["label"], setting)
        for entry in entries
        for setting in json.loads((base / entry["result"]).read_text())["settings"]
    ]
    return measurement_section(
        "Planning quality",
        header,
        body,
        "`python -m lerobot_slotmpc.evaluation.planning_quality` on held-out frames of recorded episodes, "
        "each planned toward its episode's last frame (medians over the problems but for the means named): "
        "the predicted goal cost of the prior's plan and of the planned one, the executed action's change, "
        "the cosine between that change and the demonstration's action minus the prior's, both actions' "
        "distances to the demonstration's; how often, and by how much (median relative reduction), the "
        "model predicts the demonstration's own plan over the horizon cheaper than the prior's; and how often "
        "the episode's own slots a horizon later are nearer the goal (no model: does the objective count the "
        "demonstration as progress), and the median fraction of the goal cost they remove (what following "
        "the demonstration for one horizon gains). Milliseconds are one plan's, for one problem.",
        entries,
    )


def measurement_section(
    title: str, header: str, body: list[str], caption: str, entries: list[dict]
) -> list[str]:
    """A section of measurement entries: the table (`header` row, then `body`), its caption, then each
    entry's JSON, hardware and commands."""
    produced = [
        f"- {entry['label']}: `{entry['result']}`, {entry['hardware']}\n\n{shell_block(entry['commands'])}"
        for entry in entries
    ]
    return [f"## {title}", "\n".join([header, separator_below(header), *body]), caption, *produced]


def prediction_row(label: str, result: dict) -> str:
    """One table row of an `evaluation.prediction` result."""
    predicted, held = result["slot_error"], result["slot_error_held"]
    other = result.get("slot_error_other_actions")
    below = sum(p < h for p, h in zip(predicted["per_step"], held["per_step"], strict=True))
    cells = [
        label,
        f"{result['clips']} x {result['horizon']} ({result['seeds']})",
        " / ".join(f"{r['mean']:.5f}" if r else "n/a" for r in (predicted, held, other)),
        " / ".join(f"{r['per_step'][0]:.5f}" for r in (predicted, held)),
        " / ".join(f"{r['per_step'][-1]:.5f}" for r in (predicted, held)),
        f"{below} of {result['horizon']}",
        score(result.get("action_effect")),
        f"{result['psnr']['mean']:.2f} / {result['psnr_savi']['mean']:.2f}",
    ]
    return table_row(cells)


def prediction_section(entries: list[dict], base: Path) -> list[str]:
    """The prediction table, one row per entry, then how each entry was produced."""
    header = (
        "| run | clips x steps (seeds) | slot error, predicted / held still / another clip's actions | "
        "first step, predicted / held still | last step, predicted / held still | "
        "steps predicted nearer than held still | action effect | PSNR, predicted / SAVi reconstruction |"
    )
    body = [prediction_row(e["label"], json.loads((base / e["result"]).read_text())) for e in entries]
    return measurement_section(
        "Prediction in slot space",
        header,
        body,
        "`python -m lerobot_slotmpc.evaluation.prediction` on held-out episodes cut into clips: cOCVP rolls "
        "each clip's first tracked slots out under its recorded actions, and its slots are compared with the "
        "slots SAVi tracks through the real frames (mean squared difference: the mean over the steps, and at "
        "the first and the last step), against holding the first slots still and against the rollout under "
        "another clip's actions. A model that has learnt the motion predicts nearer than held still; the "
        "action effect is the error's rise under another clip's actions as a fraction of the held slots' "
        "error; PSNR is of the decoded frames.",
        entries,
    )


def write_document(manifest_path: Path, out: Path, command: str) -> Path:
    """Write OUT/results.md and its PNGs from the manifest; returns the markdown's path."""
    manifest = load_manifest(manifest_path)
    base = manifest_path.parent
    out.mkdir(parents=True, exist_ok=True)
    sections = [
        "# Results",
        f"Generated by `{command}` from the evaluation outputs and checkpoints its manifest names; edit the "
        "manifest and rerun it rather than editing this file.",
    ]
    if manifest["rows"]:
        table = [row for run in manifest["rows"] for row in rows(run["label"], base / run["eval_dir"])]
        save_png(success_bar_plot(table), out / SUCCESS_PLOT)
        sections += [
            "## Success rates",
            format_table(table),
            "Successes over each run's lerobot-eval episodes with Wilson 95% intervals; mean max reward is the "
            "mean over episodes of each episode's highest reward (Meta-World's dense reward; robosuite's staged "
            "one, e.g. on stack 0.25 reached and grasped, 0.5-0.75 lifted, 1 stacked); planning time is the "
            "mean per step of the policy's planning log (per call for all environments of a batched evaluation; n/a "
            "where the run kept none).",
            f"![Success rates with Wilson 95% intervals]({SUCCESS_PLOT})",
        ]
        progress = [
            row for run in manifest["rows"] for row in progress_rows(run["label"], base / run["eval_dir"])
        ]
        if progress:
            sections += [
                "## Staged progress",
                format_progress(progress),
                "How far the episodes got, from each episode's highest staged reward (robosuite's shaping, "
                "`lerobot_slotmpc/evaluation/stages.py`): the episodes that reached each stage, and the median "
                "over episodes of the gripper's closest approach to the object, read off the reaching term of "
                "those that grasped nothing (0 for those that did).",
            ]
    if manifest["paired"]:
        eval_dirs = {run["label"]: base / run["eval_dir"] for run in manifest["rows"]}
        paired = [
            row for a, b in manifest["paired"] for row in paired_rows(*((x, eval_dirs[x]) for x in (a, b)))
        ]
        sections += [
            "## Paired comparisons",
            format_paired(paired),
            PAIRED_CAPTION,
        ]
    sections += ["## Notes", *manifest["notes"]] if manifest["notes"] else []
    sections += planning_section(manifest["planning"], base) if manifest["planning"] else []
    sections += prediction_section(manifest["prediction"], base) if manifest["prediction"] else []
    if manifest["rows"]:
        sections += ["## How each run was produced", *(run_section(run) for run in manifest["rows"])]
    if manifest["decomposition"]:
        measured = {entry["label"]: measure_decomposition(entry, base) for entry in manifest["decomposition"]}
        sections += decomposition_section(manifest["decomposition"], measured)
        (out / DECOMPOSITION_SCORES).write_text(json.dumps(measured, indent=2) + "\n")
    if manifest["figures"]:
        sections.append("## Slot decompositions and predicted rollouts")
        sections += [figure_section(entry, base, out) for entry in manifest["figures"]]
    path = out / "results.md"
    path.write_text("\n\n".join(sections) + "\n")
    return path


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("manifest", type=Path, help="the manifest JSON (schema: this module's docstring)")
    parser.add_argument(
        "--out",
        type=Path,
        required=True,
        help="folder for results.md and its PNGs, e.g. docs/cpu_profile/<task>",
    )
    args = parser.parse_args(argv)
    command = shlex.join(["python", "-m", "lerobot_slotmpc.evaluation.results_doc", *argv])
    print(f"wrote {write_document(args.manifest, args.out, command)}")


if __name__ == "__main__":
    run_then_exit(main)
