# Stage 2 of the `cpu` profile on lever-pull-v3: cOCVP on random-exploration data, SAVi frozen.
dataset:
  repo_id: local/lever-pull-v3_random
  root: data/lever-pull-v3/random
policy:
  path: outputs/cpu/lever-pull-v3/savi/checkpoints/last/pretrained_model
  stage: dynamics
batch_size: 16
num_workers: 2
steps: 2000
save_freq: 1000
log_freq: 50
output_dir: outputs/cpu/lever-pull-v3/dynamics
job_name: cpu_lever-pull-v3_dynamics
wandb:
  enable: false
