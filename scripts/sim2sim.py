"""``python scripts/sim2sim.py ...`` is ``robot-rl sim2sim ...`` (see ``robot_rl/tools/sim2sim.py``)."""

import sys

from robot_rl.cli import main

if __name__ == "__main__":
    sys.exit(main(["sim2sim", *sys.argv[1:]]))
