# Stage 1 of Slot-MPC on square_d1 at the paper's settings: SAVi on random-exploration data.
# lerobot-train --config_path=configs/square_d1/savi.yaml
dataset:
  repo_id: local/square_d1_random
  root: data/square_d1/random
policy:
  type: slot_mpc
  stage: savi
  push_to_hub: false
  # MPPI plans 15 steps (the paper's MPPI table): cOCVP trains on 15-step rollouts so that no planned step
  # is extrapolated past its training horizon (gradient MPC keeps the paper's 8).
  dynamics_horizon: 15
batch_size: 64
steps: 100000
save_freq: 10000
output_dir: outputs/square_d1/savi
job_name: square_d1_savi
wandb:
  enable: false
