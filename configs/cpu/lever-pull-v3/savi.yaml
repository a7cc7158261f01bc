# Stage 1 of the `cpu` profile on lever-pull-v3: a model sized for a 2-core machine without a GPU.
# Later stages inherit these sizes from the checkpoint. lerobot-train --config_path=configs/cpu/lever-pull-v3/savi.yaml
dataset:
  repo_id: local/lever-pull-v3_random
  root: data/lever-pull-v3/random
policy:
  type: slot_mpc
  stage: savi
  push_to_hub: false
  slot_dim: 64
  slot_mlp_dim: 128
  encoder_channels: 16
  encoder_layers: 3
  # A cheaper SAVi step (8 clips x 4 frames, 2-core Xeon without AVX512-BF16: 0.43 vs 1.87 s, and 3.0 vs
  # 5.2 s beside a test suite): Slot Attention reads a 32x32 feature map, the decoder works at 32x32.
  encoder_downsample: 2
  decoder_resolution: 32
  decoder_channels: 16
  transition_mlp_dim: 256
  predictor_token_dim: 128
  predictor_layers: 2
  predictor_heads: 4
  predictor_head_dim: 32
  predictor_mlp_dim: 512
  policy_token_dim: 128
  policy_layers: 2
  policy_heads: 4
  policy_head_dim: 32
  policy_mlp_dim: 512
  savi_frames: 4
  # SAVi learns from the simulator's object masks, a lever that reads the simulator in training only
  # (select_action needs just the camera frame and the goal image). button-press-v3, tracked through the
  # evaluation episodes (docs/decomposition): FG-ARI / mBO 0.72 / 0.41 at step 2400, against 0.00 / 0.11 for
  # the unsupervised SAVi at step 400. Objects the matching leaves over join their best slot (best_slot):
  # the hand is read from its slots at a third of the error of those without it (docs/cpu_mask_supervised).
  # No target groups, unlike button-press: with button-press's savi_mask_groups=[0,1,2,2,3,3] the slots score
  # higher (tracked 0.777 / 0.423 against 0.366 / 0.272) but the prior solves 10/50 against 24/50
  # (docs/cpu_profile/lever-pull-v3/session37, session 37).
  savi_mask_loss_weight: 1.0
  savi_mask_loss_unmatched: best_slot
  savi_lr: 0.0004
  savi_warmup_steps: 150
  mppi_horizon: 8  # the dynamics is trained on 8-step rollouts here
  # Slots in the state planning sees them (docs/cpu_mask_supervised, session 12; the paper's: 0 and 0):
  # dynamics and policy clips tracked through 8 earlier frames, and the goal image tracked 8 times from the
  # current slots at every step. A goal parsed on its own was 0.15-0.19 (mean squared) from the slots tracked
  # up to it, where the scene changes 0.0025-0.0067 over 8 steps.
  slot_burn_in: 8
  goal_tracking_steps: 8
  # Gradient MPC keeps the paper's step (0.001, plain gradient, Euclidean cost), chosen on lever-pull-v3's
  # validation split (docs/cpu_profile/lever-pull-v3/validation, session 17): no step that moved the actions
  # solved more of its 20 episodes than the prior alone (3/20): Adam on the whitened cost 3, 1, 0 at steps
  # 0.02, 0.05, 0.2; normalised steps, and Adam 0.05 on the Euclidean cost, 0. The button-press profile's
  # Adam 0.2 on the whitened cost solved 0/50 evaluation episodes against the prior's 6/50. At the paper's
  # step the planner solves the prior's episodes (6/50, the same ones). On the goal-conditioned prior the
  # prior's stage (policy.yaml) sets Adam 0.005 instead, chosen again in session 34.
batch_size: 8
num_workers: 2
# 2400 steps, not 4800 (session 39, docs/cpu_profile/lever-pull-v3/savi_steps): the longer-trained SAVi scores
# higher (tracked 0.756 / 0.374) but its priors solve fewer episodes, 7.7 of 50 on average over three training
# seeds against 12.7 here (docs/cpu_profile/lever-pull-v3/seeds, session 40; one seed spans 2-24).
# SAVi's own seed decides whether its slots are objects: on one AVX512-BF16 EPYC seeds 1000 and 3000 collapse
# (tracked FG-ARI 0.18, 0.14), seed 2000 does not (0.75); the pipeline's --select-savi-seeds keeps the best
# (docs/cpu_profile/lever-pull-v3/savi_seeds, session 42), and with --savi-race-steps 400 it compares them at
# step 400, where the two that collapse already score lowest of eight seeds, and finishes only the best
# (docs/cpu_profile/lever-pull-v3/savi_race, session 44).
steps: 2400
save_freq: 800
log_freq: 50
output_dir: outputs/cpu/lever-pull-v3/savi
job_name: cpu_lever-pull-v3_savi
wandb:
  enable: false
