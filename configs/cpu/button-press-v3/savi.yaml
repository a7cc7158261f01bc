# Stage 1 of the `cpu` profile on button-press-v3: a model sized for a 2-core machine without a GPU.
# Later stages inherit these sizes from the checkpoint. lerobot-train --config_path=configs/cpu/button-press-v3/savi.yaml
dataset:
  repo_id: local/button-press-v3_random
  root: data/button-press-v3/random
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
  savi_mask_loss_weight: 1.0
  savi_mask_loss_unmatched: best_slot
  # One target per slot, [background, table, robot arm, gripper, button box, button] -> scene, table, arm
  # with gripper, box with button, so the matching cannot choose which objects get a slot. Without it the
  # profile did not reproduce (session 35, docs/cpu_profile/button-press-v3_session35, same data and seed,
  # first 10 evaluation episodes, tracked FG-ARI / mBO at step 2400): 0.196 / 0.265, one slot holding the
  # background, table and arm and three around the box (session 22's run: 0.616 / 0.403); with it
  # 0.735 / 0.434, and 0.783 / 0.469 with another seed. Downstream (session 36,
  # docs/cpu_profile/button-press-v3_session36, 50 evaluation episodes) its prior solves 44/50, the
  # prior on the rerun without it 42/50 (highest reward higher in 43 of 50).
  savi_mask_groups: [0, 1, 2, 2, 3, 3]
  savi_lr: 0.0004
  savi_warmup_steps: 150
  mppi_horizon: 8  # the dynamics is trained on 8-step rollouts here
  # Slots in the state planning sees them (docs/cpu_mask_supervised, session 12; the paper's: 0 and 0):
  # dynamics and policy clips tracked through 8 earlier frames, and the goal image tracked 8 times from the
  # current slots at every step. A goal parsed on its own was 0.15-0.19 (mean squared) from the slots tracked
  # up to it, where the scene changes 0.0025-0.0067 over 8 steps.
  slot_burn_in: 8
  goal_tracking_steps: 8
  # Gradient MPC: the paper's planner (plain steps of 0.001 on the Euclidean cost), chosen again for the prior
  # on the 7200-step SAVi (policy.yaml; sessions 36-38 set Adam there). The paper's step was first chosen on
  # button-press-v3's validation split for the prior trained with slot_burn_in 0 (docs/cpu_profile, session
  # 22): 10/20 episodes, as Adam 0.05 on the whitened cost (10/20, mean highest reward 1.09 against 1.34);
  # the prior alone 9/20, Adam 0.02 9/20, Adam 0.2 on the whitened cost (session 14's choice for the
  # burn-in-8 prior) 5/20, Adam 0.2 on the Euclidean cost 1/20.
  mppi_weighting: rescaled  # as in the MPPI rows of docs/cpu_first_run, run before "paper" became the default
batch_size: 8
num_workers: 2
# Three times the steps of sessions 22-37 (same data and seed, all 50 evaluation episodes; about 41 min alone
# on a 2-core AMD EPYC without AVX-512): tracked FG-ARI / mBO 0.848 / 0.515 after 7200 steps, 0.804 / 0.481
# after 4800 (the profile's in session 38) and 0.744 / 0.440 after 2400; the prior 50/50 on 7200 and 4800
# steps, 44/50 on 2400 (docs/cpu_profile/button-press-v3_savi7200 and button-press-v3_savi_steps).
steps: 7200
save_freq: 2400
log_freq: 50
output_dir: outputs/cpu/button-press-v3/savi
job_name: cpu_button-press-v3_savi
wandb:
  enable: false
