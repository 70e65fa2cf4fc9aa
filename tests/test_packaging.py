"""A core install (numpy, numba, gymnasium) is enough to simulate: matplotlib, torch and
stable-baselines3 stay unimported until rendering or training asks for them. The wheel in a
clean venv is ``scripts/check_packaging.sh``'s job (it needs the package registry)."""

import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import pytest

import ev_srm_env  # noqa: F401  (registers EVSRM-v1)

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_the_core_checks_pass_without_importing_plotting_or_training(tmp_path):
    """``scripts/check_core_install.py`` in a fresh interpreter, outside the tree: the package
    data is found, EVSRM-v1 steps and passes ``check_env``, no heavy module is imported."""
    path = os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))
    env = dict(os.environ, PYTHONPATH=path)
    done = subprocess.run([sys.executable, str(ROOT / "scripts" / "check_core_install.py")],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "none of ['matplotlib', 'torch', 'stable_baselines3'] imported" in done.stdout


def test_rendering_without_matplotlib_names_the_extra(monkeypatch):
    for name in [n for n in sys.modules if n.startswith("matplotlib.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # import matplotlib now fails
    monkeypatch.delitem(sys.modules, "ev_srm_env.dashboard", raising=False)
    env = gym.make("EVSRM-v1", scenario="ece15", render_mode="rgb_array")
    env.reset(seed=0)
    with pytest.raises(gym.error.DependencyNotInstalled, match=r"ev-srm-env\[plot\]"):
        env.render()
    env.close()
