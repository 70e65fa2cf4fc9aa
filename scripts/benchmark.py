"""The project's benchmark. Not a test: prints figures and ratios measured in this one run.

* ns per sub-step (4 phases + mechanics) at three operating points, speed held at 0.3 m/s so the
  work per sub-step is steady: no excitation, the paper's fixed angles 1°/16° and an advanced
  −5°/25° window (more phases conduct at once), both at the 6 A limit;
* simulated seconds per wall second at the default dt, and the 12 s paper cycle's time;
* compiled against the slow reference plant of ``tests/reference_plant.py``, same case, same run;
* cold against warm start: a fresh process importing, building the tables and making the first
  call, with an empty numba cache and then with the cache it left;
* ``EVSRM-v0`` steps per second at the default 5 ms control period, and the env's overhead: its
  Python alone (the compiled control step stubbed out) against the control step alone;
* a look-up-table sweep: 12 speeds (50–900 rpm) × 26 θ_on (−15…10°) × 12 i_ref (0.5–6 A) at
  θ_off = 25° in one compiled batch;
* the batched env (one compiled call for N vehicles, :class:`agents.vec_env.EVSRMVecEnv`)
  against N single envs in SB3's ``DummyVecEnv``, N = 1, 8, 64, 256 (serial, and with
  ``parallel=True`` over numba's threads);
* the share of SB3 PPO's and SAC's wall time spent in the env (time inside ``step`` and
  ``reset`` of the VecEnv over a short training run, one torch thread), with DummyVecEnv and
  with the batched env.

Each timing is the best of ``--repeats`` runs (this machine is shared and noisy). Writes
``results/benchmark.md``. Usage: ``python scripts/benchmark.py [--repeats 5] [--quick]``.
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from ev_srm_env.kernels.plant import step_plant  # noqa: E402
from ev_srm_env.plant import Plant  # noqa: E402

DEG = math.pi / 180
CASES = {
    "no excitation": (1.0, 16.0, 0.0),
    "fixed 1°/16°, 6 A": (1.0, 16.0, 6.0),
    "advanced −5°/25°, 6 A": (-5.0, 25.0, 6.0),
}
COLD = ("import time; t = time.perf_counter(); from ev_srm_env.plant import Plant; "
        "p = Plant(); p.step(0.0175, 0.28, 6.0, 10); print(time.perf_counter() - t)")


def kernel_ns(plant: Plant, on: float, off: float, i_ref: float, n: int, repeats: int) -> float:
    best = math.inf
    for _ in range(repeats):
        plant.reset(v=0.3)
        plant.step(on * DEG, off * DEG, i_ref, 5000, hold_speed=True)  # settle
        t0 = time.perf_counter()
        step_plant(plant.state, plant.cmd, plant.p, plant.tables.current, plant.tables.torque,
                   plant.grid, n, plant.dt, plant.out, plant._no_trace, 1)
        best = min(best, (time.perf_counter() - t0) / n * 1e9)
    return best


def reference_ns(plant: Plant, on: float, off: float, i_ref: float, n: int) -> float:
    from reference_plant import ReferencePlant

    ref = ReferencePlant(plant.params, v=0.3, omega_m=plant.params.drivetrain.gear_ratio * 3.0)
    t0 = time.perf_counter()
    ref.run(on * DEG, off * DEG, i_ref, n)
    return (time.perf_counter() - t0) / n * 1e9


def env_rate(repeats: int, steps: int = 400) -> tuple[float, float, float]:
    """Best times per step (s): the env step; its compiled control step alone (plant,
    observation, reward) over the same trajectory; and the env's Python alone (the control
    step replaced by a stub), which is the overhead."""
    import numpy as np

    import ev_srm_env.env as env_module
    from ev_srm_env.env import EVSRMEnv
    from ev_srm_env.kernels.control import control_step

    env = EVSRMEnv()
    action = env.physical_to_action(-5.0, 4.0)
    a = np.asarray(action, dtype=float)
    pl = env.plant
    best = [math.inf] * 3
    for _ in range(repeats):
        env.reset(seed=0)
        t0 = time.perf_counter()
        for _ in range(steps):
            env.step(action)
        best[0] = min(best[0], (time.perf_counter() - t0) / steps)
        env.reset(seed=0)
        t0 = time.perf_counter()
        for _ in range(steps):
            control_step(pl.state, pl.cmd, pl.p, pl.tables.current, pl.tables.torque, pl.grid,
                         pl.dt, env.n_sub, env._y, pl._no_trace, 1, env._schedule, env._ep,
                         env._prev, env._k, a, env._phys, env._obs)
        best[1] = min(best[1], (time.perf_counter() - t0) / steps)
        env.reset(seed=0)
        env_module.control_step = lambda *args: (0.0, 0, 0, True)
        try:
            t0 = time.perf_counter()
            for _ in range(steps):
                env.step(action)
            best[2] = min(best[2], (time.perf_counter() - t0) / steps)
        finally:
            env_module.control_step = control_step
    return best[0], best[1], best[2]


def sweep_time(plant: Plant) -> tuple[int, float]:
    """Points and wall time (s) of the look-up-table sweep."""
    import numpy as np

    from ev_srm_env.steady_state import sweep

    sweep(plant, [300.0], [1.0], [3.0], 25.0)  # compile or load from the cache
    t0 = time.perf_counter()
    res = sweep(plant, np.linspace(50, 900, 12), np.linspace(-15, 10, 26),
                np.linspace(0.5, 6, 12), 25.0)
    return res.torque.size, time.perf_counter() - t0


def vec_rates(n: int, steps: int, repeats: int) -> dict[str, float]:
    """Env steps per second of N vehicles: DummyVecEnv of single envs, the batched env (serial
    and parallel); all on the random scenario from the same seed, coasting actions."""
    import gymnasium as gym
    import numpy as np
    from stable_baselines3.common.vec_env import DummyVecEnv

    from agents.vec_env import EVSRMVecEnv

    first = EVSRMVecEnv(1)
    tables = first.batch.first.plant.tables
    envs = {"dummy": DummyVecEnv([lambda: gym.make("EVSRM-v0", tables=tables)] * n),
            "batched": EVSRMVecEnv(n, tables=tables),
            "batched, parallel": EVSRMVecEnv(n, parallel=True, tables=tables)}
    action = np.tile(np.array([[0.2, 0.0]], dtype=np.float32), (n, 1))  # −2.5°, 3 A
    rates = {}
    for name, venv in envs.items():
        best = math.inf
        for _ in range(repeats):
            venv.seed(0)
            venv.reset()
            venv.step(action)
            t0 = time.perf_counter()
            for _ in range(steps):
                venv.step(action)
            best = min(best, time.perf_counter() - t0)
        rates[name] = steps * n / best
        venv.close()
    return rates


def env_share(algo: str, batched: bool, timesteps: int) -> tuple[float, float]:
    """Wall time (s) of a short SB3 training on 8 envs and the share of it inside the env."""
    import gymnasium as gym
    import torch
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.vec_env import DummyVecEnv, VecEnvWrapper

    from agents.vec_env import EVSRMVecEnv

    class Timed(VecEnvWrapper):
        spent = 0.0

        def reset(self):
            t0 = time.perf_counter()
            obs = self.venv.reset()
            self.spent += time.perf_counter() - t0
            return obs

        def step_wait(self):
            t0 = time.perf_counter()
            out = self.venv.step_wait()
            self.spent += time.perf_counter() - t0
            return out

    torch.set_num_threads(1)
    n = 8 if algo == "ppo" else 1
    base = (EVSRMVecEnv(n) if batched
            else DummyVecEnv([lambda: gym.make("EVSRM-v0")] * n))
    venv = Timed(base)
    model = (PPO("MlpPolicy", venv, n_steps=256, batch_size=256, seed=0, device="cpu")
             if algo == "ppo" else
             SAC("MlpPolicy", venv, learning_starts=200, seed=0, device="cpu"))
    t0 = time.perf_counter()
    model.learn(total_timesteps=timesteps)
    wall = time.perf_counter() - t0
    return wall, venv.spent / wall


def start_time(cache: str) -> float:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache)
    out = subprocess.run([sys.executable, "-c", COLD], env=env, capture_output=True, text=True,
                         check=True, cwd=ROOT)
    return float(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=5, help="timing repeats (best is kept)")
    ap.add_argument("--substeps", type=int, default=250_000, help="sub-steps per timing")
    ap.add_argument("--quick", action="store_true", help="shorter runs (a smoke check)")
    args = ap.parse_args()
    if args.repeats < 1 or args.substeps < 1000:
        ap.error("--repeats must be ≥ 1 and --substeps ≥ 1000")

    plant = Plant()
    plant.step(1 * DEG, 16 * DEG, 6.0, 10)  # compile or load from the cache
    dt = plant.dt
    lines = ["| case | ns per sub-step | simulated s per wall s | 12 s cycle (s) "
             "| reference ns per sub-step | compiled speed-up |", "|" + "---|" * 6]
    for name, (on, off, i_ref) in CASES.items():
        ns = kernel_ns(plant, on, off, i_ref, args.substeps, args.repeats)
        ref = reference_ns(plant, on, off, i_ref, 2000)
        lines.append(f"| {name} | {ns:.1f} | {dt / (ns * 1e-9):.1f} | {12.0 / dt * ns * 1e-9:.3f} "
                     f"| {ref:.0f} | {ref / ns:.0f}× |")
    with tempfile.TemporaryDirectory() as cache:
        cold = start_time(cache)
        warm = min(start_time(cache) for _ in range(3))
    lines += ["", f"Start in a fresh process (import, tables, first call): cold cache {cold:.2f} s,"
              f" warm cache {warm:.2f} s (ratio {cold / warm:.1f}×)."]
    t_env, t_kernel, t_python = env_rate(args.repeats)
    lines += ["", f"EVSRM-v0 at the 5 ms control period: {1 / t_env:.0f} steps/s "
              f"({t_env * 1e6:.0f} µs per step; its compiled control step alone "
              f"{t_kernel * 1e6:.0f} µs; the env's Python alone {t_python * 1e6:.1f} µs, an "
              f"overhead of {100 * t_python / t_kernel:.1f} %)."]
    points, t_sweep = sweep_time(plant)
    lines += ["", f"Look-up-table sweep: {points} steady-state points in {t_sweep:.1f} s "
              f"(12 speeds × 26 θ_on × 12 i_ref, one compiled batch)."]
    lines += ["", "Batched env against N single envs in DummyVecEnv (env steps/s, random "
              "scenario, −2.5°/3 A):", "",
              "| N | DummyVecEnv | batched | ratio | batched, parallel | ratio |",
              "|---|---|---|---|---|---|"]
    for n in (1, 8, 64, 256):
        r = vec_rates(n, max(8, 1024 // n if args.quick else 4096 // n), args.repeats)
        lines.append(f"| {n} | {r['dummy']:.0f} | {r['batched']:.0f} | "
                     f"{r['batched'] / r['dummy']:.2f}× | {r['batched, parallel']:.0f} | "
                     f"{r['batched, parallel'] / r['dummy']:.2f}× |")
    lines += ["", "Share of SB3's training wall time spent in the env (one torch thread; PPO on "
              "8 envs, SAC on 1):", "", "| algorithm | env | steps | wall (s) | in the env |",
              "|---|---|---|---|---|"]
    for algo, steps in (("ppo", 4096 if args.quick else 16384),
                        ("sac", 1000 if args.quick else 3000)):
        for batched in (False, True):
            wall, share = env_share(algo, batched, steps)
            lines.append(f"| {algo.upper()} | {'batched' if batched else 'DummyVecEnv'} | "
                         f"{steps} | {wall:.1f} | {100 * share:.0f} % |")
    report = "\n".join([f"Benchmark, dt = {dt * 1e6:g} µs, plant cases with the speed held at "
                        f"0.3 m/s, best of {args.repeats}; `python scripts/benchmark.py"
                        f"{' --quick' if args.quick else ''}`.", ""] + lines)
    print(report)
    out = ROOT / "results" / "benchmark.md"
    out.parent.mkdir(exist_ok=True)
    out.write_text(report + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
