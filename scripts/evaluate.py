"""``python scripts/evaluate.py ...`` is ``robot-rl evaluate ...`` (see ``robot_rl/tools/evaluate.py``)."""

import sys

from robot_rl.cli import main

if __name__ == "__main__":
    sys.exit(main(["evaluate", *sys.argv[1:]]))
