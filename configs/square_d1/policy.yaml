# Stage 3 of Slot-MPC on square_d1 at the paper's settings: the policy prior on expert demonstrations.
# lerobot-train --config_path=configs/square_d1/policy.yaml
dataset:
  repo_id: local/square_d1_expert
  root: data/square_d1/expert
policy:
  path: outputs/square_d1/dynamics/checkpoints/last/pretrained_model
  stage: policy
batch_size: 64
steps: 20000
save_freq: 5000
output_dir: outputs/square_d1/policy
job_name: square_d1_policy
wandb:
  enable: false
