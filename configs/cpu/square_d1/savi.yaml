# Stage 1 of the `cpu` profile on square_d1: a model sized for a 2-core machine without a GPU.
# Later stages inherit these sizes from the checkpoint. lerobot-train --config_path=configs/cpu/square_d1/savi.yaml
dataset:
  repo_id: local/square_d1_random
  root: data/square_d1/random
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
  # (select_action needs just the camera frame and the goal image). Each of the 7 objects the matching leaves
  # over (4 slots) joins the slot that fits it best, as in the Meta-World profiles: left unsupervised (the
  # stack profile's choice), the matching supervised the small objects inside slots spread over the scene
  # and left the table to no slot; tracked FG-ARI / mBO on the evaluation episodes rose from 0.123 / 0.176
  # to 0.573 / 0.360 (2400 steps, docs/cpu_profile/square_d1_session30).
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
  # Gradient MPC plans with the paper's step (plain steps of 0.001 on the Euclidean cost), as on the other
  # three profiles. On square_d1's validation split (docs/cpu_profile/square_d1, sessions 19-20) every
  # setting that moved the action moved it away from the demonstration (Adam 0.2 on the whitened cost, the
  # earlier choice carried over from button-press-v3: distance 1.55 -> 2.09), and on stack the same setting
  # lowered the highest staged reward in all 20 validation episodes.
batch_size: 8
num_workers: 2
steps: 2000
save_freq: 1000
log_freq: 50
output_dir: outputs/cpu/square_d1/savi
job_name: cpu_square_d1_savi
wandb:
  enable: false
