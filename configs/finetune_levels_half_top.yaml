# Finetune continuation (not in the paper), after configs/finetune_all_levels.yaml: levels drawn
# with half the courses at the top level and the other half uniform over 0-8. On every level
# uniformly (a tenth of the courses at level 9) the shipped student stopped stalling at d = 0.5
# (height-varying 0.986 -> 0.999) but fell more at d = 1.0 (0.992 -> 0.980, then 0.969 after 1233
# more iterations; docs/training.md). This mix keeps the mid-difficulty courses in every batch
# and gives the hardest level five times their uniform share. Layer it on the all-levels file:
#   robot-rl train configs/finetune.yaml configs/finetune_all_levels.yaml configs/finetune_levels_half_top.yaml \
#       init_checkpoint=<start state>
env:
  levels:
    mode: random
    random_weights: [1, 1, 1, 1, 1, 1, 1, 1, 1, 9]
agent:
  experiment_name: finetune_levels_half_top
