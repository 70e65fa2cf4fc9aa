"""The project's benchmark. Not a test: prints figures and ratios measured in this one run.

* ns per sub-step (4 phases + mechanics) at three operating points, speed held at 0.3 m/s so the
  work per sub-step is steady: no excitation, the paper's fixed angles 1°/16° and an advanced
  −5°/25° window (more phases conduct at once), both at the 6 A limit;
* simulated seconds per wall second at the default dt, and the 12 s paper cycle's time;
* with ``--against REV``, the same cases at an earlier git revision, before against after
  (its ``ev_srm_env`` checked out into a temporary folder and timed in a subprocess);
* the paper cycle driven by each baseline through the env: its compiled control steps
  alone and the whole episode;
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
* the event-driven integrator (``SimParams.integrator = 1``) against today's 2 µs fixed step,
  both measured against a 0.5 µs fixed step: the Table-1 (paper) cycle under each of the
  paper's controllers through the env and an open-loop 2 s run from rest at −5°/25°/6 A; the
  largest speed difference (% of 0.6 m/s), the distance's and the DC-link energy's (%), and
  the CPU time of the compiled control steps (the open loop: of the plant kernel's calls, made
  directly), best of ``--repeats``, the two integrators timed in alternating rounds; beside
  it the integration's alone, less the calls' number × the CPU time of a call integrating one
  sub-step (measured for each integrator: dispatch, control law, timer). The integration's
  figure is a difference, so its ratio carries about twice the noise of the other;
* the share of SB3 PPO's and SAC's wall time spent in the env (time inside ``step`` and
  ``reset`` of the VecEnv over a short training run with the hyperparameters of
  ``agents/hyperparams/``, one torch thread), with DummyVecEnv and with the batched env.

Each timing is the best of ``--repeats`` runs (this machine is shared and noisy). The plant
cases and the paper cycle are timed by CPU time (``time.thread_time``: what another process on
the machine does not inflate) beside wall time, and their ratios are of CPU time; the rest by
wall time. ``--only`` runs some of the parts (:data:`PARTS`), ``--write`` writes the report to
``results/speed.md`` (otherwise it is only printed). Usage:
``python scripts/benchmark.py [--only plant cycle …] [--repeats 5] [--quick] [--against REV]
[--write]``.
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
from typing import cast

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from ev_srm_env.kernels import layout as L  # noqa: E402
from ev_srm_env.kernels.plant import step_plant  # noqa: E402
from ev_srm_env.params import paper_1hp_8_6  # noqa: E402
from ev_srm_env.plant import Plant  # noqa: E402

# Every part times EVSRM-v0's plant, paper_1hp_8_6 (the default preset before EVSRM-v2), so that
# --against an older revision and the figures in docs/performance.md time the same machine.
PRESET = "paper_1hp_8_6"

DEG = math.pi / 180
CASES = {
    "no excitation": (1.0, 16.0, 0.0),
    "fixed 1°/16°, 6 A": (1.0, 16.0, 6.0),
    "advanced −5°/25°, 6 A": (-5.0, 25.0, 6.0),
}
COLD = ("import time; t = time.perf_counter(); from ev_srm_env.plant import Plant; "
        "from ev_srm_env.params import paper_1hp_8_6; p = Plant(paper_1hp_8_6()); "
        "p.step(0.0175, 0.28, 6.0, 10); print(time.perf_counter() - t)")


PARTS = {"plant": "ns per sub-step of the plant cases (and --against's)",
         "cycle": "the paper cycle under each baseline",
         "start": "cold and warm start of a fresh process",
         "env": "EVSRM-v0's steps per second and its Python overhead",
         "sweep": "a look-up-table sweep",
         "vec": "the batched env against DummyVecEnv",
         "share": "SB3's training time spent in the env",
         "event": "the event-driven integrator against the 2 µs fixed step: speed, accuracy"}
"""The benchmark's parts, in the report's order (``--only`` names some)."""


def _best(best: tuple[float, float], t_wall: float, t_cpu: float) -> tuple[float, float]:
    return min(best[0], t_wall), min(best[1], t_cpu)


def kernel_ns(plant: Plant, n: int, repeats: int) -> dict[str, tuple[float, float]]:
    """Best (wall, CPU) ns per sub-step of each of CASES; the repeats go round all cases in
    turn, so that a slow spell of this shared machine does not fall on one case's every
    repeat."""
    best = dict.fromkeys(CASES, (math.inf, math.inf))
    for _ in range(repeats):
        for name, (on, off, i_ref) in CASES.items():
            plant.reset(v=0.3)
            plant.step(on * DEG, off * DEG, i_ref, 5000, hold_speed=True)  # settle
            t0, c0 = time.perf_counter(), time.thread_time()
            step_plant(plant.state, plant.cmd, plant.p, plant.tables.current,
                       plant.tables.torque, plant.grid, n, plant.dt, plant.out, plant._no_trace, 1)
            best[name] = _best(best[name], (time.perf_counter() - t0) / n * 1e9,
                               (time.thread_time() - c0) / n * 1e9)
    return best


def reference_ns(plant: Plant, on: float, off: float, i_ref: float, n: int) -> float:
    """CPU ns per sub-step of the slow reference plant."""
    from reference_plant import ReferencePlant

    ref = ReferencePlant(plant.params, v=0.3, omega_m=plant.params.drivetrain.gear_ratio * 3.0)
    c0 = time.thread_time()
    ref.run(on * DEG, off * DEG, i_ref, n)
    return (time.thread_time() - c0) / n * 1e9


def env_rate(repeats: int, steps: int = 400) -> tuple[float, float, float]:
    """Best times per step (s): the env step; its compiled control step alone (plant,
    observation, reward) over the same trajectory; and the env's Python alone (the control
    step replaced by a stub), which is the overhead."""
    import numpy as np

    import ev_srm_env.env as env_module
    from ev_srm_env.env import EVSRMEnv
    from ev_srm_env.kernels.control import control_step

    env = EVSRMEnv(preset=PRESET)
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
                         env._prev, env._k, env._servo, env._axes, a, env._phys, env._obs)
        best[1] = min(best[1], (time.perf_counter() - t0) / steps)
        env.reset(seed=0)
        # a stub in place of the compiled kernel (a numba Dispatcher to mypy)
        env_module.control_step = lambda *args: (0.0, 0, 0, True)  # type: ignore[assignment]
        try:
            t0 = time.perf_counter()
            for _ in range(steps):
                env.step(action)
            best[2] = min(best[2], (time.perf_counter() - t0) / steps)
        finally:
            env_module.control_step = control_step
    return best[0], best[1], best[2]


def paper_cycle_time(policy: str, repeats: int) -> tuple[float, float, float, float, float]:
    """The paper cycle driven by a baseline through EVSRM-v0: simulated seconds, and the best
    wall and CPU times (s) of its compiled control steps alone (plant, observation, reward) and
    of the episode."""
    import ev_srm_env.env as env_module
    from agents.evaluate import make_env, make_policy, run_episode
    from ev_srm_env.kernels.control import control_step

    spent = [0.0, 0.0]

    def timed(*args):
        t0, c0 = time.perf_counter(), time.thread_time()
        out = control_step(*args)
        spent[0] += time.perf_counter() - t0
        spent[1] += time.thread_time() - c0
        return out

    env = make_env(policy, "paper_cycle")
    pol = make_policy(policy, env)
    kernel = episode = (math.inf, math.inf)
    env_module.control_step = timed  # type: ignore[assignment]  # the kernel, timed
    try:
        for _ in range(repeats):
            spent[:] = [0.0, 0.0]
            t0, c0 = time.perf_counter(), time.thread_time()
            record = run_episode(env, pol, seed=0)
            episode = _best(episode, time.perf_counter() - t0, time.thread_time() - c0)
            kernel = _best(kernel, spent[0], spent[1])
    finally:
        env_module.control_step = control_step
    return float(record["time"][-1]), kernel[0], kernel[1], episode[0], episode[1]


EVENT_CASES = {"fine": dict(dt=0.5e-6), "fixed": {}, "event": dict(integrator=1.0)}
"""The integrators the event part compares: the 0.5 µs fixed-step reference, the 2 µs fixed
step (the default) and the event-driven integrator at its default longest step."""


def _sim(**fields):
    from ev_srm_env.params import paper_1hp_8_6

    params = paper_1hp_8_6()
    return params._replace(sim=params.sim._replace(**fields))


class _Enough(Exception):
    """Ends a run of :func:`_cycle_run` after its ``steps``."""


def _cycle_run(policy: str, params, control_dt: float = 5e-3,
               steps: int | None = None) -> tuple[dict, float, int]:
    """The paper cycle under ``policy`` (built on the default env, so that every integrator
    sees the same controller and tables) on a plant of ``params``: the record, the CPU time of
    its compiled control steps (s) and their number. ``control_dt`` and ``steps`` (default:
    the whole cycle) shorten the calls and the run, for :func:`_call_cost`."""
    import ev_srm_env.env as env_module
    from agents.evaluate import make_env, make_policy, run_episode
    from ev_srm_env.kernels.control import control_step

    spent, calls = [0.0], [0]

    def timed(*args):
        if steps is not None and calls[0] >= steps:
            raise _Enough
        c0 = time.thread_time()
        out = control_step(*args)
        spent[0] += time.thread_time() - c0
        calls[0] += 1
        return out

    pol = make_policy(policy, make_env(policy, "paper_cycle"))
    env = make_env(policy, "paper_cycle", params=params, control_dt=control_dt)
    env_module.control_step = timed  # type: ignore[assignment]  # the kernel, timed
    record: dict = {}
    try:
        record = run_episode(env, pol, seed=0)
    except _Enough:
        pass
    finally:
        env_module.control_step = control_step
    return record, spent[0], calls[0]


def _call_cost(policy: str | None, params, calls: int = 2000) -> float:
    """CPU time (s) of one call that integrates a single sub-step: the control step's cost
    that does not depend on the integrator (numba's dispatch, the control law, observation and
    reward, the timer itself), or for ``policy`` None the plant kernel's (dispatch, timer)."""
    if policy is not None:
        _, cpu, n = _cycle_run(policy, params, control_dt=params.sim.dt, steps=calls)
        return cpu / n
    _, cpu, n = _open_run(params, n_sub=1, calls=calls)
    return cpu / n


def _open_run(params, n_sub: int | None = None, calls: int = 400) -> tuple[dict, float, int]:
    """``calls`` plant calls of 5 ms (or ``n_sub`` sub-steps) from rest at −5°/25°/6 A: the
    speeds, distance and DC-link energy as a record, the CPU time of the compiled plant calls
    (s, called directly: no Python of :meth:`Plant.step`) and their number."""
    import numpy as np

    plant = Plant(params)
    plant.reset()
    n = round(5e-3 / plant.dt) if n_sub is None else n_sub
    plant._set_commands(-5 * DEG, 25 * DEG, 6.0, 0.0, 0.0, 0.0)  # as Plant.step sets them
    args = (plant.state, plant.cmd, plant.p, plant.tables.current, plant.tables.torque,
            plant.grid, n, plant.dt, plant.out, plant._no_trace, 1)
    v, e_dc, spent = [], [], 0.0
    for _ in range(calls):
        c0 = time.thread_time()
        step_plant(*args)
        spent += time.thread_time() - c0
        v.append(plant.state[L.X_V])
        e_dc.append(plant.out[L.Y_E_DC])
    dist = np.full(len(v), plant.state[L.X_DIST])
    return {"v": np.array(v), "e_dc": np.array(e_dc), "distance": dist}, spent, calls


def event_rows(repeats: int) -> list[str]:
    """The event part's table rows: per case, each integrator's errors against the 0.5 µs
    reference, the CPU time of the calls and of the integration in them (the calls' cost
    that does not depend on the integrator, :func:`_call_cost`, taken off), and the
    event-driven integrator's speed-up over the 2 µs fixed step by each."""
    import numpy as np

    rows = []
    cases = {"paper cycle, fixed-angle": "fixed", "paper cycle, look-up table": "lut",
             "open loop −5°/25°/6 A, 2 s": None}
    for name, policy in cases.items():
        def run(params, policy=policy):
            return _cycle_run(policy, params) if policy else _open_run(params)

        ref, _, _ = run(_sim(**EVENT_CASES["fine"]))
        best = {"fixed": math.inf, "event": math.inf}
        cost = {"fixed": math.inf, "event": math.inf}
        recs, calls = {}, 0
        for _ in range(repeats):  # the two in alternating rounds
            for kind in best:
                recs[kind], cpu, calls = run(_sim(**EVENT_CASES[kind]))
                best[kind] = min(best[kind], cpu)
                cost[kind] = min(cost[kind], _call_cost(policy, _sim(**EVENT_CASES[kind])))
        errs = {}
        for kind, rec in recs.items():
            errs[kind] = (100 * np.max(np.abs(rec["v"] - ref["v"])) / 0.6,
                          100 * (rec["distance"][-1] / ref["distance"][-1] - 1),
                          100 * (rec["e_dc"].sum() / ref["e_dc"].sum() - 1))
        work = {k: best[k] - calls * cost[k] for k in best}
        cells = " | ".join(f"{errs[k][0]:.3f} / {errs[k][1]:+.4f} / {errs[k][2]:+.4f}"
                           for k in ("fixed", "event"))
        rows.append(f"| {name} | {cells} | {best['fixed']:.4f} ({work['fixed']:.4f}) | "
                    f"{best['event']:.4f} ({work['event']:.4f}) | "
                    f"{best['fixed'] / best['event']:.2f}× ({work['fixed'] / work['event']:.2f}×) "
                    f"| {1e6 * cost['fixed']:.1f} / {1e6 * cost['event']:.1f} |")
    return rows


def against(rev: str, n: int, repeats: int) -> dict[str, tuple[float, float]]:
    """:func:`kernel_ns` at git revision ``rev``: its ``ev_srm_env`` checked out into a temporary
    folder and timed in a subprocess by this script's :func:`kernel_ns` ((wall, CPU) ns)."""
    import json

    with tempfile.TemporaryDirectory() as tmp:
        archive = subprocess.run(["git", "archive", rev, "ev_srm_env"], cwd=ROOT, check=True,
                                 capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", tmp], input=archive, check=True)
        code = ("import json, sys; sys.path.insert(0, sys.argv[1]); import benchmark as b; "
                "from ev_srm_env.plant import Plant; from ev_srm_env.params import paper_1hp_8_6; "
                "p = Plant(paper_1hp_8_6()); p.step(0.0175, 0.28, 6.0, 10); "
                f"print(json.dumps(b.kernel_ns(p, {n}, {repeats})))")
        env = dict(os.environ, PYTHONPATH=tmp, NUMBA_CACHE_DIR=os.path.join(tmp, "cache"))
        out = subprocess.run([sys.executable, "-c", code, str(ROOT / "scripts")], env=env,
                             capture_output=True, text=True, check=True, cwd=tmp)
    return json.loads(out.stdout.strip().splitlines()[-1])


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

    first = EVSRMVecEnv(1, preset=PRESET)
    tables = first.batch.first.plant.tables
    envs = {"dummy": DummyVecEnv([lambda: gym.make("EVSRM-v0", tables=tables)] * n),
            "batched": EVSRMVecEnv(n, tables=tables, preset=PRESET),
            "batched, parallel": EVSRMVecEnv(n, parallel=True, tables=tables, preset=PRESET)}
    action = np.tile(np.array([[0.2, 0.0]], dtype=np.float32), (n, 1))  # −2.5°, 3 A
    best = dict.fromkeys(envs, math.inf)
    for _ in range(repeats):  # round the env kinds in turn, as kernel_ns does
        for name, venv in envs.items():
            venv.seed(0)
            venv.reset()
            venv.step(action)
            t0 = time.perf_counter()
            for _ in range(steps):
                venv.step(action)
            best[name] = min(best[name], time.perf_counter() - t0)
    for venv in envs.values():
        venv.close()
    return {name: steps * n / t for name, t in best.items()}


def env_share(algo: str, batched: bool, timesteps: int, parallel: bool = False
              ) -> tuple[float, float]:
    """Wall time (s) of a short SB3 training with the project's hyperparameters
    (``agents/hyperparams/<algo>.yml``: PPO on 8 envs, SAC on 1; SAC's learning starts after
    200 steps instead of 5,000 so that the short run trains) and the share of it spent inside
    the env (``step`` and ``reset`` of the VecEnv under ``VecNormalize``)."""
    import gymnasium as gym
    import stable_baselines3 as sb3
    import torch
    from stable_baselines3.common.vec_env import DummyVecEnv, VecEnvWrapper, VecNormalize

    from agents.train import HYPERPARAMS, algo_kwargs, load_hyperparams, normalize_kwargs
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
    hp = load_hyperparams(HYPERPARAMS / f"{algo}.yml")
    n = int(hp.get("n_envs", 1))
    base = (EVSRMVecEnv(n, parallel=parallel, preset=PRESET) if batched
            else DummyVecEnv([lambda: gym.make("EVSRM-v0")] * n))
    timed = Timed(base)
    norm = normalize_kwargs(hp)
    venv = (timed if norm is None
            else VecNormalize(timed, gamma=float(hp.get("gamma", 0.99)), **norm))
    kwargs = algo_kwargs(hp, cast(gym.spaces.Box, venv.action_space).shape[0])
    if "learning_starts" in kwargs:
        kwargs["learning_starts"] = 200
    model = getattr(sb3, algo.upper())(hp.get("policy", "MlpPolicy"), venv, seed=0,
                                       device="cpu", **kwargs)
    t0 = time.perf_counter()
    model.learn(total_timesteps=timesteps)
    wall = time.perf_counter() - t0
    return wall, timed.spent / wall


def start_time(cache: str) -> float:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache)
    out = subprocess.run([sys.executable, "-c", COLD], env=env, capture_output=True, text=True,
                         check=True, cwd=ROOT)
    return float(out.stdout.strip().splitlines()[-1])


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", nargs="+", choices=list(PARTS), metavar="PART",
                    help="run only these parts: " + "; ".join(f"{k}: {v}"
                                                              for k, v in PARTS.items()))
    ap.add_argument("--repeats", type=int, default=5, help="timing repeats (best is kept)")
    ap.add_argument("--substeps", type=int, default=250_000, help="sub-steps per timing")
    ap.add_argument("--quick", action="store_true", help="shorter runs (a smoke check)")
    ap.add_argument("--against", metavar="REV", help="also time the plant of this git revision "
                    "(e.g. HEAD~1) in the same run: before against after")
    ap.add_argument("--write", action="store_true",
                    help="write the report to results/speed.md (otherwise only print it)")
    args = ap.parse_args(argv)
    if args.repeats < 1 or args.substeps < 1000:
        ap.error("--repeats must be ≥ 1 and --substeps ≥ 1000")
    parts = [p for p in PARTS if args.only is None or p in args.only]
    if args.against and "plant" not in parts:
        ap.error("--against times the plant cases: include the part 'plant'")

    plant = Plant(paper_1hp_8_6())
    plant.step(1 * DEG, 16 * DEG, 6.0, 10)  # compile or load from the cache
    dt = plant.dt
    lines: list[str] = []
    if "plant" in parts:
        lines += plant_part(plant, args)
    if "cycle" in parts:
        lines += ["", "The paper cycle driven by each baseline (its compiled control steps "
                  "alone, and the whole episode with the env's and the policy's Python; CPU "
                  "time, wall time in brackets):", "",
                  "| policy | simulated (s) | control steps (s) | episode (s) |",
                  "|---|---|---|---|"]
        for policy in ("fixed", "lut"):
            sim, k_wall, k_cpu, e_wall, e_cpu = paper_cycle_time(policy, args.repeats)
            lines.append(f"| {policy} | {sim:.2f} | {k_cpu:.3f} ({k_wall:.3f}) | "
                         f"{e_cpu:.3f} ({e_wall:.3f}) |")
    if "start" in parts:
        with tempfile.TemporaryDirectory() as cache:
            cold = start_time(cache)
            warm = min(start_time(cache) for _ in range(3))
        lines += ["", f"Start in a fresh process (import, tables, first call): cold cache "
                  f"{cold:.2f} s, warm cache {warm:.2f} s (ratio {cold / warm:.1f}×)."]
    if "env" in parts:
        t_env, t_kernel, t_python = env_rate(args.repeats)
        lines += ["", f"EVSRM-v0 at the 5 ms control period: {1 / t_env:.0f} steps/s "
                  f"({t_env * 1e6:.0f} µs per step; its compiled control step alone "
                  f"{t_kernel * 1e6:.0f} µs; the env's Python alone {t_python * 1e6:.1f} µs, an "
                  f"overhead of {100 * t_python / t_kernel:.1f} %)."]
    if "sweep" in parts:
        points, t_sweep = sweep_time(plant)
        lines += ["", f"Look-up-table sweep: {points} steady-state points in {t_sweep:.1f} s "
                  f"(12 speeds × 26 θ_on × 12 i_ref, one compiled batch)."]
    if "vec" in parts:
        lines += ["", "Batched env against N single envs in DummyVecEnv (env steps/s, random "
                  "scenario, −2.5°/3 A):", "",
                  "| N | DummyVecEnv | batched | ratio | batched, parallel | ratio |",
                  "|---|---|---|---|---|---|"]
        for n in (1, 8, 64, 256):
            r = vec_rates(n, max(8, 1024 // n if args.quick else 4096 // n), args.repeats)
            lines.append(f"| {n} | {r['dummy']:.0f} | {r['batched']:.0f} | "
                         f"{r['batched'] / r['dummy']:.2f}× | {r['batched, parallel']:.0f} | "
                         f"{r['batched, parallel'] / r['dummy']:.2f}× |")
    if "share" in parts:
        lines += ["", "Share of SB3's training wall time spent in the env (one torch thread, the "
                  "hyperparameters of `agents/hyperparams/`: PPO on 8 envs, SAC on 1):", "",
                  "| algorithm | env | steps | wall (s) | in the env |",
                  "|---|---|---|---|---|"]
        for algo, steps in (("ppo", 4096 if args.quick else 16384),
                            ("sac", 1000 if args.quick else 3000)):
            for kind in ("DummyVecEnv", "batched", "batched, parallel"):
                wall, share = env_share(algo, kind != "DummyVecEnv", steps,
                                        kind.endswith("parallel"))
                lines.append(f"| {algo.upper()} | {kind} | {steps} | {wall:.1f} | "
                             f"{100 * share:.0f} % |")
    if "event" in parts:
        from ev_srm_env.params import SimParams

        lines += ["", f"The event-driven integrator (`SimParams(integrator=1)`, longest step "
                  f"{SimParams().dt_max * 1e6:g} µs) against the 2 µs fixed step, both against "
                  f"a 0.5 µs fixed step: the largest speed difference (% of 0.6 m/s) / the "
                  f"distance's / the DC-link energy's (%), and the CPU time of the compiled "
                  f"calls, the env's control steps (the open loop: the plant calls), with the "
                  f"integration in them in brackets: the calls' time less their number × the "
                  f"cost of a call that integrates one sub-step (numba's dispatch, the control "
                  f"law, observation and reward, the timer; last column, fixed / event-driven). "
                  f"Goal: ≤ 0.1 / 0.05 / 0.05 and ≥ 5× on the paper cycle.", "",
                  "| case | 2 µs fixed step: errors | event-driven: errors | 2 µs fixed: CPU s "
                  "(integration) | event-driven: CPU s (integration) | speed-up (integration) "
                  "| cost of a call (µs) |", "|---|---|---|---|---|---|---|"]
        lines += event_rows(args.repeats)
    flags = "".join(f" {f}" for f in (["--quick"] if args.quick else [])
                    + ([f"--only {' '.join(args.only)}"] if args.only else [])
                    + ([f"--against {args.against}"] if args.against else []))
    body = lines[1:] if lines and lines[0] == "" else lines
    report = "\n".join([f"Benchmark, dt = {dt * 1e6:g} µs, best of {args.repeats}; "
                        f"`python scripts/benchmark.py{flags}`.", ""] + body)
    print(report)
    if args.write:
        out = ROOT / "results" / "speed.md"
        out.parent.mkdir(exist_ok=True)
        out.write_text(report + "\n", encoding="utf-8")
        print(f"wrote {out}")


def plant_part(plant: Plant, args) -> list[str]:
    """The plant cases' table: CPU ns per sub-step (wall in brackets), this tree and the
    revision ``--against`` in alternating rounds, the best of all rounds; ratios of CPU time."""
    dt = plant.dt
    lines = ["Plant cases with the speed held at 0.3 m/s, CPU time (wall time in brackets):", "",
             "| case | ns per sub-step | simulated s per CPU s | 12 s cycle (CPU s) "
             "| reference ns per sub-step | compiled speed-up |", "|" + "---|" * 6]
    after = dict.fromkeys(CASES, (math.inf, math.inf))
    before = dict.fromkeys(CASES, (math.inf, math.inf)) if args.against else {}
    for _ in range(args.repeats):
        now = kernel_ns(plant, args.substeps, 3)
        after = {k: _best(after[k], *now[k]) for k in CASES}
        if args.against:
            then = against(args.against, args.substeps, 3)
            before = {k: _best(before[k], *then[k]) for k in CASES}
    if before:
        lines[2] += f" {args.against} ns per sub-step | speed-up over {args.against} |"
        lines[3] += "---|---|"
    for name, (on, off, i_ref) in CASES.items():
        wall, cpu = after[name]
        ref = reference_ns(plant, on, off, i_ref, 2000)
        row = (f"| {name} | {cpu:.1f} ({wall:.1f}) | {dt / (cpu * 1e-9):.1f} | "
               f"{12.0 / dt * cpu * 1e-9:.3f} | {ref:.0f} | {ref / cpu:.0f}× |")
        if before:
            b_wall, b_cpu = before[name]
            row += f" {b_cpu:.1f} ({b_wall:.1f}) | {b_cpu / cpu:.2f}× |"
        lines.append(row)
    return lines


if __name__ == "__main__":
    main()
