# Finetune continuation (not in the paper): every difficulty again, at full observation noise.
# The paper's curriculum never demotes, so the proposed finetune had every world at level 9
# (d in [0.9, 1]) from iteration 4142 to its end at 5981 (Terrain/level_mean in
# docs/figures/finetune_s9_h100.csv): its last 1840 iterations saw no mid-difficulty course, where
# short stone spacing with small step-ups is ~4 times as common as at d = 1 and where the shipped
# student fails most (docs/training.md). Not a proven cause: the no-momentum finetune had every
# world at level 9 for its last 938 iterations (from 3231 of 4168) and scores 0.997 at d = 0.5.
# This run trains on the failing courses again. Levels drawn uniformly from
# 0..max_level each episode, as in the distillation. Continue a finetuned student with a start
# state from scripts/compose_checkpoint.py:
#   robot-rl train configs/finetune.yaml configs/finetune_all_levels.yaml init_checkpoint=<start state>
env:
  levels:
    mode: random
  curriculum:
    policy_noise:
      params:
        # the student was finetuned at full noise already: no ramp from 0
        ramp_steps: 0
agent:
  experiment_name: finetune_all_levels
