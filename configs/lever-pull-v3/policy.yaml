# Stage 3 of Slot-MPC on lever-pull-v3 at the paper's settings: the policy prior on expert demonstrations.
# lerobot-train --config_path=configs/lever-pull-v3/policy.yaml
dataset:
  repo_id: local/lever-pull-v3_expert
  root: data/lever-pull-v3/expert
policy:
  path: outputs/lever-pull-v3/dynamics/checkpoints/last/pretrained_model
  stage: policy
batch_size: 64
steps: 20000
save_freq: 5000
output_dir: outputs/lever-pull-v3/policy
job_name: lever-pull-v3_policy
wandb:
  enable: false
