"""``ev-srm-compare`` (:mod:`agents.commands.compare`), as a script."""

import sys

from agents.commands.compare import main

if __name__ == "__main__":
    sys.exit(main())
