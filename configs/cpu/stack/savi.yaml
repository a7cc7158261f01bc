# Stage 1 of the `cpu` profile on stack: a model sized for a 2-core machine without a GPU.
# Later stages inherit these sizes from the checkpoint. lerobot-train --config_path=configs/cpu/stack/savi.yaml
dataset:
  repo_id: local/stack_random
  root: data/stack/random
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
  # (select_action needs just the camera frame and the goal image). stack, tracked through the evaluation
  # episodes (docs/decomposition): FG-ARI / mBO 0.42 / 0.30 after a 2000-step schedule. Supervising the
  # objects the matching leaves over (best_slot, the Meta-World profiles') gave no gain on stack.
  # The profile trains 7200 steps (33 min alone on a 2-core AMD EPYC): tracked FG-ARI / mBO 0.699 / 0.410
  # against 0.692 / 0.371 after 2400 on the same data (docs/cpu_profile/stack_savi_steps).
  savi_mask_loss_weight: 1.0
  savi_lr: 0.0004
  savi_warmup_steps: 150
  # The paper trains and plans stack over 15 steps (configs/stack/savi.yaml); this profile keeps 8, as on
  # its other tasks (dynamics_horizon and gradient_horizon at their defaults).
  mppi_horizon: 8  # the dynamics is trained on 8-step rollouts here
  # Slots in the state planning sees them (docs/cpu_mask_supervised, session 12; the paper's: 0 and 0):
  # dynamics and policy clips tracked through 8 earlier frames, and the goal image tracked 8 times from the
  # current slots at every step. A goal parsed on its own was 0.15-0.19 (mean squared) from the slots tracked
  # up to it, where the scene changes 0.0025-0.0067 over 8 steps.
  slot_burn_in: 8
  goal_tracking_steps: 8
  # Gradient MPC plans with the paper's step (plain steps of 0.001 on the Euclidean cost), chosen on stack's
  # validation split in session 27 (docs/cpu_profile/stack_demonstrations): from the prior on 50
  # demonstrations it leaves the prior's outcome as it was, as Adam 0.05 on the whitened cost does, while
  # button-press-v3's earlier choice, Adam 0.2 on the whitened cost, lowered the highest staged reward in all
  # 20 validation episodes (and in 45-50 of 50 evaluation episodes from each prior it was run from).
batch_size: 8
num_workers: 2
steps: 7200
save_freq: 1200
log_freq: 50
output_dir: outputs/cpu/stack/savi
job_name: cpu_stack_savi
wandb:
  enable: false
