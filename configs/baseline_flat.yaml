# End-to-end baseline, stage 1: velocity walking on flat ground (numbers page: 2k iterations).
task: G1-Flat-Baseline
agent:
  max_iterations: 2000
  experiment_name: baseline_flat
