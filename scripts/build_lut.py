"""``ev-srm-build-lut`` (:mod:`agents.commands.build_lut`), as a script."""

import sys

from agents.commands.build_lut import main

if __name__ == "__main__":
    sys.exit(main())
