# PLANC stage 1: privileged teacher, PPO, flat ground + level-0 courses (numbers page, teacher column).
task: G1-Stones-Teacher
agent:
  max_iterations: 3000
  experiment_name: teacher
