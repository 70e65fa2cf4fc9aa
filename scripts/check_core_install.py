"""Check a core install of ev-srm-env (numpy, numba and gymnasium only): the package imports,
finds its package data, makes and steps ``EVSRM-v2`` and passes Gymnasium's ``check_env`` with
no warning, all without importing matplotlib, torch or stable-baselines3. The checker's render
check needs matplotlib, so it is skipped unless ``--render`` (an install with the ``plot`` extra:
then the render modes are checked too, and matplotlib may be imported).

Run it from outside the source tree so that the installed package is the one imported:
``cd /tmp && python /path/to/scripts/check_core_install.py``. ``scripts/check_packaging.sh``
runs it in a clean venv holding the wheel alone; ``tests/test_packaging.py`` in this one.
Exits non-zero with a one-line reason on the first failure.
"""

from __future__ import annotations

import importlib.resources
import sys
import warnings

HEAVY = ("matplotlib", "torch", "stable_baselines3")
"""Modules that only rendering, plotting or training may import."""


def main() -> None:
    render = sys.argv[1:] == ["--render"]
    if sys.argv[1:] not in ([], ["--render"]):
        sys.exit(f"usage: check_core_install.py [--render], got {sys.argv[1:]}")
    import gymnasium as gym
    from gymnasium.utils.env_checker import check_env

    import agents
    import ev_srm_env
    from ev_srm_env.plant import Plant
    from ev_srm_env.steady_state import load_control_tables

    for package in ("ev_srm_env", "agents"):
        if not (importlib.resources.files(package) / "py.typed").is_file():
            sys.exit(f"{package} has no py.typed")
    model = importlib.resources.files("agents") / "trained" / "EVSRM-v1" / "model.zip"
    if not model.is_file():
        sys.exit(f"the shipped agent {model} is missing")
    for preset in ("paper_8_6_arcs", "paper_1hp_8_6"):  # EVSRM-v2's and v0/v1's plants
        load_control_tables(plant=Plant(ev_srm_env.get_preset(preset)))  # package data
    env = gym.make("EVSRM-v2", scenario="udds")  # a packaged cycle CSV
    env.reset(seed=0)
    for _ in range(3):
        env.step(env.action_space.sample())
    env.close()
    env = gym.make("EVSRM-v2")  # the default: random scenarios
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the checker's advice comes as warnings
        check_env(env.unwrapped, skip_render_check=not render)
    env.close()
    banned = [name for name in HEAVY if not (render and name == "matplotlib")]
    heavy = [name for name in banned if name in sys.modules]
    if heavy:
        sys.exit(f"a core install imported {heavy}")
    print(f"install OK: {ev_srm_env.__file__} and {agents.__file__} with their data; EVSRM-v2 "
          f"steps and passes check_env{' with its render modes' if render else ''}; "
          f"none of {banned} imported")


if __name__ == "__main__":
    main()
