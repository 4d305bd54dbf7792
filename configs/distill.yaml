# PLANC stage 2: behaviour cloning of the teacher into the student (random levels, no noise).
# Needs the teacher: init_checkpoint=logs/teacher/<run>   (robot-rl pipeline passes it itself)
task: G1-Stones-Distill
agent:
  max_iterations: 500
  experiment_name: distill
