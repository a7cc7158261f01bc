# Stage 2 of Slot-MPC on lever-pull-v3 at the paper's settings: cOCVP on random-exploration data, SAVi frozen.
# lerobot-train --config_path=configs/lever-pull-v3/dynamics.yaml
dataset:
  repo_id: local/lever-pull-v3_random
  root: data/lever-pull-v3/random
policy:
  path: outputs/lever-pull-v3/savi/checkpoints/last/pretrained_model
  stage: dynamics
batch_size: 64
steps: 100000
save_freq: 10000
output_dir: outputs/lever-pull-v3/dynamics
job_name: lever-pull-v3_dynamics
wandb:
  enable: false
