"""Save one dashboard frame of ``EVSRM-v1`` (``results/dashboard.png``) for the README.

The vehicle follows ``paper_cycle`` for 8 s under a plain proportional speed rule at a fixed
−5° turn-on: i_ref = 40 A/(m/s) × (v_ref − v), clipped to the 6 A limit. This is an illustration,
not one of the paper's controllers (they come with the baselines).
Usage: ``python scripts/render_frame.py [--seconds 8] [--out results/dashboard.png]
[--fps-frames N]``.

``--fps-frames N`` then drives on for N more control steps (resetting at the episode's end),
rendering an ``rgb_array`` frame after each, and prints the frame rate of ``render()`` alone by
wall-clock and by CPU time (``time.thread_time``), and that of a dashboard rebuilt every frame
(figure, axes, legends, layout and a full draw: what ``render()`` did before it kept its
figure) over at most 20 frames, and the ratio.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import cast

import gymnasium as gym
import numpy as np

import ev_srm_env  # noqa: F401  (registers EVSRM-v1)
from ev_srm_env.dashboard import Dashboard
from ev_srm_env.env import HISTORY_FIELDS, EVSRMEnv


def p_rule(env: gym.Env, info: dict) -> np.ndarray:
    """The illustration's action: θ_on = −5°, i_ref = 40 A/(m/s) × (v_ref − v) in [0, 6] A."""
    i_ref = float(np.clip(40.0 * (info["v_ref"] - info["v"]), 0.0, 6.0))
    return cast(EVSRMEnv, env.unwrapped).physical_to_action(-5.0, i_ref)


def time_frames(env: gym.Env, info: dict, frames: int) -> None:
    """Print the rates (frames/s) of ``frames`` consecutive ``render()`` calls, each after a
    step, by wall-clock and CPU time, and of a dashboard rebuilt every frame."""
    unwrapped = cast(EVSRMEnv, env.unwrapped)
    wall = cpu = 0.0
    for _ in range(frames):
        _, _, terminated, truncated, info = env.step(p_rule(env, info))
        if terminated or truncated:
            _, info = env.reset()
        t0, c0 = time.perf_counter(), time.thread_time()
        env.render()
        wall += time.perf_counter() - t0
        cpu += time.thread_time() - c0
    rebuilt = min(frames, 20)
    t0 = time.perf_counter()
    for _ in range(rebuilt):
        dash = Dashboard(HISTORY_FIELDS, unwrapped.plant.phases, unwrapped.control_dt,
                         unwrapped.scenario.duration, "rgb_array")
        dash.update(unwrapped._history, unwrapped._trace)
        dash.draw()
    old = rebuilt / (time.perf_counter() - t0)
    print(f"render(): {frames} frames, {frames / wall:.1f} frames/s by wall-clock, "
          f"{frames / cpu:.1f} frames/s by CPU time")
    print(f"rebuilt every frame: {old:.1f} frames/s over {rebuilt} frames; "
          f"persistent figure: {frames / wall / old:.0f}× faster")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=8.0, help="simulated time (s)")
    ap.add_argument("--out", type=Path, default=Path("results/dashboard.png"))
    ap.add_argument("--fps-frames", type=int, default=0, metavar="N",
                    help="then time N more rgb_array frames and print frames/s (0: don't)")
    args = ap.parse_args()
    if args.fps_frames < 0:
        ap.error(f"--fps-frames must be ≥ 0, got {args.fps_frames}")
    env = gym.make("EVSRM-v1", scenario="paper_cycle", render_mode="rgb_array")
    _, info = env.reset(seed=0)
    unwrapped = cast(EVSRMEnv, env.unwrapped)
    for _ in range(int(args.seconds / unwrapped.control_dt)):
        _, _, terminated, truncated, info = env.step(p_rule(env, info))
        if terminated or truncated:
            break
    frame = env.render()
    if not isinstance(frame, np.ndarray):  # render_mode="rgb_array" gives one (H, W, 3) image
        raise TypeError(f"render() gave {type(frame).__name__}, not an image")
    import matplotlib.pyplot as plt

    args.out.parent.mkdir(parents=True, exist_ok=True)
    plt.imsave(args.out, frame)
    print(f"wrote {args.out} ({frame.shape[1]}×{frame.shape[0]}) at t = {info['time']:.2f} s, "
          f"v = {info['v']:.3f} m/s")
    if args.fps_frames:
        time_frames(env, info, args.fps_frames)
    env.close()


if __name__ == "__main__":
    main()
