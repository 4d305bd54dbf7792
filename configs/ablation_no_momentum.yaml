# Ablation "fixed zdot_com": no momentum shaping, u_des = 0. Layer over a stage config, e.g.
#   robot-rl train configs/teacher.yaml configs/ablation_no_momentum.yaml
# (robot-rl pipeline variant=no_momentum applies it to all three stages).
env:
  reference:
    zero_momentum_shaping: true
