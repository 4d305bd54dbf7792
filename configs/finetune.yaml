# PLANC stage 3: student PPO on the full curriculum with observation noise (paper: up to 16k iterations).
# Needs finetune_init.pt (student weights + teacher critic/std), written by robot-rl pipeline.
task: G1-Stones-Finetune
agent:
  max_iterations: 16000
  experiment_name: finetune
