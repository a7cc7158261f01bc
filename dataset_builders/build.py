"""Building one dataset: parallel rollouts, in-order writing, a resumable staging area and the final move.

While building, a sibling of the target directory, ``<root>.partial/``, holds:

- ``build.json``: the rollout settings the cached episodes belong to;
- ``episodes/``: every finished episode (one file per seed), kept across interrupted runs;
- ``dataset/``: the LeRobotDataset being written, rebuilt from the cache at the start of every run.

Workers roll out seeds in parallel; the main process consumes them in seed order, so the output does not
depend on the number of workers. The dataset reaches ``root`` only after ``finalize()`` succeeded; then the
partial directory is deleted. An interrupted build leaves ``root`` untouched and a rerun of the same command
resumes from the cached episodes; a cached episode that cannot be read back is removed and rolled out again.

The builder deletes only what it wrote: ``<root>.partial/`` is its own when it holds ``build.json``, and
``<root>.old/`` (where a dataset replaced by ``--overwrite`` waits until the new one is in place) when it holds
``replacing.json``; an empty folder counts as its own too. Any other folder at those paths stops the build
before it starts, and ``--overwrite`` replaces only a LeRobotDataset or an empty folder at ``root``.
"""

import json
import multiprocessing
import shutil
import sys
import zipfile
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path

from lerobot.datasets.lerobot_dataset import LeRobotDataset, LeRobotDatasetMetadata
from lerobot.datasets.utils import INFO_PATH
from tqdm import tqdm

from dataset_builders import rollout
from dataset_builders.config import BuildConfig
from dataset_builders.writer import DatasetWriter

_KEY_FILE = "build.json"  # in <root>.partial: the rollout settings of the cached episodes; marks it as ours
_OLD_MARKER = "replacing.json"  # in <root>.old: marks it as ours; the replaced dataset is its dataset/
# tqdm's default bar, but always in episodes per second (tqdm switches to seconds per episode below 1 ep/s).
_BAR = "{l_bar}{bar}| {n_fmt}/{total_fmt} [{elapsed}<{remaining}, {rate_noinv_fmt}{postfix}]"


def build(config: BuildConfig) -> dict:
    """Builds the dataset described by `config` at `config.root` and returns the build summary."""
    root = config.root
    partial, old = _sibling(root, "partial"), _sibling(root, "old")
    _check_surroundings(config)
    _prepare_partial(partial, config)
    _drop_damaged_episodes(partial / "episodes")
    staging = partial / "dataset"
    shutil.rmtree(staging, ignore_errors=True)
    writer = DatasetWriter(config, staging)
    try:
        attempts, moved, info = _write_episodes(config, writer, partial / "episodes")
    except BaseException:
        cached = len(list((partial / "episodes").glob("seed_*.npz")))
        print(
            f"build interrupted: {cached} episodes are cached in {partial}; rerun to resume", file=sys.stderr
        )
        raise
    kept = len(writer.rows)
    if kept < config.num_episodes:
        raise RuntimeError(
            f"the expert solved only {kept} of {attempts} episodes; {config.num_episodes} requested"
        )
    summary = _summary(config, info, attempts, kept, moved)
    writer.finalize(summary)
    if LeRobotDatasetMetadata(config.repo_id, root=staging).total_episodes != kept:
        raise RuntimeError(f"the finalized dataset in {staging} does not hold {kept} episodes")
    _check_surroundings(config)  # again: hours may have passed since the first check
    _move_into_place(staging, root, old)
    shutil.rmtree(partial)
    if config.push_to_hub:
        LeRobotDataset(config.repo_id, root=root).push_to_hub()
    return summary


def _write_episodes(config: BuildConfig, writer: DatasetWriter, cache_dir: Path) -> tuple[int, int, dict]:
    """Rolls out (or loads) episodes in seed order and writes the kept ones; returns attempts, how many kept
    episodes moved an object, and the simulator facts of the last episode."""
    jobs = (
        (
            config.suite,
            config.task,
            config.image_size,
            config.kind,
            config.seed_of(i),
            config.length,
            config.records_masks,
            cache_dir,
        )
        for i in range(config.max_attempts)
    )
    attempts = moved = 0
    description = f"{config.suite}/{config.task} {config.kind}"
    with tqdm(total=config.num_episodes, desc=description, unit="ep", bar_format=_BAR) as bar:
        for episode in _ordered_map(rollout.load_or_rollout, jobs, config.workers):
            attempts += 1
            if episode.success or config.kind == "random":
                writer.add(episode)
                moved += episode.object_moved
                bar.update()
            kept = len(writer.rows)
            stats = {"moved": f"{moved / max(kept, 1):.2f}"}  # fraction of kept episodes that moved an object
            if config.kind == "expert":
                stats["expert_success"] = f"{kept / attempts:.2f}"
            bar.set_postfix(stats)
            if kept == config.num_episodes:
                break
    return attempts, moved, episode.info


def _sibling(root: Path, suffix: str) -> Path:
    return root.with_name(f"{root.name}.{suffix}")


def _check_surroundings(config: BuildConfig) -> None:
    """Refuses to start (or finish) a build that would delete or take over a folder the builder did not write."""
    root = config.root
    if root.exists():
        if not config.overwrite:
            raise FileExistsError(f"{root} already exists; pass --overwrite to replace it")
        if not (root.is_dir() and (_is_empty(root) or (root / INFO_PATH).is_file())):
            raise FileExistsError(
                f"{root} is neither a LeRobotDataset (no {INFO_PATH}) nor an empty folder, and --overwrite "
                "replaces only those; move it away or choose another --root"
            )
    for folder, marker in ((_sibling(root, "partial"), _KEY_FILE), (_sibling(root, "old"), _OLD_MARKER)):
        if folder.exists() and not (folder.is_dir() and (_is_empty(folder) or (folder / marker).is_file())):
            raise FileExistsError(
                f"{folder} was not made by this builder (it has no {marker}) and is left untouched; move it "
                "away or choose another --root"
            )


def _is_empty(folder: Path) -> bool:
    return next(folder.iterdir(), None) is None


def _drop_damaged_episodes(cache_dir: Path) -> None:
    """Removes cached episodes that cannot be read back (truncated or corrupted files), so they are rolled out
    again instead of failing every rerun."""
    for path in sorted(cache_dir.glob("seed_*.npz")):
        try:
            with zipfile.ZipFile(path) as archive:
                damaged_member = archive.testzip()  # reads every member and checks its CRC
            reason = None if damaged_member is None else f"bad CRC in {damaged_member}"
        except (OSError, EOFError, zipfile.BadZipFile) as error:
            reason = f"{type(error).__name__}: {error}"
        if reason is not None:
            path.unlink()
            print(
                f"cached episode {path} is damaged ({reason}); removed, rolling it out again", file=sys.stderr
            )


def _prepare_partial(partial: Path, config: BuildConfig) -> None:
    """Creates the staging directory, or reuses it when it belongs to the same rollout settings."""
    key = config.rollout_key()
    key_file = partial / _KEY_FILE
    if key_file.exists() and json.loads(key_file.read_text()) != key:
        if not config.overwrite:
            raise FileExistsError(
                f"{partial} holds an unfinished build with other settings; delete it or pass --overwrite"
            )
        shutil.rmtree(partial)
    partial.mkdir(parents=True, exist_ok=True)
    key_file.write_text(json.dumps(key))


def _move_into_place(staging: Path, root: Path, old: Path) -> None:
    """Puts the finished dataset at `root`; a dataset already there waits in our marked `old` folder meanwhile."""
    shutil.rmtree(old, ignore_errors=True)  # checked to be ours: a leftover of an interrupted replacement
    if root.exists():
        old.mkdir()
        (old / _OLD_MARKER).write_text(json.dumps({"replaced": str(root)}))
        root.rename(old / "dataset")
    staging.rename(root)
    shutil.rmtree(old, ignore_errors=True)


def _summary(config: BuildConfig, info: dict, attempts: int, kept: int, moved: int) -> dict:
    return {
        **config.rollout_key(),
        "repo_id": config.repo_id,
        "episodes": kept,
        "attempts": attempts,
        "seeds": [config.seed_of(0), config.seed_of(attempts - 1)],
        "expert_success_rate": kept / attempts if config.kind == "expert" else None,
        "object_moved_fraction": moved / kept,
        "fps": info["fps"],
        "camera": info["camera"],
        "image_orientation": "upright",
        "max_episode_steps": info["max_episode_steps"],
        "task_description": info["description"],
    }


def _ordered_map(function: Callable, jobs: Iterable[tuple], workers: int) -> Iterator:
    """`function(*job)` for each job, in order; with several workers, a few jobs ahead run in spawned processes."""
    if workers == 1:
        for job in jobs:
            yield function(*job)
        return
    context = multiprocessing.get_context("spawn")
    with context.Pool(workers, initializer=rollout.init_worker) as pool:
        pending = deque()
        for job in jobs:
            pending.append(pool.apply_async(function, job))
            if len(pending) >= 2 * workers:
                yield pending.popleft().get()
        while pending:
            yield pending.popleft().get()
