# Finetune variant (not in the paper): a penalty on episodes that end by stalling, and twice the
# paper's share of descending stairs. The shipped student stands still on the start platform above
# stair risers deeper than ~0.1 m until the stall test ends its episode (docs/training.md); PLANC's
# per-step rewards are positive and it has no termination penalty, so standing still pays.
# Use on top of the finetune, e.g. continuing the shipped student:
#   robot-rl train configs/finetune.yaml configs/finetune_stall_penalty.yaml \
#       init_checkpoint=<finetune run>/model_5981.pt
env:
  rewards:
    stall_penalty:
      func: termination_penalty
      # x step_dt (0.02 s): -60 per stalled ending, about what 4 s of standing earns at the
      # per-step rewards' maximum (CLF 10 + holonomic 4 + 2 = 16 per second)
      weight: -3000.0
      params:
        terms: [stalled]
  terrain:
    # up stairs, down stairs, flat stones, height-varying stones, flat ground (paper: 0.1 0.1 0.4 0.4 0)
    type_proportions: [0.1, 0.2, 0.35, 0.35, 0.0]
