"""The overview page, drawn from results pages alone: from pages results_doc writes now, and docs/results.md
from the committed pages it names."""

import json
import shutil
from pathlib import Path

import pytest

from lerobot_slotmpc.evaluation import results_doc
from lerobot_slotmpc.evaluation.results_overview import main, markdown_tables, write_overview
from tests.evaluation.test_report import write_eval_dir

DOCS = Path(__file__).resolve().parents[2] / "docs"
COMMAND = "python -m lerobot_slotmpc.evaluation.results_overview docs/overview.json --out docs/results.md"


def write_page(folder: Path, successes: dict[str, list[bool]]) -> None:
    """A results_doc page over fake lerobot-eval outputs, one row per label, the first two paired."""
    folder.mkdir()
    for label, episodes in successes.items():
        write_eval_dir(folder / label, episodes, planning_seconds=[0.1, 0.3])
    run = {"train_commands": ["lerobot-train --steps=2"], "hardware": "2-core CPU", "training_time": "1 min"}
    manifest = {
        "rows": [{"label": label, "eval_dir": label} | run for label in successes],
        "paired": [list(successes)[:2]],
    }
    (folder / "manifest.json").write_text(json.dumps(manifest))
    results_doc.main([str(folder / "manifest.json"), "--out", str(folder / "page")])


def test_overview_gathers_each_pages_rows_and_pairs_with_links(tmp_path):
    write_page(tmp_path / "a", {"gradient": [True] * 3 + [False], "prior": [True, False, True, False]})
    write_page(tmp_path / "b", {"mppi": [False, False], "none": [True, False]})
    overview = tmp_path / "overview.json"
    overview.write_text(json.dumps({"pages": ["a/page", "b/page"], "notes": ["Both runs were tiny."]}))
    main([str(overview), "--out", str(tmp_path / "docs" / "results.md")])
    text = (tmp_path / "docs" / "results.md").read_text()
    link = "[button-press-v3](../a/page/results.md)"
    assert f"| {link} | gradient | 3/4 | [0.30, 0.95] | n/a | 200.0 |" in text
    assert f"| {link} | prior | 2/4 | [0.15, 0.85] | n/a | 200.0 |" in text
    assert "| [button-press-v3](../b/page/results.md) | mppi | 0/2 |" in text
    assert f"| {link} | gradient | prior | 2 | 1 | 0 | 1 | 1 |" in text
    assert text.index("| gradient |") < text.index("| mppi |")  # pages in the manifest's order
    assert "## Notes\n\nBoth runs were tiny." in text
    assert "## Scene model" not in text  # no page scored a checkpoint


def test_committed_overview_is_what_its_pages_give(tmp_path):
    """docs/results.md is regenerated, not edited: drawn again from (a copy of) the pages docs/overview.json
    names, it is the same file, and its scene rows hold the decomposition.json scores of each page with a
    decomposition table."""
    docs = shutil.copytree(DOCS, tmp_path / "docs")
    write_overview(docs / "overview.json", docs / "results.md", COMMAND)
    assert (docs / "results.md").read_text() == (DOCS / "results.md").read_text(), (
        f"docs/results.md is not what results_overview makes of docs/overview.json: run `{COMMAND}`"
    )
    scene = markdown_tables((DOCS / "results.md").read_text())["Scene model of each Slot-MPC checkpoint"]
    pages = json.loads((DOCS / "overview.json").read_text())["pages"]
    measured = [
        page for page in pages if "\n## Slot decomposition\n" in (DOCS / page / "results.md").read_text()
    ]
    assert measured, "no page of the overview has a decomposition table"
    for page in measured:
        for label, scores in json.loads((DOCS / page / "decomposition.json").read_text()).items():
            row = next(row for row in scene if row["checkpoint"] == f"[{label}]({page}/results.md)")
            assert (
                row["FG-ARI / mBO tracked"] == f"{scores['fg_ari_tracked']:.3f} / {scores['mbo_tracked']:.3f}"
            )


def test_pages_without_rows_or_results_are_named(tmp_path):
    overview = tmp_path / "overview.json"
    overview.write_text(json.dumps({"pages": ["missing"]}))
    with pytest.raises(FileNotFoundError, match="missing has no results.md"):
        main([str(overview), "--out", str(tmp_path / "results.md")])
    (tmp_path / "pictures").mkdir()
    (tmp_path / "pictures" / "results.md").write_text(
        "# Results\n\n## Slot decompositions and predicted rollouts\n"
    )
    overview.write_text(json.dumps({"pages": ["pictures"]}))
    with pytest.raises(ValueError, match="no '## Success rates' table"):
        main([str(overview), "--out", str(tmp_path / "results.md")])
    assert not (tmp_path / "results.md").exists()
