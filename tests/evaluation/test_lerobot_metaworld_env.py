"""A checkpoint in LeRobot's own Meta-World env (`--env.type=metaworld`: 480x480 frames under `observation.image`,
no goal image in the observation) with a goal picture, through lerobot-eval's own rollout and processors."""

import numpy as np
import pytest
import torch
from lerobot.configs import PreTrainedConfig
from lerobot.envs.configs import MetaworldEnv
from lerobot.envs.factory import make_env, make_env_pre_post_processors
from lerobot.policies import make_policy, make_pre_post_processors
from lerobot.scripts.lerobot_eval import rollout
from PIL import Image

pytestmark = pytest.mark.slow


def test_a_checkpoint_plans_in_lerobots_metaworld_env_toward_a_goal_picture(tiny_checkpoint, tmp_path):
    env_config = MetaworldEnv(task="button-press-v3")
    (env,) = make_env(env_config, n_envs=1, use_async_envs=False)["button-press-v3"].values()
    env.envs[0]._max_episode_steps = 3  # LeRobot's episodes have 500 steps; 3 show the loop works
    first_frame = env.reset(seed=0)[0]["pixels"][0]
    assert first_frame.shape == (480, 480, 3)
    goal = tmp_path / "goal.png"  # a picture taken with the env's own camera
    Image.fromarray(first_frame).save(goal)

    # What `lerobot-eval --policy.path=CKPT --env.type=metaworld --policy.goal_image=PATH` builds.
    config = PreTrainedConfig.from_pretrained(tiny_checkpoint(4))
    config.pretrained_path, config.goal_image = tiny_checkpoint(4), str(goal)
    policy = make_policy(config, env_cfg=env_config).eval()
    preprocessor, postprocessor = make_pre_post_processors(
        config,
        pretrained_path=config.pretrained_path,
        preprocessor_overrides={"device_processor": {"device": "cpu"}},
    )
    env_preprocessor, env_postprocessor = make_env_pre_post_processors(env_config, config)
    with torch.no_grad():
        episode = rollout(
            env, policy, env_preprocessor, env_postprocessor, preprocessor, postprocessor, seeds=[0]
        )
    env.close()
    assert episode["action"].shape == (1, 3, 4)
    assert np.isfinite(episode["action"].numpy()).all()
    assert episode["success"].shape == (1, 3)
