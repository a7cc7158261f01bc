# The GC-BC baseline on lever-pull-v3: behaviour cloning on the expert demonstrations Slot-MPC's prior learns from,
# with goal images relabelled in hindsight. lerobot-train --config_path=configs/lever-pull-v3/gcbc.yaml
dataset:
  repo_id: local/lever-pull-v3_expert
  root: data/lever-pull-v3/expert
policy:
  type: gcbc
  push_to_hub: false
batch_size: 64
steps: 20000
save_freq: 5000
output_dir: outputs/lever-pull-v3/gcbc
job_name: lever-pull-v3_gcbc
wandb:
  enable: false
