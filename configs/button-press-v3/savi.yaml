# Stage 1 of Slot-MPC on button-press-v3 at the paper's settings: SAVi on random-exploration data.
# lerobot-train --config_path=configs/button-press-v3/savi.yaml
dataset:
  repo_id: local/button-press-v3_random
  root: data/button-press-v3/random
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
output_dir: outputs/button-press-v3/savi
job_name: button-press-v3_savi
wandb:
  enable: false
