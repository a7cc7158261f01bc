"""Every lerobot-train config in configs/ parses with LeRobot's parser and names a real stage (or the GC-BC
baseline) and a real task."""

from pathlib import Path

import draccus
import pytest
from lerobot.configs import parser
from lerobot.configs.train import TrainPipelineConfig

from lerobot_slotmpc import GCBCConfig
from lerobot_slotmpc.configuration_slot_mpc import STAGES, SlotMPCConfig
from lerobot_slotmpc.envs import TASKS

CONFIGS = sorted((Path(__file__).parents[1] / "configs").rglob("*.yaml"))
ALL_TASKS = {task for tasks in TASKS.values() for task in tasks}


def parse(path: Path) -> tuple[TrainPipelineConfig, SlotMPCConfig | GCBCConfig, str | None]:
    """Parse as lerobot-train does: a `policy.path` is set aside and the rest of `policy` becomes overrides."""
    parser._config_path_args.clear()
    parser._config_yaml_overrides.clear()
    cleaned = parser.extract_path_fields_from_config(str(path), TrainPipelineConfig.__get_path_fields__())
    config = draccus.parse(TrainPipelineConfig, config_path=cleaned, args=[])
    previous = parser._config_path_args.get("policy")
    policy = config.policy or draccus.parse(SlotMPCConfig, args=parser.get_yaml_overrides("policy"))
    return config, policy, previous


def test_every_task_has_a_config_per_stage_and_for_gcbc():
    names = {(p.parent.name, p.stem) for p in CONFIGS if p.parent.parent.name == "configs"}
    assert names == {(task, name) for task in ALL_TASKS for name in (*STAGES, "gcbc")}


@pytest.mark.parametrize("path", [p for p in CONFIGS if p.stem == "gcbc"], ids=lambda p: p.parent.name)
def test_gcbc_config_parses_and_learns_from_the_expert_data_of_its_task(path):
    config, policy, previous = parse(path)
    assert isinstance(policy, GCBCConfig) and previous is None
    assert Path(config.dataset.root).parts[-2:] == (path.parent.name, "expert")


@pytest.mark.parametrize(
    "path", [p for p in CONFIGS if p.stem != "gcbc"], ids=lambda p: str(p.relative_to(p.parents[2]))
)
def test_config_parses_and_names_a_stage_and_task(path):
    config, policy, previous = parse(path)
    assert isinstance(policy, SlotMPCConfig)
    assert policy.stage == path.stem in STAGES
    task = Path(config.dataset.root).parent.name
    assert task in ALL_TASKS and task == path.parent.name
    if policy.stage == "savi":
        assert previous is None
    else:  # a later stage continues from the previous stage's checkpoint of the same profile and task
        earlier = STAGES[STAGES.index(policy.stage) - 1]
        assert previous == str(Path(config.output_dir).parent / earlier / "checkpoints/last/pretrained_model")
