# Stage 2 of Slot-MPC on stack at the paper's settings: cOCVP on random-exploration data, SAVi frozen.
# lerobot-train --config_path=configs/stack/dynamics.yaml
dataset:
  repo_id: local/stack_random
  root: data/stack/random
policy:
  path: outputs/stack/savi/checkpoints/last/pretrained_model
  stage: dynamics
batch_size: 64
steps: 100000
save_freq: 10000
output_dir: outputs/stack/dynamics
job_name: stack_dynamics
wandb:
  enable: false
