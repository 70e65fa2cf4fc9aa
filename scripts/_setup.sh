# Sourced by demo.sh and test.sh: create or reuse .venv and install the project into it.
# torch goes in first as the CPU build, so that no later requirement ever pulls a CUDA build
# (on this project's machines `pip install torch==2.13.0` is the local CPU wheel; elsewhere set
# EV_SRM_TORCH to the CPU requirement of your platform).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
if [ ! -x .venv/bin/python ]; then
  "${PYTHON:-python3}" -m venv .venv
fi
# shellcheck disable=SC1091
source .venv/bin/activate
torch_spec="${EV_SRM_TORCH:-torch==2.13.0}"
stamp=".venv/.ev_srm_env-installed"
want="$(cat pyproject.toml scripts/_setup.sh | sha256sum | cut -d' ' -f1) $torch_spec"
if [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
  python -m pip install --disable-pip-version-check -q "$torch_spec"
  python -m pip install --disable-pip-version-check -q -e ".[train,plot,video,dev,docs,ray]"
  echo "$want" > "$stamp"
fi
export OMP_NUM_THREADS="${OMP_NUM_THREADS:-1}"
