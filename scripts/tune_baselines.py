"""``ev-srm-tune-baselines`` (:mod:`agents.commands.tune_baselines`), as a script."""

import sys

from agents.commands.tune_baselines import main

if __name__ == "__main__":
    sys.exit(main())
