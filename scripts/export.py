"""``python scripts/export.py ...`` is ``robot-rl export ...`` (see ``robot_rl/tools/export.py``)."""

import sys

from robot_rl.cli import main

if __name__ == "__main__":
    sys.exit(main(["export", *sys.argv[1:]]))
