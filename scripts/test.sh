#!/usr/bin/env bash
# Set up .venv if needed, then lint and run the whole test suite, and its small cases once more
# with numba's JIT disabled (the kernels as plain Python).
source "$(dirname "${BASH_SOURCE[0]}")/_setup.sh"
ruff check .
mypy  # the files and settings of pyproject's [tool.mypy]
python -m pytest -q "$@"
NUMBA_DISABLE_JIT=1 python -m pytest -q -m "not slow" -p no:cacheprovider "$@"
NO_MKDOCS_2_WARNING=1 mkdocs build --strict --quiet --site-dir "$(mktemp -d)"  # the docs site
bash "$(dirname "${BASH_SOURCE[0]}")/check_packaging.sh"  # the wheel in a clean venv
