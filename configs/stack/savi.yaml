# Stage 1 of Slot-MPC on stack at the paper's settings: SAVi on random-exploration data.
# lerobot-train --config_path=configs/stack/savi.yaml
dataset:
  repo_id: local/stack_random
  root: data/stack/random
policy:
  type: slot_mpc
  stage: savi
  push_to_hub: false
  dynamics_horizon: 15
  gradient_horizon: 15
batch_size: 64
steps: 100000
save_freq: 10000
output_dir: outputs/stack/savi
job_name: stack_savi
wandb:
  enable: false
