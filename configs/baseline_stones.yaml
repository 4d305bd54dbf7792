# End-to-end baseline, stage 2: flat stepping stones only, curriculum, from the flat-ground policy.
# Pass the stage-1 checkpoint: init_checkpoint=logs/baseline_flat/<run>
task: G1-Stones-Baseline
agent:
  max_iterations: 16000
  experiment_name: baseline_stones
