"""``python scripts/play.py ...`` is ``robot-rl play ...`` (see ``robot_rl/tools/play.py``)."""

import sys

from robot_rl.cli import main

if __name__ == "__main__":
    sys.exit(main(["play", *sys.argv[1:]]))
