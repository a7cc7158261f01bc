"""The goal-conditioned evaluation env and its LeRobot env configs, without lerobot-eval."""

import numpy as np
import pytest
from lerobot.envs.utils import env_to_policy_features, preprocess_observation
from lerobot.utils.constants import OBS_IMAGE

from lerobot_slotmpc import SlotMPCConfig
from lerobot_slotmpc.envs.goal_env import RENDER_SCALE, GoalConditionedEnv
from lerobot_slotmpc.envs.lerobot_envs import GOAL_IMAGE_KEY, SlotMPCMetaWorldEnv, SlotMPCRobosuiteEnv
from lerobot_slotmpc.evaluation.trajectories import EvaluationTrajectories
from tests.evaluation.conftest import marked_copy


@pytest.fixture
def metaworld_env(metaworld_eval):
    env = GoalConditionedEnv("metaworld", "button-press-v3", str(metaworld_eval))
    yield env
    env.close()


@pytest.mark.parametrize("trajectory", [0, 1])
def test_first_observation_and_goal_are_the_trajectory_s_first_and_final_frames(metaworld_env, trajectory):
    observation, info = metaworld_env.reset(seed=1000 + trajectory)
    recorded = metaworld_env.trajectories
    assert metaworld_env.episode.trajectory == trajectory and info == {"is_success": False}
    np.testing.assert_array_equal(observation["pixels"]["frame"], recorded.frame(trajectory, 0))
    last = recorded.num_steps[trajectory]
    np.testing.assert_array_equal(observation["pixels"]["goal"], recorded.frame(trajectory, last))
    assert metaworld_env.observation_space.contains(observation)


def replay(env, actions) -> list[bool]:
    successes = []
    for action in actions:
        *_, terminated, _, info = env.step(action)
        assert terminated == info["is_success"]
        successes.append(info["is_success"])
    return successes


def test_replaying_the_recorded_actions_reaches_success_metaworld(metaworld_env):
    metaworld_env.reset(seed=1000)
    successes = replay(metaworld_env, metaworld_env.trajectories.trajectory(0).actions)
    assert any(successes) and not successes[0]


def test_replaying_the_recorded_actions_reaches_success_robosuite(robosuite_eval):
    env = GoalConditionedEnv("robosuite", "stack", str(robosuite_eval))
    env.reset(seed=0)
    successes = replay(env, env.trajectories.trajectory(0).actions)
    env.close()
    assert any(successes) and not successes[0]


def test_dino_wm_subtrajectory_starts_mid_trajectory_and_succeeds_on_the_goal_state(metaworld_eval):
    env = GoalConditionedEnv("metaworld", "button-press-v3", str(metaworld_eval), "dino_wm", 25)
    observation, _ = env.reset(seed=7)
    episode, recorded = env.episode, env.trajectories
    assert episode.end - episode.start == 25 and env._max_episode_steps == 50
    np.testing.assert_array_equal(
        observation["pixels"]["frame"], recorded.frame(episode.trajectory, episode.start)
    )
    np.testing.assert_array_equal(
        observation["pixels"]["goal"], recorded.frame(episode.trajectory, episode.end)
    )
    actions = recorded.trajectory(episode.trajectory).actions[episode.start : episode.end]
    assert replay(env, actions)[-1]  # the recorded end state is at distance 0 from the goal state
    env.close()


def test_episodes_are_deterministic_and_truncated_at_the_episode_length(metaworld_eval):
    env = GoalConditionedEnv("metaworld", "button-press-v3", str(metaworld_eval), episode_length=2)
    first, _ = env.reset(seed=3)
    step = env.step(np.zeros(4, np.float32))
    assert not step[3]
    assert env.step(np.zeros(4, np.float32))[3]  # truncated after 2 steps
    again, _ = env.reset(seed=3)
    np.testing.assert_array_equal(first["pixels"]["frame"], again["pixels"]["frame"])
    np.testing.assert_array_equal(
        step[0]["pixels"]["frame"], env.step(np.zeros(4, np.float32))[0]["pixels"]["frame"]
    )
    env.close()


def test_render_shows_the_current_frame_beside_the_goal(metaworld_env):
    observation, _ = metaworld_env.reset(seed=1000)
    image = metaworld_env.render()
    size = observation["pixels"]["frame"].shape[0] * RENDER_SCALE
    assert image.shape == (size, 2 * size + RENDER_SCALE, 3) and image.dtype == np.uint8
    np.testing.assert_array_equal(image[::RENDER_SCALE, :size:RENDER_SCALE], observation["pixels"]["frame"])
    np.testing.assert_array_equal(image[::RENDER_SCALE, -size::RENDER_SCALE], observation["pixels"]["goal"])


def test_observations_reach_the_policy_under_its_keys(metaworld_eval, metaworld_env):
    config = SlotMPCMetaWorldEnv(task="button-press-v3", dataset_root=str(metaworld_eval))
    observation, _ = metaworld_env.reset(seed=1000)
    batch = {key: value[None] for key, value in observation["pixels"].items()}
    env_preprocessor, _ = config.get_env_processors()
    policy_batch = env_preprocessor(preprocess_observation({"pixels": batch}))
    assert SlotMPCConfig().goal_image_key == GOAL_IMAGE_KEY
    for key, image in ((OBS_IMAGE, "frame"), (GOAL_IMAGE_KEY, "goal")):
        assert policy_batch[key].shape == (1, 3, 64, 64)
        np.testing.assert_allclose(
            policy_batch[key][0].permute(1, 2, 0).numpy() * 255, observation["pixels"][image]
        )
    features = env_to_policy_features(config)
    assert {key: tuple(f.shape) for key, f in features.items()} == {
        "action": (4,),
        OBS_IMAGE: (3, 64, 64),
        GOAL_IMAGE_KEY: (3, 64, 64),
    }
    assert config.fps == 80 and metaworld_env.metadata["render_fps"] == 80


def test_unknown_task_is_a_clear_error(metaworld_eval):
    with pytest.raises(
        ValueError, match=r"unknown slotmpc_robosuite task 'lift'; choose --env.task from \['stack'"
    ):
        SlotMPCRobosuiteEnv(task="lift", dataset_root=str(metaworld_eval))


def test_missing_evaluation_data_is_a_clear_error(tmp_path):
    with pytest.raises(ValueError, match="needs evaluation data: pass --env.dataset_root"):
        SlotMPCMetaWorldEnv(task="button-press-v3")
    with pytest.raises(FileNotFoundError, match="no LeRobotDataset"):
        SlotMPCMetaWorldEnv(task="button-press-v3", dataset_root=str(tmp_path / "missing"))


def test_data_of_another_task_or_a_training_split_is_refused(metaworld_eval, metaworld_marked_train):
    with pytest.raises(
        ValueError, match="evaluating metaworld/lever-pull-v3 needs its expert evaluation split"
    ):
        SlotMPCMetaWorldEnv(task="lever-pull-v3", dataset_root=str(metaworld_eval))
    with pytest.raises(ValueError, match="holds metaworld/button-press-v3 expert train"):
        SlotMPCMetaWorldEnv(task="button-press-v3", dataset_root=str(metaworld_marked_train))


def test_a_validation_split_serves_to_choose_settings(metaworld_eval, tmp_path_factory):
    val = marked_copy(metaworld_eval, "val", tmp_path_factory)
    SlotMPCMetaWorldEnv(task="button-press-v3", dataset_root=str(val))  # accepted by lerobot-eval's env
    assert len(EvaluationTrajectories(val, "metaworld", "button-press-v3").num_steps) == 2


def test_dino_wm_subtrajectory_longer_than_every_trajectory_is_a_clear_error(metaworld_eval):
    with pytest.raises(ValueError, match="no evaluation trajectory has 400 steps"):
        SlotMPCMetaWorldEnv(
            task="button-press-v3",
            dataset_root=str(metaworld_eval),
            protocol="dino_wm",
            subtrajectory_length=400,
        )


def test_episode_length_beyond_the_simulator_limit_is_a_clear_error(metaworld_eval):
    env = GoalConditionedEnv("metaworld", "button-press-v3", str(metaworld_eval), episode_length=501)
    with pytest.raises(ValueError, match="501 steps after 0 replayed ones exceed the 500-step episode limit"):
        env.reset(seed=0)
    env.close()
