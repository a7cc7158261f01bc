# Stage 2 of Slot-MPC on button-press-v3 at the paper's settings: cOCVP on random-exploration data, SAVi frozen.
# lerobot-train --config_path=configs/button-press-v3/dynamics.yaml
dataset:
  repo_id: local/button-press-v3_random
  root: data/button-press-v3/random
policy:
  path: outputs/button-press-v3/savi/checkpoints/last/pretrained_model
  stage: dynamics
batch_size: 64
steps: 100000
save_freq: 10000
output_dir: outputs/button-press-v3/dynamics
job_name: button-press-v3_dynamics
wandb:
  enable: false
