"""``ev-srm-evaluate`` (:mod:`agents.commands.evaluate`), as a script."""

import sys

from agents.commands.evaluate import main

if __name__ == "__main__":
    sys.exit(main())
