"""Hub round trip offline: `lerobot-train --policy.push_to_hub=true` uploads, `from_pretrained(<repo id>)` reads.

The Hugging Face client is replaced at its API boundary (`HfApi`, `hf_hub_download`) by an in-memory Hub.
"""

import shutil
from pathlib import Path
from types import SimpleNamespace

import pytest
import torch
from lerobot.configs.default import DatasetConfig, WandBConfig
from lerobot.configs.train import TrainPipelineConfig
from lerobot.policies.factory import make_pre_post_processors
from lerobot.scripts.lerobot_train import train

from lerobot_slotmpc import SlotMPCPolicy

from .helpers import random_observation, tiny_config, write_synthetic_dataset

REPO_ID = "someone/slot_mpc_tiny"


class FakeHub:
    """Stores uploaded folders per repo and serves their files back."""

    def __init__(self, root: Path):
        self.root, self.commits = root, []

    def api(self, *args, **kwargs):
        hub = self

        class Api:
            def create_repo(self, repo_id, **kwargs):
                return SimpleNamespace(repo_id=repo_id)

            def upload_folder(self, *, repo_id, folder_path, commit_message, **kwargs):
                files = sorted(p.name for p in Path(folder_path).iterdir() if p.is_file())
                hub.commits.append({"repo_id": repo_id, "message": commit_message, "files": files})
                shutil.copytree(folder_path, hub.root / repo_id, dirs_exist_ok=True)
                return SimpleNamespace(repo_url=SimpleNamespace(url=f"https://huggingface.co/{repo_id}"))

        return Api()

    def download(self, repo_id, filename, **kwargs):
        path = self.root / repo_id / filename
        if not path.exists():
            raise FileNotFoundError(path)
        return str(path)


@pytest.fixture
def hub(tmp_path, monkeypatch):
    fake = FakeHub(tmp_path / "hub")
    import huggingface_hub
    import lerobot.configs.policies
    import lerobot.policies.pretrained
    import lerobot.processor.pipeline
    import lerobot.utils.hub

    for module in (lerobot.policies.pretrained, lerobot.utils.hub):
        monkeypatch.setattr(module, "HfApi", fake.api)
    for module in (lerobot.configs.policies, lerobot.policies.pretrained, lerobot.processor.pipeline):
        monkeypatch.setattr(module, "hf_hub_download", fake.download)
    monkeypatch.setattr(huggingface_hub.ModelCard, "validate", lambda self, *a, **k: None)
    return fake


@pytest.mark.slow
def test_push_to_hub_then_load_by_repo_id(tmp_path, hub):
    root = write_synthetic_dataset(tmp_path / "data", episodes=2)
    policy_config = tiny_config(planner="none", push_to_hub=True, repo_id=REPO_ID)
    policy_config.input_features, policy_config.output_features = {}, {}  # filled from the dataset
    config = TrainPipelineConfig(
        dataset=DatasetConfig(repo_id="local/synthetic", root=str(root)),
        policy=policy_config,
        output_dir=tmp_path / "out",
        steps=1,
        batch_size=2,
        num_workers=0,
        save_freq=1,
        wandb=WandBConfig(enable=False),
    )
    train(config)

    uploaded = {name for commit in hub.commits for name in commit["files"]}
    assert {"config.json", "model.safetensors", "train_config.json", "README.md"} <= uploaded
    assert {"policy_preprocessor.json", "policy_postprocessor.json"} <= uploaded
    card = (hub.root / REPO_ID / "README.md").read_text()
    assert "slot_mpc" in card and "pip install lerobot_policy_slotmpc" in card

    local = SlotMPCPolicy.from_pretrained(
        tmp_path / "out" / "checkpoints" / "last" / "pretrained_model"
    ).eval()
    remote = SlotMPCPolicy.from_pretrained(REPO_ID).eval()
    assert remote.trained_stages.tolist() == [True, False, False]
    for a, b in zip(local.state_dict().values(), remote.state_dict().values(), strict=True):
        torch.testing.assert_close(a, b, rtol=0, atol=0)
    preprocessor, postprocessor = make_pre_post_processors(remote.config, pretrained_path=REPO_ID)
    observation = preprocessor(random_observation(batch=1))
    assert observation["observation.image"].shape == (1, 3, 64, 64)
