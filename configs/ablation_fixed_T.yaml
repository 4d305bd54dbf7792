# Ablation "fixed T": every step lasts 0.4 s. Layer over a stage config, e.g.
#   robot-rl train configs/teacher.yaml configs/ablation_fixed_T.yaml
# (robot-rl pipeline variant=fixed_T applies it to all three stages).
env:
  reference:
    fixed_step_time: 0.4
