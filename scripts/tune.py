"""``ev-srm-tune`` (:mod:`agents.commands.tune`), as a script."""

import sys

from agents.commands.tune import main

if __name__ == "__main__":
    sys.exit(main())
