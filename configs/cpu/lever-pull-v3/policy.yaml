# Stage 3 of the `cpu` profile on lever-pull-v3: the policy prior on expert demonstrations.
dataset:
  repo_id: local/lever-pull-v3_expert
  root: data/lever-pull-v3/expert
policy:
  path: outputs/cpu/lever-pull-v3/dynamics/checkpoints/last/pretrained_model
  stage: policy
  # The prior as button-press-v3's validation split chose it (configs/cpu/button-press-v3/policy.yaml,
  # docs/cpu_profile, sessions 22-24), carried over rather than chosen again on lever-pull: it learns from
  # single frames parsed afresh (no burn-in, 128 a batch), per-slot standardised, read with the goal image's
  # slots; select_action parses every frame afresh.
  slot_burn_in: 0
  policy_frames: 1
  policy_input_normalization: per_slot
  slot_tracking_window: 1
  policy_goal_conditioned: true
  # Gradient MPC's step, chosen on lever-pull's validation split (docs/cpu_profile/lever-pull-v3/
  # validation_session34): Adam 0.005 solves as many episodes as the prior alone (9/20) and ends above its
  # highest reward in 15 of 20 (sign test p = 0.041); the paper's step (sgd 0.001) solves 8/20, larger
  # steps 3-8/20. On the evaluation split 23/50 against the prior's 24/50, the reward above in 31, below in
  # 19; with the prior trained with seeds 1000-5000, 70 against 62 (docs/cpu_profile/lever-pull-v3/seeds).
  gradient_optimizer: adam
  gradient_step_size: 0.005
batch_size: 128
num_workers: 2
steps: 2000
save_freq: 1000
log_freq: 50
output_dir: outputs/cpu/lever-pull-v3/policy
job_name: cpu_lever-pull-v3_policy
wandb:
  enable: false
