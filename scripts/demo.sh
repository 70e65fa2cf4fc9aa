#!/usr/bin/env bash
# Set up .venv if needed, then run the main job: the paper's two controllers on its two
# experiments (figures, metrics and the seven claims under results/), the benchmark of the
# shipped agent against the classical controllers on the test split (results/benchmark.md), and
# the open-loop acceleration of both angle sets. The Pareto figure: compare_agent.py --pareto.
source "$(dirname "${BASH_SOURCE[0]}")/_setup.sh"
python scripts/reproduce_paper.py "$@"
python scripts/compare_agent.py
python scripts/open_loop.py
