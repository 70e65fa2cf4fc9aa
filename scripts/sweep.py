"""``ev-srm-sweep`` (:mod:`agents.commands.sweep`), as a script."""

import sys

from agents.commands.sweep import main

if __name__ == "__main__":
    sys.exit(main())
