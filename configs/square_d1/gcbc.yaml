# The GC-BC baseline on square_d1: behaviour cloning on the expert demonstrations Slot-MPC's prior learns from,
# with goal images relabelled in hindsight. lerobot-train --config_path=configs/square_d1/gcbc.yaml
dataset:
  repo_id: local/square_d1_expert
  root: data/square_d1/expert
policy:
  type: gcbc
  push_to_hub: false
  goal_horizon: 128  # robosuite demonstrations run longer than Meta-World's
batch_size: 64
steps: 20000
save_freq: 5000
output_dir: outputs/square_d1/gcbc
job_name: square_d1_gcbc
wandb:
  enable: false
