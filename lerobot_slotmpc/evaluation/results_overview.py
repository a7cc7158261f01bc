"""One page over several results pages: every task's rows, paired comparisons and scene-model scores.

    python -m lerobot_slotmpc.evaluation.results_overview OVERVIEW.json --out docs/results.md

Each task's page is written by `results_doc` from that task's evaluation outputs and checkpoints; this page
is drawn from the pages alone (their tables and decomposition.json), so the evaluation outputs of runs long
finished need not be kept. OVERVIEW.json is a JSON object; paths in it are relative to its folder:

- ``pages``: folders written by `results_doc`, in the order their tasks are shown;
- ``notes`` (optional): markdown paragraphs shown under the tables.

Columns a page lacks (pages written before `results_doc` gained them) are shown as n/a.
"""

import argparse
import json
import os
import shlex
import sys
from dataclasses import dataclass
from pathlib import Path

from .report import PAIRED_CAPTION
from .results_doc import DECOMPOSITION_SCORES, file_stem, pair_or_none

SUCCESS_HEADING = "Success rates"
PAIRED_HEADING = "Paired comparisons"
SUCCESS_COLUMNS = (
    "task",
    "method",
    "successes/n",
    "Wilson 95% CI",
    "mean max reward",
    "planning ms/step",
)
PAIRED_COLUMNS = (
    "task",
    "A",
    "B",
    "both solved",
    "only A",
    "only B",
    "neither",
    "exact McNemar p",
    "reward higher in A",
    "reward higher in B",
    "reward sign test p",
)


def markdown_tables(text: str) -> dict[str, list[dict[str, str]]]:
    """The first table under each heading of a Markdown page, as one dict (header -> cell) per row, keyed by
    the heading's text."""
    tables: dict[str, list[dict[str, str]]] = {}
    heading, lines = None, text.splitlines()
    for i, line in enumerate(lines):
        if line.startswith("#"):
            heading = line.lstrip("#").strip()
        elif line.startswith("|") and i + 1 < len(lines) and lines[i + 1].startswith("| ---"):
            if heading in tables:
                continue
            header = cells(line)
            body = []
            for row in lines[i + 2 :]:
                if not row.startswith("|"):
                    break
                body.append(dict(zip(header, cells(row), strict=True)))
            tables[heading] = body
    return tables


def cells(line: str) -> list[str]:
    return [cell.strip() for cell in line.strip().strip("|").split("|")]


@dataclass
class Page:
    """What one results page holds, as read back from its files."""

    folder: Path
    link: str  # the page's results.md, relative to the overview
    success: list[dict[str, str]]
    paired: list[dict[str, str]]
    decomposition: dict[str, dict]  # decomposition.json: scores by checkpoint label
    prediction: dict[str, dict[str, str]]  # per figure label, PSNR and SSIM by predicted step

    def slot_picture(self, label: str, out: Path) -> str | None:
        """The page's slot picture of a figure label, relative to the overview, if the page drew one."""
        picture = self.folder / f"slots_{file_stem(label)}.png"
        return relative(picture, out) if picture.exists() else None


def relative(path: Path, out: Path) -> str:
    return Path(os.path.relpath(path, out.parent)).as_posix()


def read_page(folder: Path, out: Path) -> Page:
    markdown = folder / "results.md"
    if not markdown.is_file():
        raise FileNotFoundError(
            f"{folder} has no results.md: list folders written by "
            "`python -m lerobot_slotmpc.evaluation.results_doc MANIFEST --out FOLDER`"
        )
    tables = markdown_tables(markdown.read_text())
    if SUCCESS_HEADING not in tables:
        raise ValueError(
            f"{markdown} has no '## {SUCCESS_HEADING}' table: an overview gathers pages with evaluation rows "
            "(a results_doc manifest with `rows`)"
        )
    scores = folder / DECOMPOSITION_SCORES
    prediction = {}
    for heading, table in tables.items():
        by_metric = {row["step"]: row for row in table if "step" in row}
        if {"PSNR (dB)", "SSIM"} <= by_metric.keys():
            prediction[heading] = by_metric
    return Page(
        folder=folder,
        link=relative(markdown, out),
        success=tables[SUCCESS_HEADING],
        paired=tables.get(PAIRED_HEADING, []),
        decomposition=json.loads(scores.read_text()) if scores.exists() else {},
        prediction=prediction,
    )


def table(columns: tuple[str, ...], body: list[list[str]]) -> str:
    lines = ["| " + " | ".join(columns) + " |", "| " + " | ".join("---" for _ in columns) + " |"]
    return "\n".join([*lines, *("| " + " | ".join(row) + " |" for row in body)])


def linked(text: str, page: Page) -> str:
    return f"[{text}]({page.link})"


def gathered_table(pages: list[Page], columns: tuple[str, ...], rows_of) -> str:
    """One table over the pages' rows (`rows_of(page)`), the first column the task linked to its page; a
    column a page lacks is n/a."""
    body = [
        [linked(row["task"], page), *(row.get(column, "n/a") for column in columns[1:])]
        for page in pages
        for row in rows_of(page)
    ]
    return table(columns, body)


def prediction_span(predicted: dict[str, dict[str, str]] | None) -> list[str]:
    """PSNR and SSIM at the first and the last predicted step, and how many steps were predicted."""
    if not predicted:
        return ["n/a"] * 3
    steps = [key for key in predicted["PSNR (dB)"] if key != "step"]
    return [f"{predicted[m][steps[0]]} -> {predicted[m][steps[-1]]}" for m in ("PSNR (dB)", "SSIM")] + [
        steps[-1]
    ]


def scene_table(pages: list[Page]) -> str:
    """Per scored checkpoint: its decomposition and its predicted frames' quality."""
    body = [
        [
            linked(label, page),
            pair_or_none(scores, "fg_ari", "mbo"),
            pair_or_none(scores, "fg_ari_tracked", "mbo_tracked"),
            pair_or_none(scores, "fg_ari_planned", "mbo_planned"),
            *prediction_span(page.prediction.get(label)),
        ]
        for page in pages
        for label, scores in page.decomposition.items()
    ]
    columns = (
        "checkpoint",
        "FG-ARI / mBO afresh",
        "FG-ARI / mBO tracked",
        "FG-ARI / mBO as planned",
        "PSNR (dB), step 1 -> last",
        "SSIM, step 1 -> last",
        "predicted steps",
    )
    return table(columns, body)


def write_overview(manifest_path: Path, out: Path, command: str) -> Path:
    """Write the overview page `out` (a .md file) from the pages the manifest lists; returns its path."""
    manifest = json.loads(manifest_path.read_text())
    if not manifest.get("pages"):
        raise ValueError(
            f"{manifest_path} lists no `pages`: give the folders results_doc wrote, one per task"
        )
    pages = [read_page(manifest_path.parent / folder, out) for folder in manifest["pages"]]
    sections = [
        "# Results",
        f"Generated by `{command}` from the results pages it links, each generated by "
        "`python -m lerobot_slotmpc.evaluation.results_doc` from its own evaluation outputs and checkpoints "
        "(the commands, commits, hardware and times of every row are on its page); edit the manifest and "
        "rerun it rather than editing this file.",
        "## Success rates",
        gathered_table(pages, SUCCESS_COLUMNS, lambda page: page.success),
        "Successes over each run's lerobot-eval episodes with Wilson 95% intervals, as on each task's page "
        "(the task links to it), where the row's settings and commands are.",
    ]
    if any(page.paired for page in pages):
        sections += [
            "## Paired comparisons",
            gathered_table(pages, PAIRED_COLUMNS, lambda page: page.paired),
            PAIRED_CAPTION,
        ]
    if any(page.decomposition for page in pages):
        sections += [
            "## Scene model of each Slot-MPC checkpoint",
            scene_table(pages),
            "FG-ARI and mBO of the hard slot masks against the simulator's object masks, for frames encoded "
            "afresh, for slots tracked recursively through whole evaluation episodes (the paper's "
            "`select_action`) and tracked as the checkpoint's own `select_action` tracks them (n/a: measured "
            "before that column existed); "
            "PSNR and SSIM of the frames decoded from the dynamics model's rollout against the recorded ones, "
            "at the first and last predicted step (each page's figures section).",
        ]
    sections += ["## Notes", *manifest["notes"]] if manifest.get("notes") else []
    pictures = [
        f"![Slot decomposition, {label}]({picture})"
        for page in pages
        for label in page.decomposition
        if (picture := page.slot_picture(label, out))
    ]
    if pictures:
        sections += [
            "## Slot decompositions",
            "Each checkpoint's slots on one evaluation episode (one row per frame: the input frame, its "
            "reconstruction, then per slot its mask and its masked RGB), from its page:",
            *pictures,
        ]
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n\n".join(sections) + "\n")
    return out


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("manifest", type=Path, help="the overview's JSON (schema: this module's docstring)")
    parser.add_argument("--out", type=Path, default=Path("docs/results.md"), help="the page to write")
    args = parser.parse_args(argv)
    command = shlex.join(["python", "-m", "lerobot_slotmpc.evaluation.results_overview", *argv])
    print(f"wrote {write_overview(args.manifest, args.out, command)}")


if __name__ == "__main__":
    main()
