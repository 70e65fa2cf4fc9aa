#!/usr/bin/env bash
# Set up .venv if needed, then run the main job: an open-loop acceleration of the paper's vehicle
# with both of the paper's angle sets; figures and a table under results/.
source "$(dirname "${BASH_SOURCE[0]}")/_setup.sh"
python scripts/open_loop.py "$@"
