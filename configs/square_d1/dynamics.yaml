# Stage 2 of Slot-MPC on square_d1 at the paper's settings: cOCVP on random-exploration data, SAVi frozen.
# lerobot-train --config_path=configs/square_d1/dynamics.yaml
dataset:
  repo_id: local/square_d1_random
  root: data/square_d1/random
policy:
  path: outputs/square_d1/savi/checkpoints/last/pretrained_model
  stage: dynamics
batch_size: 64
steps: 100000
save_freq: 10000
output_dir: outputs/square_d1/dynamics
job_name: square_d1_dynamics
wandb:
  enable: false
