"""``ev-srm-reproduce`` (:mod:`agents.commands.reproduce`), as a script."""

import sys

from agents.commands.reproduce import main

if __name__ == "__main__":
    sys.exit(main())
