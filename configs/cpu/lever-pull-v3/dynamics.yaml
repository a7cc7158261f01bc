# Stage 2 of the `cpu` profile on lever-pull-v3: cOCVP on random-exploration data, SAVi frozen.
dataset:
  repo_id: local/lever-pull-v3_random
  root: data/lever-pull-v3/random
policy:
  path: outputs/cpu/lever-pull-v3/savi/checkpoints/last/pretrained_model
  stage: dynamics
  # cOCVP's residual update starts at zero, so the untrained model holds the slots still (paper profile:
  # PyTorch's default init). Session 13, button-press, step 450: slot error 0.00065 against 0.00182 with
  # the default init, 0.00086 for slots held still (docs/cpu_mask_supervised).
  predictor_zero_init_head: true
batch_size: 16
num_workers: 2
# The results pages train 900 steps (pipeline --dynamics-steps 900). 3600 on the same 80 random
# episodes solved the same 28/50 (docs/cpu_profile/lever-pull-v3/dynamics_steps); it predicts the
# demonstrations' slots worse from the fresh parses select_action plans from, and better from slots tracked
# as in training (docs/cpu_profile/lever-pull-v3/slot_tracking).
steps: 2000
save_freq: 1000
log_freq: 50
output_dir: outputs/cpu/lever-pull-v3/dynamics
job_name: cpu_lever-pull-v3_dynamics
wandb:
  enable: false
