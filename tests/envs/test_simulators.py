"""The simulator layer on the real simulators: interface, seeded determinism, state restore, exploration."""

import numpy as np
import pytest

from lerobot_slotmpc.envs import TASKS, make_explorer, make_simulator

ALL_TASKS = [(suite, task) for suite, tasks in TASKS.items() for task in tasks]
EXPECTED = {"metaworld": (4, 80, "corner2"), "robosuite": (7, 20, "agentview")}


@pytest.fixture(scope="module", params=ALL_TASKS, ids=[task for _, task in ALL_TASKS])
def sim(request):
    simulator = make_simulator(*request.param)
    yield simulator
    simulator.close()


def test_unknown_suites_and_tasks_name_the_valid_choices():
    with pytest.raises(ValueError, match=r"unknown suite 'gym'; choose one of \['metaworld', 'robosuite'\]"):
        make_simulator("gym", "stack")
    with pytest.raises(ValueError, match=r"choose one of \['stack', 'square_d1'\]"):
        make_simulator("robosuite", "lift")


def test_interface(sim):
    action_dim, fps, camera = EXPECTED[sim.suite]
    assert (sim.action_dim, sim.fps, sim.camera) == (action_dim, fps, camera)
    np.testing.assert_array_equal(sim.action_low, -np.ones(action_dim))
    np.testing.assert_array_equal(sim.action_high, np.ones(action_dim))
    frame = sim.reset(0)
    assert frame.dtype == np.uint8 and frame.shape == (64, 64, 3)
    assert sim.system_state().dtype == np.float32 and sim.object_positions().shape[1] == 3
    frame, reward, success, info = sim.step(np.zeros(action_dim, np.float32))
    assert frame.shape == (64, 64, 3) and isinstance(reward, float) and isinstance(success, bool)
    assert isinstance(info, dict)


def test_state_names_name_the_state_values(sim):
    sim.reset(0)
    sim.step(np.full(sim.action_dim, 0.5, np.float32))
    state = dict(zip(sim.state_names, sim.system_state(), strict=True))
    assert len(state) == len(sim.state_names)  # unique names
    # the task bodies' named positions are theirs (Meta-World's hand is the hand body, not the tool centre)
    position_names = [name[:-2] for name in sim.state_names if name.endswith("_x")]
    objects = [name for name in position_names if name not in ("hand", "eef", "object2")]
    positions = [[state[f"{name}_{axis}"] for axis in "xyz"] for name in objects]
    if sim.suite == "metaworld":
        expected = sim.object_positions()
    else:
        expected = [sim.body_pose(name)[0] for name in objects]
    np.testing.assert_allclose(positions, expected, atol=1e-6)


def test_an_unsolved_step_is_rewarded_for_progress(sim):
    # Meta-World's reward is dense, robosuite's staged: both already reward the hand's distance to the object.
    sim.reset(0)
    _, reward, success, _ = sim.step(np.zeros(sim.action_dim, np.float32))
    assert not success and 0 < reward < 1


def test_resets_are_deterministic_per_seed(sim):
    first, state = sim.reset(3), sim.system_state()
    sim.step(np.full(sim.action_dim, 0.5, np.float32))
    np.testing.assert_array_equal(sim.reset(3), first)
    np.testing.assert_array_equal(sim.system_state(), state)
    other = sim.reset(4)
    assert not np.array_equal(other, first) and not np.array_equal(sim.system_state(), state)


def test_restore_returns_to_a_recorded_start(sim):
    first = sim.reset(7)
    start, state = sim.get_state(), sim.system_state()
    for _ in range(5):
        sim.step(np.ones(sim.action_dim, np.float32))
    sim.reset(8)
    np.testing.assert_array_equal(sim.restore(7, start), first)
    np.testing.assert_array_equal(sim.system_state(), state)


def test_exploration_is_seeded_bounded_and_temporally_correlated(sim):
    def actions(seed):
        sim.reset(seed)
        explore = make_explorer(sim, np.random.default_rng(seed))
        steps = []
        for _ in range(25):
            steps.append(explore())
            sim.step(steps[-1])
        return np.stack(steps)

    first = actions(1)
    np.testing.assert_array_equal(actions(1), first)
    assert not np.array_equal(actions(2), first)
    assert first.min() >= -1 and first.max() <= 1
    translation = first[:, :3] - first[:, :3].mean(axis=0)
    lag_one = (translation[1:] * translation[:-1]).sum() / (translation**2).sum()
    assert lag_one > 0.5, "exploration should move smoothly, not jitter"
