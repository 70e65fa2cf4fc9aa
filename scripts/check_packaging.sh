#!/usr/bin/env bash
# Check the package as a user gets it, all in a temporary folder (removed at the end):
#  1. build the wheel (`pip wheel . --no-deps`) from a copy of the tree without its ignored files
#     (an in-tree build/ can leak stale modules into a wheel), and check it holds the package
#     data: the tables, the cycle CSVs, the shipped agent, the hyperparameters, the ripple map,
#     py.typed;
#  2. install the wheel alone (core deps numpy, numba, gymnasium) into a clean venv and run
#     scripts/check_core_install.py there from an empty folder: the installed package finds its
#     data, EVSRM-v2 steps and passes check_env, no matplotlib/torch/SB3 is installed or imported;
#  3. add the plot extra, check the render modes too, and run the main job from an empty folder
#     through the console command: `ev-srm-reproduce --out .`.
# Needs the package registry (or pip's cache) for the clean venv. PYTHON picks the interpreter
# (default: the python on PATH); the run takes a few minutes, most of it the main job.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
python="${PYTHON:-python}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
say() { echo "check_packaging [$((SECONDS))s]: $*"; }
SECONDS=0

say "1. wheel"
mkdir "$work/src" "$work/dist" "$work/empty" "$work/job"
tar -C "$root" --exclude=./.venv --exclude=./.git --exclude=./build --exclude=./dist \
  --exclude='*.egg-info' --exclude=__pycache__ --exclude=.numba_cache --exclude=.pytest_cache \
  --exclude=.ruff_cache --exclude=.mypy_cache --exclude=./runs --exclude=./results -cf - . \
  | tar -C "$work/src" -xf -
"$python" -m pip wheel --disable-pip-version-check -q --no-deps -w "$work/dist" "$work/src"
wheel="$(echo "$work"/dist/ev_srm_env-*.whl)"
"$python" - "$wheel" "$work/src" <<'EOF'
import sys
import zipfile
from pathlib import Path

names = set(zipfile.ZipFile(sys.argv[1]).namelist())
src = Path(sys.argv[2])
patterns = ("ev_srm_env/py.typed", "agents/py.typed", "ev_srm_env/data/*.npz",
            "ev_srm_env/data/cycles/*.csv", "agents/trained/*/*", "agents/hyperparams/*.yml",
            "ev_srm_env/data/*.json")
missing = []
for pattern in patterns:
    found = [p.relative_to(src).as_posix() for p in src.glob(pattern) if p.is_file()]
    if not found:
        sys.exit(f"the source tree has no {pattern}")
    missing += sorted(set(found) - names)
if missing:
    sys.exit(f"the wheel lacks package data {missing}: see [tool.setuptools.package-data]")
print(f"{Path(sys.argv[1]).name}: {len(names)} files, the package data included")
EOF

say "2. the wheel alone in a clean venv"
"$python" -m venv "$work/venv"
venv_python="$work/venv/bin/python"
"$venv_python" -m pip install --disable-pip-version-check -q "$wheel"
for module in matplotlib torch stable_baselines3; do
  if "$venv_python" -c "import importlib.util, sys; sys.exit(not importlib.util.find_spec('$module'))"
  then
    echo "check_packaging: a core install pulled in $module" >&2
    exit 1
  fi
done
check() {  # run scripts/check_core_install.py from the empty folder, on the installed package
  (cd "$work/empty" && "$venv_python" - "$@" < "$root/scripts/check_core_install.py") \
    | tee "$work/check.out"
  grep -q "$work/venv/" "$work/check.out" \
    || { echo "check_packaging: the package was not imported from the venv" >&2; exit 1; }
}
check

say "3. with the plot extra: render modes, then the main job from an empty folder"
"$venv_python" -m pip install --disable-pip-version-check -q "${wheel}[plot]"
check --render
[ -x "$work/venv/bin/ev-srm-reproduce" ] \
  || { echo "check_packaging: the wheel installs no ev-srm-reproduce ([project.scripts])" >&2
       exit 1; }
(cd "$work/job" && "$work/venv/bin/ev-srm-reproduce" --out .)
for out in paper_claims.md paper_metrics.md paper_cycle.png paper_braking.png; do
  [ -s "$work/job/$out" ] || { echo "check_packaging: the main job wrote no $out" >&2; exit 1; }
done
say "passed"
