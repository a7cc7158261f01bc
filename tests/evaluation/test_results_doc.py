"""A results page regenerated from a tiny fake lerobot-eval output, a random-weight checkpoint and a synthetic
dataset; the pictures' layout on known inputs."""

import json

import numpy as np
import pytest
import torch
from PIL import Image

from lerobot_slotmpc.evaluation.figures import PALETTE, slot_decomposition, success_bar_plot
from lerobot_slotmpc.evaluation.planning_quality import main as planning_quality_main
from lerobot_slotmpc.evaluation.prediction import main as prediction_main
from lerobot_slotmpc.evaluation.report import rows
from lerobot_slotmpc.evaluation.results_doc import load_manifest, main
from lerobot_slotmpc.evaluation.trajectories import EpisodeReader
from lerobot_slotmpc.models.blocks import SceneDecoding
from tests.evaluation.test_report import write_eval_dir
from tests.policy.helpers import trained_policy, write_synthetic_dataset

TILE = 64 + 2  # a 64x64 frame and the gap after it


@pytest.fixture(scope="module")
def manifest(tmp_path_factory):
    """A manifest (with paths relative to its folder) over two fake runs and one figures entry."""
    root = tmp_path_factory.mktemp("results")
    write_eval_dir(root / "gradient", [True] * 32 + [False] * 18, planning_seconds=[0.2, 0.4])
    write_eval_dir(root / "prior", [True, False])
    trained_policy(slot_init="sampled").save_pretrained(root / "ckpt")  # random first slots, seeded pictures
    write_synthetic_dataset(root / "data", episodes=1, length=7)
    commands = {"hardware": "2-core CPU", "training_time": "3 min"}
    content = {
        "rows": [
            {"label": "slot-mpc", "eval_dir": "gradient", "train_commands": ["lerobot-train --steps=2"]}
            | commands
            | {"eval_commands": ["lerobot-eval --eval.n_episodes=50"]},
            {"label": "prior only", "eval_dir": "prior", "train_commands": ["lerobot-train --steps=1"]}
            | commands,
        ],
        "figures": [{"label": "synthetic scene", "checkpoint": "ckpt", "dataset_root": "data", "frames": 3}],
        "notes": ["Training steps limited both runs."],
    }
    path = root / "manifest.json"
    path.write_text(json.dumps(content))
    return path


@pytest.fixture(scope="module")
def generated(manifest):
    out = manifest.parent / "docs"
    main([str(manifest), "--out", str(out)])
    return out


def test_document_holds_the_table_the_commands_and_relative_picture_links(manifest, generated):
    text = (generated / "results.md").read_text()
    assert "| slot-mpc | button-press-v3 | 32/50 | 0.64 | [0.50, 0.76] | n/a | 300.0 |" in text
    assert "| prior only | button-press-v3 | 1/2 | 0.50 | [0.09, 0.91] | n/a |" in text
    assert f"python -m lerobot_slotmpc.evaluation.results_doc {manifest} --out {generated}" in text
    assert "```bash\nlerobot-train --steps=2\n```\n\nEvaluation:\n\n```bash\nlerobot-eval" in text
    assert "- hardware: 2-core CPU\n- training time: 3 min" in text
    assert "## Notes\n\nTraining steps limited both runs.\n\n## How each run was produced" in text
    assert "Checkpoint `ckpt` on episode 0 of `data`." in text
    assert "frames 0, 3, 6 (one row each)" in text
    assert "| PSNR (dB) |" in text and "| SSIM |" in text
    for name in ("success.png", "slots_synthetic-scene.png", "rollout_synthetic-scene.png"):
        assert f"]({name})" in text


def test_pictures_have_the_layout_of_their_contents(generated):
    num_slots = trained_policy().config.num_slots
    shapes = {p.name: np.asarray(Image.open(p)).shape for p in generated.glob("*.png")}
    assert shapes["slots_synthetic-scene.png"] == (3 * TILE - 2, (2 + 2 * num_slots) * TILE - 2, 3)
    assert shapes["rollout_synthetic-scene.png"] == (2 * TILE - 2, 6 * TILE - 2, 3)
    height, width, _ = shapes["success.png"]
    assert height == 300 and 120 < width < 400


def test_regenerating_gives_identical_markdown_and_pictures(manifest, generated):
    before = {p.name: p.read_bytes() for p in generated.iterdir()}
    main([str(manifest), "--out", str(generated)])
    assert {p.name: p.read_bytes() for p in generated.iterdir()} == before


def test_incomplete_manifests_are_refused(tmp_path):
    path = tmp_path / "manifest.json"
    path.write_text(json.dumps({"rows": [{"label": "x", "eval_dir": "x"}]}))
    with pytest.raises(ValueError, match="row 'x' lacks train_commands, hardware, training_time"):
        load_manifest(path)
    path.write_text(json.dumps({"rows": [], "figures": []}))
    with pytest.raises(
        ValueError, match="at least one lerobot-eval run in 'rows', or one entry in 'figures'"
    ):
        load_manifest(path)
    row = {"label": "x", "eval_dir": "x", "train_commands": [], "hardware": "cpu", "training_time": "1 min"}
    path.write_text(json.dumps({"rows": [row], "paired": [["x", "y"]]}))
    with pytest.raises(ValueError, match=r"each 'paired' entry names two row labels among \['x'\]"):
        load_manifest(path)
    path.write_text(json.dumps({"decomposition": [{"label": "savi", "checkpoint": "ckpt"}]}))
    with pytest.raises(ValueError, match="entry 'savi' lacks lever, dataset_root, training"):
        load_manifest(path)
    entry = {"label": "savi", "lever": "none", "checkpoint": "a", "dataset_root": "d", "training": "1 min"}
    path.write_text(json.dumps({"decomposition": [entry, entry | {"checkpoint": "b"}]}))
    with pytest.raises(ValueError, match=r"decomposition labels must be distinct .* got \['savi', 'savi'\]"):
        load_manifest(path)
    path.write_text(json.dumps({"planning": [{"label": "sweep", "result": "pq.json"}]}))
    with pytest.raises(ValueError, match="planning entry 'sweep' lacks commands, hardware"):
        load_manifest(path)
    path.write_text(json.dumps({"prediction": [{"label": "cocvp", "commands": []}]}))
    with pytest.raises(ValueError, match="prediction entry 'cocvp' lacks result, hardware"):
        load_manifest(path)


def test_paired_rows_compare_two_runs_episode_by_episode(tmp_path):
    write_eval_dir(tmp_path / "gradient", [True, True, True, False])
    write_eval_dir(tmp_path / "prior", [True, False, False, False])
    common = {"train_commands": [], "hardware": "2-core CPU", "training_time": "3 min"}
    rows_ = [
        {"label": "gradient", "eval_dir": "gradient"} | common,
        {"label": "prior", "eval_dir": "prior"} | common,
    ]
    (tmp_path / "manifest.json").write_text(json.dumps({"rows": rows_, "paired": [["gradient", "prior"]]}))
    main([str(tmp_path / "manifest.json"), "--out", str(tmp_path / "docs")])
    text = (tmp_path / "docs" / "results.md").read_text()
    assert "## Paired comparisons" in text
    assert "| gradient | prior | button-press-v3 | 1 | 2 | 0 | 1 | 0.5 |" in text
    assert "## Staged progress" not in text  # Meta-World's dense reward has no stages


def test_robosuite_runs_get_their_staged_progress(tmp_path):
    rewards = [0.1, 0.3, 0.6, 1.0]  # reached, grasped, lifted, stacked
    write_eval_dir(tmp_path / "prior", [False, False, False, True], max_rewards=rewards, task="stack")
    row = {
        "label": "prior",
        "eval_dir": "prior",
        "train_commands": [],
        "hardware": "cpu",
        "training_time": "1",
    }
    (tmp_path / "manifest.json").write_text(json.dumps({"rows": [row]}))
    main([str(tmp_path / "manifest.json"), "--out", str(tmp_path / "docs")])
    text = (tmp_path / "docs" / "results.md").read_text()
    assert "| method | task | successes/n | grasped | lifted | mean highest reward |" in text
    assert "| prior | stack | 1/4 | 3 | 2 | 0.500 | 0.0 cm |" in text


def test_planning_entries_give_a_table_of_each_setting(tiny_checkpoint, tmp_path):
    root = write_synthetic_dataset(tmp_path / "data", episodes=2, length=6)
    arguments = ["--policy-path", str(tiny_checkpoint(4)), "--dataset-root", str(root)]
    settings = [
        "--set",
        "planner=gradient",
        "--compare",
        "gradient_iterations=0",
        "--compare",
        "gradient_optimizer=adam",
    ]
    planning_quality_main(arguments + settings + ["--json", str(tmp_path / "pq.json")])
    older = json.loads((tmp_path / "pq.json").read_text())
    for number in ("recorded_plan_reduction", "recorded_progress_reduction"):
        del older["settings"][1][number]  # a run from before these numbers existed
    (tmp_path / "older.json").write_text(json.dumps(older))
    entry = {"commands": ["python -m lerobot_slotmpc.evaluation.planning_quality ..."], "hardware": "2-core"}
    planning = [
        entry | {"label": "tiny", "result": "pq.json"},
        entry | {"label": "old", "result": "older.json"},
    ]
    (tmp_path / "manifest.json").write_text(json.dumps({"planning": planning}))
    main([str(tmp_path / "manifest.json"), "--out", str(tmp_path / "docs")])
    text = (tmp_path / "docs" / "results.md").read_text()
    lines = [line for line in text.splitlines() if line.startswith(("| tiny |", "| old |"))]
    assert len(lines) == 4 and lines[0].startswith(
        "| tiny | planner=gradient gradient_iterations=0 (gradient) | "
    )
    still = older["settings"][0]
    assert f"| {100 * still['recorded_plan_reduction']:.1f}% |" in lines[0]
    assert "| 0.0% | 0.0000 / 0.0000 | 0.000 |" in lines[0]  # zero iterations leave the plan as it was
    assert (
        lines[3].startswith("| old | planner=gradient gradient_optimizer=adam (gradient) | ")
        and lines[3].count("n/a") == 2
    )
    assert (
        "- old: `older.json`, 2-core\n\n```bash\npython -m lerobot_slotmpc.evaluation.planning_quality"
        in text
    )


def test_prediction_entries_compare_the_slot_error_with_the_slots_held_still(tmp_path):
    policy = trained_policy()
    with torch.no_grad():
        policy.dynamics.head[1].bias.fill_(1.0)  # the predicted slots drift away at every step
    policy.save_pretrained(tmp_path / "ckpt")
    root = write_synthetic_dataset(tmp_path / "data", episodes=2, length=7)
    arguments = ["--policy-path", str(tmp_path / "ckpt"), "--dataset-root", str(root), "--horizon", "2"]
    prediction_main([*arguments, "--json", str(tmp_path / "prediction.json")])
    result = json.loads((tmp_path / "prediction.json").read_text())
    entry = {
        "label": "drifting",
        "result": "prediction.json",
        "commands": ["python -m ..."],
        "hardware": "cpu",
    }
    (tmp_path / "manifest.json").write_text(json.dumps({"prediction": [entry]}))
    main([str(tmp_path / "manifest.json"), "--out", str(tmp_path / "docs")])
    text = (tmp_path / "docs" / "results.md").read_text()
    error, held = result["slot_error"], result["slot_error_held"]
    assert "## Prediction in slot space" in text
    assert (
        f"| drifting | 6 x 2 (episode) | {error['mean']:.5f} / {held['mean']:.5f} / "
        f"{result['slot_error_other_actions']['mean']:.5f} | "
        f"{error['per_step'][0]:.5f} / {held['per_step'][0]:.5f} | "
        f"{error['per_step'][1]:.5f} / {held['per_step'][1]:.5f} | 0 of 2 | "
    ) in text
    assert "- drifting: `prediction.json`, cpu\n\n```bash\npython -m ...\n```" in text


def test_decomposition_entries_give_a_table_of_scores_and_drift(tiny_checkpoint, metaworld_eval, tmp_path):
    entry = {"label": "tiny savi", "lever": "none (unsupervised)", "training": "0 steps"}
    entry |= {"checkpoint": str(tiny_checkpoint(4)), "dataset_root": str(metaworld_eval), "episodes": 1}
    path = tmp_path / "manifest.json"
    path.write_text(json.dumps({"decomposition": [entry]}))
    main([str(path), "--out", str(tmp_path / "docs")])
    text = (tmp_path / "docs" / "results.md").read_text()
    assert "## Slot decomposition\n\n| checkpoint | lever | training | FG-ARI | mBO |" in text
    row = next(line for line in text.splitlines() if line.startswith("| tiny savi |"))
    cells = [cell.strip() for cell in row.strip("|").split("|")]
    assert cells[1:3] == ["none (unsupervised)", "0 steps"]
    fg_ari, mbo, fg_ari_tracked, mbo_tracked = map(float, cells[3:7])
    assert -1 <= fg_ari <= 1 and -1 <= fg_ari_tracked <= 1  # ARI falls below 0 for worse than chance
    assert 0 <= mbo <= 1 and 0 <= mbo_tracked <= 1
    attention_fg_ari, attention_mbo = map(float, cells[9].split(" / "))  # the tiny model is a SAVi
    assert -1 <= attention_fg_ari <= 1 and 0 <= attention_mbo <= 1
    assert cells[10] == "n/a"  # trained without grouped mask targets
    assert int(cells[-1]) == EpisodeReader(metaworld_eval).length(0)
    # the same scores, as data
    scores = json.loads((tmp_path / "docs" / "decomposition.json").read_text())["tiny savi"]
    assert [f"{scores[key]:.3f}" for key in ("fg_ari", "mbo", "fg_ari_tracked", "mbo_tracked")] == cells[3:7]
    assert cells[7] == f"{scores['fg_ari_planned']:.3f} / {scores['mbo_planned']:.3f}"
    assert scores["frames"] == int(cells[-1]) and len(scores["drift"]["slot_norm_tracked"]) > 1


def test_a_manifest_of_figures_alone_gives_a_page_of_pictures(manifest, tmp_path):
    content = json.loads(manifest.read_text())
    base = manifest.parent
    figures = [
        entry | {"checkpoint": str(base / "ckpt"), "dataset_root": str(base / "data")}
        for entry in content["figures"]
    ]
    path = tmp_path / "manifest.json"
    path.write_text(json.dumps({"figures": figures, "notes": ["Short runs."]}))
    main([str(path), "--out", str(tmp_path / "docs")])
    text = (tmp_path / "docs" / "results.md").read_text()
    assert "## Notes\n\nShort runs.\n\n## Slot decompositions and predicted rollouts" in text
    assert "## Success rates" not in text and "## How each run was produced" not in text
    assert sorted(p.name for p in (tmp_path / "docs").glob("*.png")) == [
        "rollout_synthetic-scene.png",
        "slots_synthetic-scene.png",
    ]


def test_bars_are_as_tall_as_their_rates(tmp_path):
    table = rows("a", write_eval_dir(tmp_path / "a", [True] * 16 + [False] * 34))
    table += rows("b", write_eval_dir(tmp_path / "b", [True] * 32 + [False] * 18))
    plot = success_bar_plot(table)
    area = [np.all(plot == colour, axis=-1).sum() for colour in PALETTE[:2]]
    assert area[1] / area[0] == pytest.approx(2, rel=0.1)


def test_slot_decomposition_shows_frame_reconstruction_then_mask_and_masked_rgb_per_slot():
    frame = torch.full((1, 3, 4, 4), 0.2)
    rgb = torch.stack([torch.full((3, 4, 4), 0.6), torch.full((3, 4, 4), 0.8)])[None]
    masks = torch.stack([torch.ones(1, 4, 4), torch.zeros(1, 4, 4)])[None]
    grid = slot_decomposition(frame, SceneDecoding(2 * frame, rgb, masks))
    tiles = [grid[0, 6 * j, 0] for j in range(6)]  # 4-pixel tiles, 2-pixel gaps
    assert [int(t) for t in tiles] == [51, 102, 255, 153, 0, 0]
