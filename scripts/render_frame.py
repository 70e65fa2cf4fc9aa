"""Save one dashboard frame of ``EVSRM-v0`` (``results/dashboard.png``) for the README.

The vehicle follows ``paper_cycle`` for 8 s under a plain proportional speed rule at a fixed
−5° turn-on: i_ref = 40 A/(m/s) × (v_ref − v), clipped to the 6 A limit. This is an illustration,
not one of the paper's controllers (they come with the baselines).
Usage: ``python scripts/render_frame.py [--seconds 8] [--out results/dashboard.png]``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
import numpy as np

import ev_srm_env  # noqa: F401  (registers EVSRM-v0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=8.0, help="simulated time (s)")
    ap.add_argument("--out", type=Path, default=Path("results/dashboard.png"))
    args = ap.parse_args()
    env = gym.make("EVSRM-v0", scenario="paper_cycle", render_mode="rgb_array")
    _, info = env.reset(seed=0)
    unwrapped = env.unwrapped
    for _ in range(int(args.seconds / unwrapped.control_dt)):
        i_ref = float(np.clip(40.0 * (info["v_ref"] - info["v"]), 0.0, 6.0))
        _, _, terminated, truncated, info = env.step(unwrapped.physical_to_action(-5.0, i_ref))
        if terminated or truncated:
            break
    frame = env.render()
    env.close()
    import matplotlib.pyplot as plt

    args.out.parent.mkdir(parents=True, exist_ok=True)
    plt.imsave(args.out, frame)
    print(f"wrote {args.out} ({frame.shape[1]}×{frame.shape[0]}) at t = {info['time']:.2f} s, "
          f"v = {info['v']:.3f} m/s")


if __name__ == "__main__":
    main()
