"""An agent distilled from an iterative-learning oracle (imitation learning).

On the regulation cycles the best classical controller's remaining error is mostly the torque
ripple a 5 ms control period sees at low speed, locked to the rotor angle
(:mod:`agents.headroom`). PPO learns little of it: the per-period correction that removes it is
worth a few tenths of a millimetre per second, far below the noise of its exploration and of
its return estimates. The correction itself can be computed, though, on training profiles:

1. **The oracle** (:func:`oracle_episode`). Iterative learning control (ILC; Arimoto et al.
   1984, Bristow et al. 2006) runs one training episode again and again in the agent's env (the
   torque interface around its base, ``lut_2dof_sa``). The action sequence a[k] (the normalised
   correction, one per control period) is corrected after each run by the speed error e[k] =
   v_ref − v that period k left at its end:

       a[k] ← clip(a[k] + g · J_eq·(GR/r)·e[k] / (T_s · ΔT_max), −1, 1)

   with J_eq the rigid drivetrain's inertia at the motor (kg·m²), GR/r in rad/m, T_s the control
   period (s), ΔT_max the correction's range (``torque_correction``, N·m) and g the learning
   gain (g = 1 would remove the error in one period on the rigid inertia). No Q filter: the
   ripple changes from one period to the next, which a moving average would remove. The run of
   least RMSE is the oracle's. It knows the episode's future, so it is not a causal controller;
   it is a teacher. On ECE-15 (validation, seed 0) it takes the base from 0.304 to 0.125 mm/s
   in 8 runs at g = 0.3.
2. **The student** (:func:`fit_policy`). The policy network of an SB3 PPO model (the shipped
   architecture: an MLP on the VecNormalize-normalised observation, ``obs_version=2`` with the
   rotor angle) is fitted by least squares to the oracle's actions on the observations of the
   oracle's best run, on training seeds only. What it can learn is the part of the oracle's
   correction that the observation predicts: the ripple, a function of the rotor angle, the
   speed and the command.
3. **Aggregation** (DAgger; Ross, Gordon & Bagnell 2011). The student's corrections move the
   states it visits. A second round runs the oracle around the student (a[k] = π(o_k) + d[k],
   d learnt as above) so that the labels are those of the states the student reaches, and fits
   the student again on both rounds' data. On validation it did not help (docs/history.md,
   run 23): the oracle found little left around the student (×0.98 of its RMSE) and the
   refitted student scored worse, so ``scripts/distill.py`` runs one round by default.

The result is an ordinary SB3 model with its ``vecnormalize.pkl`` and ``env_kwargs.json``: the
harness, :class:`~agents.evaluate.SB3Policy`, ``PPO.load`` and ``scripts/ship_agent.py`` take
it as they take a PPO run. ``python scripts/distill.py`` builds one.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from ev_srm_env import _validate as V
from ev_srm_env.splits import TRAIN_SEED_LIMIT

from .baselines import TUNED, ff_preview, ffp_gain, ffpi_gain
from .evaluate import make_benchmark_env
from .headroom import speed_inertia

if TYPE_CHECKING:
    from ev_srm_env.env import EVSRMEnv

ENV_KWARGS = {
    "obs_version": 2, "action_mode": "torque", "braking": True, "torque_feedforward": True,
    "torque_kp": ffp_gain(TUNED["lut_2dof_sa"]["omega_n"], zeta=TUNED["lut_2dof_sa"]["zeta"]),
    "torque_ki": ffpi_gain(TUNED["lut_2dof_sa"]["omega_n"]), "torque_correction": 0.5,
    "preview_s": list(ff_preview(TUNED["lut_2dof"]["horizon"])),
    "torque_shift_adaptive": True, "torque_ripple": True}
"""The distilled agent's env (``EVSRM-v1``'s arguments): the torque interface around
``lut_2dof_sa`` (the feed-forward, its PI at ω_n = 15 rad/s with ζ = 6, the shift adaptation and
the ripple map), a correction of ±0.5 N·m, and the rotor angle observed: the shipped PPO agent's
(run 20, shipped before the distilled agent), less its reward weights, which the distillation
does not use. ``scripts/distill.py`` scores each student both as it is and with no correction
at standstill (``torque_correction_standstill=False``: run 27's network spent 0.4 of its 0.57 J
over ``lut_2dof_sa`` on ECE-15 at rest) and keeps the better."""

TRAINING_PROFILES: dict[str, Any] = {"scenario": "random", "randomize": (), "random_drive": 1.0}
"""The training profiles of the distilled agent: the training split's ``random`` scenario with
every segment a regulation-like drive and no randomisation (run 20's, the PPO agent shipped
before)."""


def oracle_episode(env, seed: int, iterations: int = 8, gain: float = 0.3,
                   student: Callable[[np.ndarray], np.ndarray] | None = None,
                   copper_budget: float | None = None) -> dict[str, Any]:
    """ILC (module docstring) on ``env`` (one env in the torque interface with a base and a
    ``torque_correction``) reset with ``seed``: ``iterations`` runs (the first with d = 0), at
    learning gain ``gain``. With ``student`` (raw observation → normalised action) the action is
    clip(student(o) + d[k]) and d is learnt around it. With ``copper_budget`` (a share of the
    first run's copper loss) the copper loss is a constraint: the best run is the one of least
    RMSE whose copper loss is within the budget. In an env with
    ``torque_correction_standstill=False`` a step at standstill (``env.standstill``) ignores the
    action, so the oracle's correction and label there are 0. (A leaky update,
    d ← (1 − λ)·d + …, with λ a multiplier raised while the copper is over the budget, still
    spent 0.5–0.7 % more copper than the first run on ECE-15 after 8–12 runs: docs/history.md,
    run 24.) Returns ``obs``
    (the best run's observations before each step, float32, (T, n)), ``actions`` (its
    actions, (T, 1)), ``rmse`` (m/s) and ``e_cu`` (J) per run, ``faults`` per run and
    ``best`` (:func:`select_run`'s choice) and ``steps`` (the env steps of all runs)."""
    V.number("iterations", iterations, lo=1, hi=1000, integer=True)
    V.number("gain", gain, lo=1e-6, hi=1.0)
    base = cast("EVSRMEnv", env.unwrapped)
    if base.torque_correction is None or env.action_space.shape != (1,):
        raise ValueError("oracle_episode needs the torque interface with a base and a "
                         "torque_correction (one action: the correction)")
    step_gain = gain * speed_inertia(base) / base.control_dt / base.torque_correction
    if copper_budget is not None:
        V.number("copper_budget", copper_budget, lo=0.5, hi=2.0)
    d = np.zeros(base.max_steps)
    reach = 2.0 if student else 1.0
    gate = not base.torque_correction_standstill
    budget = math.inf
    runs: list[dict[str, Any]] = []
    for _ in range(iterations):
        obs, _ = env.reset(seed=seed)
        rows_o, rows_a, errors, idle = [], [], [], []
        info: dict[str, Any] = {}
        e_cu = 0.0
        done, k = False, 0
        while not done:
            a = d[k] + (_one(student(obs)) if student else 0.0)
            a = min(1.0, max(-1.0, a))
            if gate and base.standstill:  # the env ignores the action: so does the label
                a = 0.0
                idle.append(k)
            rows_o.append(obs)
            rows_a.append(a)
            obs, _, terminated, truncated, info = env.step(np.array([a], dtype=np.float32))
            errors.append(info["v_ref"] - info["v"])
            e_cu += info["e_cu"]
            done, k = terminated or truncated, k + 1
        e = np.asarray(errors)
        runs.append({"obs": np.asarray(rows_o, dtype=np.float32),
                     "actions": np.asarray(rows_a, dtype=np.float32).reshape(-1, 1),
                     "rmse": float(np.sqrt(np.mean(e ** 2))), "e_cu": e_cu,
                     "fault": info.get("fault") or ""})
        if copper_budget is not None:
            budget = copper_budget * runs[0]["e_cu"]
        d = d.copy()  # beyond ±1 (±2 around a student) the clipped action cannot follow it
        d[:e.size] = np.clip(d[:e.size] + step_gain * e, -reach, reach)
        d[idle] = 0.0
    best = select_run(runs, budget)
    return {"obs": runs[best]["obs"], "actions": runs[best]["actions"],
            "rmse": [r["rmse"] for r in runs], "e_cu": [r["e_cu"] for r in runs],
            "faults": [r["fault"] for r in runs], "best": best,
            "steps": sum(r["obs"].shape[0] for r in runs)}


def select_run(runs: list[dict[str, Any]], budget: float = math.inf) -> int:
    """The index of the oracle's run to learn from among ``runs`` (each with ``rmse``, m/s,
    ``e_cu``, J, and ``fault``, ``""`` for none): of the fault-free runs (all runs if every one
    faulted), the one of least RMSE whose copper is within ``budget`` (J); if none is, the one
    of least copper."""
    if not runs:
        raise ValueError("select_run needs at least one run")
    ok = [n for n, r in enumerate(runs) if not r["fault"]] or list(range(len(runs)))
    within = [n for n in ok if runs[n]["e_cu"] <= budget]
    if within:
        return min(within, key=lambda n: runs[n]["rmse"])
    return min(ok, key=lambda n: runs[n]["e_cu"])


def _one(action) -> float:
    """A student's action as one float; refuses any other shape."""
    a = np.asarray(action, dtype=float).reshape(-1)
    if a.size != 1 or not np.isfinite(a[0]):
        raise ValueError(f"a student must give one finite action, got {action!r}")
    return float(a[0])


class _Student:
    """A saved student (model + statistics) as a callable on raw observations, for the
    aggregation rounds in worker processes."""

    def __init__(self, folder: str):
        from .evaluate import SB3Policy

        self.policy = SB3Policy(folder)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return self.policy.predict(obs[None, :], deterministic=True)[0][0]


def _imap(fn: Callable, jobs: list, processes: int) -> Iterator:
    """``fn`` over ``jobs`` in order, on ``processes`` forked worker processes (here if 1); an
    error or Ctrl-C terminates the workers instead of waiting for their other jobs."""
    if processes == 1:
        yield from map(fn, jobs)
        return
    import multiprocessing as mp

    pool = mp.get_context("fork").Pool(processes)
    try:
        yield from pool.imap(fn, jobs)
    except BaseException:
        pool.terminate()
        raise
    finally:
        pool.close()
        pool.join()


def _oracle_job(job: tuple) -> dict[str, Any]:
    env_kwargs, seed, iterations, gain, student, copper_budget = job
    import torch

    torch.set_num_threads(1)
    env = make_benchmark_env(**TRAINING_PROFILES, **env_kwargs)
    try:
        out = oracle_episode(env, seed, iterations, gain,
                             _Student(student) if student else None, copper_budget)
    finally:
        env.close()
    out["seed"] = seed
    return out


def check_env_kwargs(env_kwargs) -> None:
    """Refuses, naming the fault, ``env_kwargs`` that are not the oracle's kind of env: not a
    dict, a training profiles' own argument (:data:`TRAINING_PROFILES`), no
    ``torque_correction``, or arguments the env refuses (built once to check)."""
    if not isinstance(env_kwargs, dict):
        raise ValueError(f"env_kwargs must be a dict of env arguments, got {env_kwargs!r}")
    clash = sorted(set(env_kwargs) & set(TRAINING_PROFILES))
    if clash:
        raise ValueError(f"env_kwargs: {clash} are the training profiles' own "
                         f"({TRAINING_PROFILES})")
    if env_kwargs.get("torque_correction") is None:
        raise ValueError("env_kwargs: the oracle needs the torque interface with a base and a "
                         "torque_correction (e.g. agents.imitation.ENV_KWARGS)")
    make_benchmark_env(**TRAINING_PROFILES, **env_kwargs).close()


def collect(env_kwargs: dict, seeds, iterations: int = 8, gain: float = 0.3,
            student: str | Path | None = None, processes: int = 2,
            copper_budget: float | None = None,
            log: Callable[[str], None] | None = None) -> dict[str, Any]:
    """The oracle (:func:`oracle_episode`) on the training profiles
    (:data:`TRAINING_PROFILES`) of ``seeds`` (each below the training split's limit), in the env
    of ``env_kwargs`` (the agent's), around ``student`` (a saved student's folder) if given,
    within ``copper_budget`` (as :func:`oracle_episode`'s), on ``processes`` worker
    processes. Returns ``obs`` (N, n), ``actions`` (N, 1), ``groups`` (N: each period's
    profile, 0, 1, …), ``episodes`` (per seed: its seed, the RMSE, m/s, and copper, J, of the
    oracle's first run, the base or the student alone, and of its best) and ``env_steps``."""
    V.number("iterations", iterations, lo=1, hi=1000, integer=True)
    V.number("gain", gain, lo=1e-6, hi=1.0)
    if copper_budget is not None:
        V.number("copper_budget", copper_budget, lo=0.5, hi=2.0)
    check_env_kwargs(env_kwargs)
    seeds = [int(s) for s in seeds]
    bad = [s for s in seeds if not 0 <= s < TRAIN_SEED_LIMIT]
    if bad or not seeds:
        raise ValueError(f"seeds must be training seeds in [0, {TRAIN_SEED_LIMIT}), got "
                         f"{bad or 'none'}")
    V.number("processes", processes, lo=1, hi=64, integer=True)
    jobs = [(env_kwargs, s, iterations, gain, str(student) if student else None, copper_budget)
            for s in seeds]
    obs, actions, groups, episodes, steps = [], [], [], [], 0
    for n, out in enumerate(_imap(_oracle_job, jobs, processes)):
        obs.append(out["obs"])
        actions.append(out["actions"])
        groups.append(np.full(out["obs"].shape[0], n))
        steps += out["steps"]
        b = out["best"]
        episodes.append({"seed": out["seed"], "rmse_start": out["rmse"][0],
                         "rmse_oracle": out["rmse"][b], "e_cu_start": out["e_cu"][0],
                         "e_cu_oracle": out["e_cu"][b], "best_run": b,
                         "fault": out["faults"][b]})
        if log:
            e = episodes[-1]
            log(f"seed {e['seed']}: {e['rmse_start'] * 1e3:.3f} -> "
                f"{e['rmse_oracle'] * 1e3:.3f} mm/s (run {b})")
    return {"obs": np.concatenate(obs), "actions": np.concatenate(actions),
            "groups": np.concatenate(groups), "episodes": episodes, "env_steps": steps}


def fit_policy(obs: np.ndarray, actions: np.ndarray, env_kwargs: dict, groups=None,
               net_arch=(128, 128), epochs: int = 30, batch_size: int = 512,
               learning_rate: float = 1e-3, log_std_init: float = -3.5, seed: int = 0,
               log: Callable[[str], None] | None = None):
    """An SB3 PPO model whose policy network (``net_arch``, tanh, SB3's default for PPO) is
    fitted by least squares (Adam, ``epochs`` passes, ``batch_size``, ``learning_rate`` decayed
    linearly to 0) to ``actions`` on ``obs`` normalised as a frozen ``VecNormalize`` with the
    data's mean and variance would (clipped at 10). A field that never varies in ``obs`` (on
    the unrandomised training profiles: the grade and the extra load) carries nothing to learn
    from: it is normalised by mean 0 and variance 1 and its weights into the network are set to
    0, so that the student ignores it rather than answer a value it never saw through its
    initial weights. The held-out tenth that ``report["r2"]`` is computed on is a tenth of the
    ``groups`` (one label per row, e.g. :func:`collect`'s profiles: whole episodes held out),
    or of the rows if None. Returns ``(model, normalizer, report)``; ``report`` also names the
    ``ignored`` fields."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    obs = np.asarray(obs, dtype=np.float32)
    actions = np.asarray(actions, dtype=np.float32).reshape(-1, 1)
    if obs.ndim != 2 or obs.shape[0] != actions.shape[0] or obs.shape[0] < 10:
        raise ValueError(f"obs (N, n) and actions (N, 1) must match with N ≥ 10, got "
                         f"{obs.shape} and {actions.shape}")
    if not (np.all(np.isfinite(obs)) and np.all(np.isfinite(actions))):
        raise ValueError("obs and actions must be finite")
    V.number("epochs", epochs, lo=1, hi=10_000, integer=True)
    V.number("batch_size", batch_size, lo=1, hi=1 << 20, integer=True)
    V.number("learning_rate", learning_rate, lo=1e-8, hi=1.0)
    if groups is not None:
        groups = np.asarray(groups).reshape(-1)
        if groups.shape[0] != obs.shape[0]:
            raise ValueError(f"groups must label each of the {obs.shape[0]} rows, got "
                             f"{groups.shape[0]}")
    torch.manual_seed(seed)
    venv = DummyVecEnv([lambda: make_benchmark_env(**env_kwargs)])
    if venv.observation_space.shape != obs.shape[1:]:
        venv.close()
        raise ValueError(f"obs have {obs.shape[1]} fields, the env of {env_kwargs} "
                         f"{venv.observation_space.shape}")
    normalizer = VecNormalize(venv, norm_obs=True, norm_reward=False, clip_obs=10.0)
    mean, var = obs.mean(axis=0).astype(np.float64), obs.var(axis=0).astype(np.float64)
    constant = np.flatnonzero(var <= 1e-12)
    mean[constant], var[constant] = 0.0, 1.0 - normalizer.epsilon  # the raw value, unscaled
    rms = cast(Any, normalizer.obs_rms)  # one Box observation: one RunningMeanStd
    rms.mean, rms.var, rms.count = mean, var, float(obs.shape[0])
    names = list(venv.get_attr("obs_fields")[0])
    normalizer.training = False
    model = PPO("MlpPolicy", normalizer, seed=seed, device="cpu", verbose=0,
                policy_kwargs={"net_arch": list(net_arch), "log_std_init": log_std_init})
    policy = model.policy
    x = torch.as_tensor(normalizer.normalize_obs(obs), dtype=torch.float32)
    y = torch.as_tensor(actions)
    rng = np.random.default_rng(seed)
    labels = np.unique(groups) if groups is not None else np.array([])
    if labels.size >= 2:
        out = rng.permutation(labels)[: max(1, labels.size // 10)]
        held = np.flatnonzero(np.isin(groups, out))
        train = np.flatnonzero(~np.isin(groups, out))
    else:
        order = rng.permutation(x.shape[0])
        held = order[: max(1, x.shape[0] // 10)]
        train = order[held.size:]
    params = (list(policy.mlp_extractor.policy_net.parameters())
              + list(policy.action_net.parameters()))
    opt = torch.optim.Adam(params, lr=learning_rate)
    steps = epochs * math.ceil(train.size / batch_size)
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda n: max(0.0, 1.0 - n / steps))

    def mean_action(batch):
        latent = policy.mlp_extractor.forward_actor(policy.extract_features(
            batch, policy.pi_features_extractor))
        return policy.action_net(latent)

    policy.set_training_mode(True)
    for epoch in range(epochs):
        perm = rng.permutation(train)
        total = 0.0
        for start in range(0, perm.size, batch_size):
            idx = torch.as_tensor(perm[start:start + batch_size])
            loss = torch.mean((mean_action(x[idx]) - y[idx]) ** 2)
            opt.zero_grad()
            loss.backward()
            opt.step()
            sched.step()
            total += float(loss.detach()) * idx.numel()
        if log and (epoch + 1) % max(1, epochs // 5) == 0:
            log(f"epoch {epoch + 1}: train MSE {total / train.size:.5f}")
    policy.set_training_mode(False)
    with torch.no_grad():
        first = cast(Any, policy.mlp_extractor.policy_net)[0]  # the first Linear layer
        first.weight[:, torch.as_tensor(constant, dtype=torch.long)] = 0.0
        pred = mean_action(x[torch.as_tensor(held)]).numpy()
    target = actions[held]
    r2 = 1.0 - float(np.sum((pred - target) ** 2) / max(np.sum((target - target.mean()) ** 2),
                                                        1e-12))
    return model, normalizer, {"r2": r2, "samples": int(obs.shape[0]),
                               "held_out": int(held.size),
                               "ignored": [names[n] for n in constant]}


def save_student(folder: str | Path, model, normalizer, env_kwargs: dict,
                 training: dict, model_name: str = "model.zip") -> Path:
    """Writes the run folder (the layout of ``scripts/train.py``'s: the model as
    ``model_name``, ``vecnormalize.pkl``, ``env_kwargs.json``, ``training.json``) and returns
    it."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    model.save(folder / model_name)
    normalizer.save(str(folder / "vecnormalize.pkl"))
    (folder / "env_kwargs.json").write_text(json.dumps(env_kwargs, indent=2))
    (folder / "training.json").write_text(json.dumps(training, indent=2))
    return folder

