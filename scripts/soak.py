"""Soak test: many random steps of the batched env, extremes included, counting what went wrong.

Each round draws a configuration (action mode, braking, observation version, control period,
randomisation switches, reward weights up to their bound, and a scenario: the random one, a
named cycle or a random user profile with speeds up to 100 m/s) and steps
:class:`ev_srm_env.vector.EVSRMVectorEnv` with random actions: uniform beyond the bounds, ±1,
0, ±1e30, and a NaN row now and then (which must be refused with ``ValueError``). It counts
steps, episodes, faults, non-finite observations or rewards, observations outside the space and
unexpected exceptions, and prints them with the time taken. Not run in CI::

    python scripts/soak.py --steps 1000000
"""

from __future__ import annotations

import argparse
import time
import traceback
from collections import Counter
from typing import cast

import numpy as np
from gymnasium import spaces

import ev_srm_env  # noqa: F401
from ev_srm_env.env import MAX_REWARD_WEIGHT, REWARD_TERMS
from ev_srm_env.reference import RANDOMIZE, SCENARIOS, from_arrays
from ev_srm_env.vector import EVSRMVectorEnv


def draw_config(rng: np.random.Generator) -> dict:
    """Random env arguments within their documented bounds."""
    mode = str(rng.choice(["on_current", "on_off_current", "torque"]))
    kw = dict(action_mode=mode, braking=bool(rng.integers(2)) or mode == "torque",
              obs_version=int(rng.integers(2)), control_dt=float(rng.choice([1e-3, 2e-3, 5e-3])))
    if rng.uniform() < 0.3:
        kw["reward_weights"] = {t: float(rng.choice([0.0, 1.0, MAX_REWARD_WEIGHT]))
                                for t in REWARD_TERMS}
    kind = rng.uniform()
    if kind < 0.5:
        kw["episode_s"] = float(rng.uniform(1.0, 4.0))
        kw["randomize"] = tuple(s for s in RANDOMIZE if rng.uniform() < 0.5)
        kw["random_drive"] = float(rng.choice([0.0, 0.5, 1.0]))
    elif kind < 0.7:
        kw["scenario"] = str(rng.choice(sorted(SCENARIOS)))
    else:  # a user's profile, steps and absurd speeds included
        n = int(rng.integers(2, 8))
        times = np.sort(np.concatenate([[0.0], rng.uniform(0.0, 3.0, n - 1)]))
        times[-1] = max(times[-1], 0.05)
        top = float(rng.choice([0.6, 5.0, 100.0], p=[0.8, 0.15, 0.05]))
        kw["scenario"] = from_arrays(times, rng.uniform(0.0, top, n))
    return kw


def draw_actions(rng: np.random.Generator, shape) -> np.ndarray:
    """Random actions: uniform over ±1.5, or all ±1, 0 or ±1e30 (the env clips)."""
    kind = rng.uniform()
    if kind < 0.6:
        return rng.uniform(-1.5, 1.5, shape)
    if kind < 0.85:
        return rng.choice([-1.0, 1.0], shape)
    if kind < 0.9:
        return np.zeros(shape)
    return rng.choice([-1e30, 1e30], shape)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=1_000_000, help="vehicle-steps in all")
    ap.add_argument("--num-envs", type=int, default=32)
    ap.add_argument("--round-steps", type=int, default=600, help="batch steps per configuration")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    counts: Counter[str] = Counter()
    min_reward = 0.0
    start = time.perf_counter()
    while counts["steps"] < args.steps:
        kw = draw_config(rng)
        try:
            env = EVSRMVectorEnv(args.num_envs, **kw)
            env.reset(seed=int(rng.integers(2**31)))
        except Exception:  # noqa: BLE001 - a soak counts every failure
            counts["exceptions"] += 1
            traceback.print_exc()
            continue
        counts["configurations"] += 1
        space = cast(spaces.Box, env.single_observation_space)
        shape = cast(spaces.Box, env.action_space).shape
        for _ in range(args.round_steps):
            if rng.uniform() < 0.01:  # a NaN action must be refused, not stepped
                bad = draw_actions(rng, shape)
                bad[int(rng.integers(shape[0])), 0] = np.nan
                try:
                    env.step(bad)
                    counts["nan_action_accepted"] += 1
                except ValueError:
                    counts["nan_action_refused"] += 1
            try:
                obs, reward, terminated, truncated, info = env.step(draw_actions(rng, shape))
            except Exception:  # noqa: BLE001
                counts["exceptions"] += 1
                traceback.print_exc()
                break
            counts["steps"] += args.num_envs
            counts["episodes"] += int(np.sum(terminated | truncated))
            for fault in info["fault"][terminated]:
                counts[f"fault_{fault}"] += 1
            counts["faults"] += int(np.sum(terminated))
            finite = np.isfinite(obs).all(axis=1) & np.isfinite(reward)
            counts["non_finite"] += int(np.sum(~finite))
            inside = (obs >= space.low).all(axis=1) & (obs <= space.high).all(axis=1)
            counts["out_of_space"] += int(np.sum(~inside)) + int(obs.dtype != np.float32)
            min_reward = min(min_reward, float(reward.min()))
        env.close()
    seconds = time.perf_counter() - start
    print(f"soak: {counts['steps']} steps ({args.num_envs} vehicles a batch, seed {args.seed}) "
          f"in {seconds:.0f} s ({counts['steps'] / seconds:.0f} steps/s)")
    for key in ("configurations", "episodes", "faults", "non_finite", "out_of_space",
                "exceptions", "nan_action_refused", "nan_action_accepted"):
        print(f"  {key}: {counts.get(key, 0)}")
    print(f"  min_reward: {min_reward}")
    for key in sorted(k for k in counts if k.startswith("fault_")):
        print(f"  {key}: {counts[key]}")
    failures = (counts["non_finite"] + counts["out_of_space"] + counts["exceptions"]
                + counts["nan_action_accepted"])
    return 1 if failures else 0


if __name__ == "__main__":
    raise SystemExit(main())
