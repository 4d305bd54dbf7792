"""Build a PPO start state from the actor of one checkpoint and the critic of another.

    python scripts/compose_checkpoint.py --actor policies/g1_stones_student_finetuned/model_5981.pt \\
        --critic <sibling run>/model_4168.pt --out finetune_continue_init.pt
    robot-rl train configs/finetune.yaml configs/finetune_all_levels.yaml init_checkpoint=finetune_continue_init.pt

The shipped policies keep their actors only; training one on with PPO takes a critic from a run
with the same observations (``robot_rl.training.checkpoints.compose_ppo_checkpoint``).
"""

from __future__ import annotations

import argparse
import logging
import sys

from robot_rl.training.checkpoints import compose_ppo_checkpoint

log = logging.getLogger("compose_checkpoint")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--actor", required=True, help="checkpoint (or run folder) whose actor_state_dict is taken")
    parser.add_argument("--critic", required=True, help="checkpoint (or run folder) whose critic_state_dict is taken")
    parser.add_argument("--out", required=True, help="the start state to write (for init_checkpoint=...)")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s", datefmt="%H:%M:%S")
    try:
        out = compose_ppo_checkpoint(args.actor, args.critic, args.out)
    except (FileNotFoundError, ValueError) as err:
        log.error("%s", err)
        return 2
    log.info("actor of %s + critic of %s -> %s", args.actor, args.critic, out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
