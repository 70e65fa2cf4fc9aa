"""``ev-srm-train`` (:mod:`agents.train`), as a script."""

import sys

from agents.train import main

if __name__ == "__main__":
    sys.exit(main())
