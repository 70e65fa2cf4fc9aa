#!/usr/bin/env bash
# Set up .venv if needed, then: ruff and mypy, the whole test suite, its small cases once more
# with numba's JIT disabled (the kernels as plain Python), the docs site built strictly, and the
# wheel installed and run in a clean venv.
source "$(dirname "${BASH_SOURCE[0]}")/_setup.sh"
ruff check .
mypy  # the files and settings of pyproject's [tool.mypy]
python -m pytest -q "$@"
NUMBA_DISABLE_JIT=1 python -m pytest -q -m "not slow" -p no:cacheprovider "$@"
NO_MKDOCS_2_WARNING=1 mkdocs build --strict --quiet --site-dir "$(mktemp -d)"  # the docs site
bash "$(dirname "${BASH_SOURCE[0]}")/check_packaging.sh"  # the wheel in a clean venv
