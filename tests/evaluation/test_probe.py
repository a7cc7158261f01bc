"""Linear probes of the recorded simulator state and actions from slots, and the prior's own actions."""

import json

import pytest
import torch

from lerobot_slotmpc import SlotMPCPolicy
from lerobot_slotmpc.envs import make_simulator
from lerobot_slotmpc.evaluation.probe import main, probe_r2, r2_score, ridge_r2, slot_probes
from lerobot_slotmpc.evaluation.trajectories import EncodedEpisodes, EpisodeReader
from lerobot_slotmpc.modeling_slot_mpc import parse_goal

from ..policy.helpers import trained_policy


def test_ridge_r2_is_near_one_for_a_linear_target_and_near_zero_for_noise():
    torch.manual_seed(0)
    x = torch.randn(400, 6, dtype=torch.float64)
    linear = x @ torch.randn(6, 1, dtype=torch.float64) + 0.01 * torch.randn(400, 1, dtype=torch.float64)
    noise = torch.randn(400, 1, dtype=torch.float64)
    r2 = ridge_r2(
        x[:300], torch.cat([linear, noise], 1)[:300], x[300:], torch.cat([linear, noise], 1)[300:], 1.0
    )
    assert r2[0] > 0.99 and abs(r2[1]) < 0.1


def test_the_slot_that_holds_a_value_is_found_and_constant_values_are_marked():
    torch.manual_seed(0)
    slots = [torch.randn(30, 4, 8) for _ in range(6)]
    # value 0 is a linear read-out of slot 2; value 1 never changes
    states = [torch.stack([episode[:, 2] @ torch.arange(8.0), torch.ones(30)], 1) for episode in slots]
    r2 = probe_r2(slots, states, held_out=2, ridge=1.0)
    assert r2["slot"][0] == 2 and r2["best_slot"][0] > 0.99 and r2["all_slots"][0] > 0.99
    assert r2["varying"].tolist() == [True, False]
    with pytest.raises(ValueError, match="at least 2 episodes"):
        probe_r2(slots[:1], states[:1], held_out=1, ridge=1.0)


def test_cli_probes_the_named_state_of_a_real_eval_split(tiny_checkpoint, metaworld_eval, capsys):
    names = EpisodeReader(metaworld_eval).dataset.features["observation.environment_state"]["names"]
    simulator = make_simulator("metaworld", "button-press-v3")
    assert names == list(simulator.state_names) and "button_x" in names
    simulator.close()
    checkpoint = tiny_checkpoint(4)
    main(["--policy-path", str(checkpoint), "--dataset-root", str(metaworld_eval)])
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert (result["fit_episodes"], result["scored_episodes"]) == (1, 1)
    # the hand moves in every episode; the second object's values are zero in this one-object task
    assert {"hand_x", "hand_y", "hand_z"} <= result["r2"].keys()
    assert not any(name.startswith("object2") for name in result["r2"])
    assert all(value["slot"] in range(4) for value in result["r2"].values())  # the tiny model's 4 slots
    # the demonstrations move the hand in x, y and z; the prior is scored on the held-out (second) episode
    assert {"action[0]", "action[1]", "action[2]"} <= result["r2"].keys()
    assert result["prior_r2"].keys() == {name for name in result["r2"] if name.startswith("action")}
    policy = SlotMPCPolicy.from_pretrained(checkpoint)
    slots = EncodedEpisodes.of_policy(policy, metaworld_eval).slots(1)
    recorded = EpisodeReader(metaworld_eval).actions(1).double()
    with torch.no_grad():
        for kind in ("tracked", "afresh"):
            expected = r2_score(policy.prior(slots[kind]).double(), recorded)
            assert result["prior_r2"]["action[0]"][kind] == pytest.approx(float(expected[0]), abs=1e-3)


def test_a_checkpoint_without_a_trained_prior_reports_only_the_probes(
    tiny_checkpoint, metaworld_eval, capsys
):
    path = tiny_checkpoint(4)
    policy = SlotMPCPolicy.from_pretrained(path)
    policy.trained_stages[2] = False
    policy.save_pretrained(path)
    main(["--policy-path", str(path), "--dataset-root", str(metaworld_eval)])
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert "prior_r2" not in result and "action[0]" in result["r2"]


def test_a_goal_conditioned_prior_is_scored_toward_its_episodes_last_frame(metaworld_eval):
    policy = trained_policy(policy_goal_conditioned=True, goal_tracking_steps=2)
    episodes = EncodedEpisodes.of_policy(policy, metaworld_eval)
    result = slot_probes(episodes, prior=policy.prior, goal_tracking_steps=2)
    slots = episodes.slots(1)["afresh"]  # the held-out episode
    goal = episodes.frames(1)[-1:].expand(len(slots), -1, -1, -1)
    with torch.no_grad():
        actions = policy.prior(slots, parse_goal(policy.scene, goal, slots, 2))
    expected = r2_score(actions.double(), EpisodeReader(metaworld_eval).actions(1).double())
    assert result["prior_r2"]["action[0]"]["afresh"] == pytest.approx(float(expected[0]), abs=1e-3)
