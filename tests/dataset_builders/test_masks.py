"""Object masks in tiny real builds: exact round trip, aligned with the frames, following the objects."""

import numpy as np
import pytest

import dataset_builders.__main__ as cli
from dataset_builders import load_episode_metadata
from dataset_builders.config import BuildConfig
from dataset_builders.metadata import MASKS_KEY, load_mask_names
from lerobot_slotmpc.envs import make_simulator
from lerobot_slotmpc.evaluation.trajectories import EpisodeReader

# suite, task, an object to follow; frames are upright after a 180-degree turn (Meta-World) or as rendered
CASES = [("metaworld", "button-press-v3", "button box", True), ("robosuite", "stack", "cube A", False)]


@pytest.fixture(scope="module", params=CASES, ids=[case[1] for case in CASES])
def masked(request, tmp_path_factory):
    """(dataset root, simulator, object name, turned) for a 1-episode, 4-step random build with --masks."""
    suite, task, name, turned = request.param
    root = tmp_path_factory.mktemp(task) / "data"
    cli.main(
        [suite, "--task", task, "--kind", "random", "--root", str(root), "--episodes", "1"]
        + ["--episode-length", "4", "--workers", "1", "--masks"]
    )
    sim = make_simulator(suite, task)
    yield root, sim, name, turned
    sim.close()


def test_masks_are_on_for_eval_splits_only_unless_asked():
    def config(**settings):
        return BuildConfig(suite="metaworld", task="button-press-v3", kind="expert", root="x", **settings)

    assert config(split="eval").records_masks and not config(split="eval", masks=False).records_masks
    assert not config(episodes=1).records_masks and config(episodes=1, masks=True).records_masks


def test_stored_masks_replay_exactly_and_name_their_objects(masked):
    root, sim, _, _ = masked
    reader = EpisodeReader(root)
    assert reader.dataset.features[MASKS_KEY]["dtype"] == "uint8"
    assert load_mask_names(root) == list(sim.object_names)
    assert sim.object_names[:4] == ("background", "table", "robot arm", "gripper")
    stored = reader.column(0, MASKS_KEY).numpy()
    assert stored.shape == (4, 64, 64) and set(np.unique(stored)) <= set(range(len(sim.object_names)))
    episode = load_episode_metadata(root)[0]
    sim.restore(episode["seed"], episode["start_state"])
    for t, action in enumerate(reader.actions(0).numpy()):
        np.testing.assert_array_equal(sim.object_ids(), stored[t])
        sim.step(action)


def test_an_objects_mask_is_where_the_frame_shows_it_and_moves_with_it(masked):
    _, sim, name, turned = masked
    object_id = sim.object_names.index(name)
    geoms = np.flatnonzero(sim.geom_objects == object_id)
    centroids = []
    for seed in (0, 1):
        frame = sim.reset(seed)
        mask = sim.object_ids() == object_id
        alpha = sim.model.geom_rgba[geoms, 3].copy()
        sim.model.geom_rgba[geoms, 3] = 0  # hide the object: the pixels that change are the ones showing it
        changed = (sim.render() != frame).any(-1)
        sim.model.geom_rgba[geoms, 3] = alpha
        assert (changed & mask).sum() / (changed | mask).sum() > 0.95
        centroid = np.argwhere(mask).mean(0)
        middle = sim.data.geom_xpos[geoms[alpha > 0]].mean(0)
        assert np.linalg.norm(centroid - pixel_of(sim, middle, turned)) < 4
        centroids.append(centroid)
    assert np.linalg.norm(centroids[1] - centroids[0]) > 3, "the two seeds should place the object apart"


def pixel_of(sim, point: np.ndarray, turned: bool) -> np.ndarray:
    """(row, column) where the camera sees a world `point` in an upright frame (pinhole model)."""
    camera = sim.model.camera(sim.camera).id
    x, y, z = sim.data.cam_xmat[camera].reshape(3, 3).T @ (point - sim.data.cam_xpos[camera])
    size = sim.render().shape[0]
    focal = size / 2 / np.tan(np.deg2rad(sim.model.cam_fovy[camera]) / 2)
    row, column = size / 2 - focal * y / -z, size / 2 + focal * x / -z
    return np.array([size - row, size - column] if turned else [row, column])
