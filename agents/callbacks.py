"""Training callbacks (SB3): model selection on the validation split, and the copper loss as
a constraint with a Lagrange multiplier.

**Model selection** (:class:`ValidationCallback`). Every ``eval_freq`` steps the model drives
every episode of :data:`ev_srm_env.splits.VALIDATION` through the evaluation harness and gets
the benchmark's score against the best classical controller per scenario
(:func:`benchmark_score`: lower is better). The best-scoring model is saved. The test split is
never read.

**Copper loss as a constraint** (:class:`CopperLagrangian`). The task is constrained: track the
reference as well as possible while spending no more copper loss than a budget. As in the
Lagrangian methods of constrained RL (Altman, *Constrained Markov Decision Processes*, 1999;
Ray, Achiam & Amodei, *Benchmarking Safe Exploration in Deep RL*, 2019, PPO-Lagrangian), the
reward's copper weight is a multiplier λ that rises while the rollouts' mean cost
c = (i_rms/i_max)² per step (proportional to the copper loss) exceeds the budget and falls
(to no less than 0) while it is below: λ ← max(0, λ + η·(c̄/B − 1)) after each rollout. The
budget B is a fraction of the cost of a reference classical controller on training profiles
(:func:`reference_cost`).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import TYPE_CHECKING, cast

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from ev_srm_env.splits import TRAIN, VALIDATION, Split

from .baselines import CLASSICAL
from .evaluate import evaluate, evaluate_split

if TYPE_CHECKING:
    from ev_srm_env.env import EVSRMEnv

PROFILE_ARGS = ("episode_s", "control_dt", "params", "preset", "tables", "random_drive")
"""Env arguments that shape the profiles and the plant, which a reference controller shares
with the agent (its action interface and its preview times, which set a feed-forward's
horizon, stay its own)."""


FAULT_SCORE = 0.5
"""Score added per faulting validation episode."""
COPPER_SCORE = 2.0
"""Score per unit of copper loss above the best classical controller's (a ratio)."""


class ModelPolicy:
    """A model being trained, with the training's observation normalisation, as a harness
    policy on raw observations (``env_kwargs``: the env arguments it trains with). With a
    ``controller`` (:class:`agents.residual.ResidualController`) the model is a residual agent,
    composed as :class:`agents.evaluate.SB3Policy` composes a saved one."""

    def __init__(self, model, normalizer, env_kwargs: dict, controller=None):
        self.model, self.normalizer, self.env_kwargs = model, normalizer, dict(env_kwargs)
        self.controller = controller

    def reset(self) -> None:
        if self.controller is not None:
            self.controller.reset()

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        obs = np.asarray(observation, dtype=np.float32)
        if self.controller is not None:
            obs, context, state = self.controller.observe(obs, state, episode_start)
        if self.normalizer is not None:
            obs = self.normalizer.normalize_obs(obs)
        action, _ = self.model.predict(obs, deterministic=deterministic)
        if self.controller is None:
            return action, None
        return self.controller.act(context, action), state


def split_metrics(policy, split: Split, env_kwargs: dict | None = None,
                  progress=None) -> dict[str, dict]:
    """``{scenario: metrics}`` of ``policy`` over ``split`` (metrics averaged over seeds);
    ``progress`` as :func:`agents.evaluate.evaluate`'s."""
    return {s: m for s, (m, _) in evaluate_split(policy, split, env_kwargs, progress).items()}


def best_classical(split: Split, env_kwargs: dict | None = None,
                   names=CLASSICAL, progress=None) -> dict[str, dict]:
    """Per scenario of ``split``, the classical controller of ``names`` with the least speed
    RMSE: ``{scenario: {"name", "rmse", "e_cu", "faults"}}``, in envs with the agent's
    :data:`PROFILE_ARGS` of ``env_kwargs`` (the same profiles and plant). ``progress``: as
    :func:`agents.evaluate.evaluate`'s."""
    shared = {k: v for k, v in (env_kwargs or {}).items() if k in PROFILE_ARGS}
    table = {name: split_metrics(name, split, shared, progress) for name in names}
    out = {}
    for scenario in table[names[0]]:
        name = min(names, key=lambda n: table[n][scenario]["rmse"])
        m = table[name][scenario]
        out[scenario] = {"name": name, "rmse": m["rmse"], "e_cu": m["e_cu"],
                         "faults": m["faults"]}
    return out


def benchmark_score(metrics: dict[str, dict], reference: dict[str, dict]) -> dict:
    """The benchmark's score of ``metrics`` (``{scenario: metrics}``) against ``reference``
    (:func:`best_classical`): the mean over scenarios of RMSE/RMSE_ref, plus
    :data:`COPPER_SCORE` × the mean copper excess over the reference's (ratio − 1, when > 0),
    plus :data:`FAULT_SCORE` per faulting episode. Lower is better; 0.75 with no excess and no
    fault is the goal's bound when every scenario meets it. ``goal`` says whether every scenario
    meets the goal (RMSE ≤ 0.75 × the reference's, copper ≤ the reference's, no fault)."""
    rmse = {s: metrics[s]["rmse"] / reference[s]["rmse"] for s in reference}
    copper = {s: metrics[s]["e_cu"] / reference[s]["e_cu"] for s in reference}
    faults = sum(int(metrics[s]["faults"]) for s in reference)
    score = (float(np.mean(list(rmse.values())))
             + COPPER_SCORE * float(np.mean([max(0.0, c - 1.0) for c in copper.values()]))
             + FAULT_SCORE * faults)
    goal = all(rmse[s] <= 0.75 and copper[s] <= 1.0 and not metrics[s]["faults"]
               for s in reference)
    return {"score": score, "rmse_ratio": rmse, "copper_ratio": copper, "faults": faults,
            "goal": goal}


class ValidationCallback(BaseCallback):
    """Every ``eval_freq`` calls, score the model on ``split`` (:func:`benchmark_score`
    against ``reference``) and keep the best in ``best_path`` (``save_best(folder)`` writes
    what goes beside it); ``on_result(result)``, if given, is told of each. Logs to
    ``log_path`` (``evaluations.npz``: timesteps and the negated score as ``results``, as SB3's
    EvalCallback; ``validation.jsonl``: the details)."""

    def __init__(self, env_kwargs: dict, reference: dict, eval_freq: int, best_path: Path,
                 log_path: Path, save_best, normalizer=None, split: Split = VALIDATION,
                 controller=None, verbose: int = 0, on_result=None):
        super().__init__(verbose)
        self.on_result = on_result
        self.env_kwargs, self.reference, self.eval_freq = env_kwargs, reference, eval_freq
        self.controller = controller
        self.best_path, self.log_path, self.save_best = Path(best_path), Path(log_path), save_best
        self.normalizer, self.split = normalizer, split
        self.best = math.inf
        self.timesteps: list[int] = []
        self.results: list[float] = []

    def _on_step(self) -> bool:
        if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
            self.validate()
        return True

    def validate(self) -> dict:
        """Score the model now; save it if it is the best so far."""
        policy = ModelPolicy(self.model, self.normalizer, self.env_kwargs, self.controller)
        result = benchmark_score(split_metrics(policy, self.split), self.reference)
        result["timesteps"] = int(self.num_timesteps)
        self.timesteps.append(result["timesteps"])
        self.results.append(-result["score"])
        self.log_path.mkdir(parents=True, exist_ok=True)
        np.savez(self.log_path / "evaluations.npz", timesteps=np.array(self.timesteps),
                 results=np.array(self.results)[:, None])
        with open(self.log_path / "validation.jsonl", "a") as f:
            f.write(json.dumps(result) + "\n")
        self.logger.record("validation/score", result["score"])
        if result["score"] < self.best:
            self.best = result["score"]
            self.best_path.mkdir(parents=True, exist_ok=True)
            self.model.save(self.best_path / "best_model.zip")
            self.save_best(self.best_path)
        if self.verbose:
            print(f"validation at {result['timesteps']}: score {result['score']:.3f} "
                  f"(best {self.best:.3f}), goal {'met' if result['goal'] else 'missed'}",
                  flush=True)
        if self.on_result is not None:
            self.on_result(result)
        return result


def reference_cost(policy: str, env_kwargs: dict, seeds=TRAIN.random_seeds[-8:]) -> float:
    """The mean per-step cost (i_rms/i_max)² of the classical controller ``policy`` on random
    training profiles (``seeds`` of the training split, with its randomisation), in an env with
    the agent's :data:`PROFILE_ARGS` of ``env_kwargs``."""
    from .evaluate import make_env

    kwargs = {"randomize": TRAIN.randomize,
              **{k: v for k, v in env_kwargs.items() if k in PROFILE_ARGS}}
    i_max = cast("EVSRMEnv", make_env(policy, "random", **kwargs).unwrapped).i_max
    _, records = evaluate(policy, "random", seeds=seeds, env_kwargs=kwargs)
    return float(np.mean(np.concatenate([(r["i_rms"] / i_max) ** 2 for r in records])))


class CopperLagrangian(BaseCallback):
    """The multiplier λ of the module docstring on the training envs' ``i_rms`` reward weight:
    starts at ``lam``, moves by ``lr``·(c̄/``budget`` − 1) after each rollout, never below 0.
    ``i_max`` (A) normalises the cost. ``history`` keeps (timesteps, c̄/budget, λ)."""

    def __init__(self, budget: float, lam: float, lr: float, i_max: float, verbose: int = 0):
        super().__init__(verbose)
        if not (budget > 0 and lam >= 0 and lr > 0 and i_max > 0):
            raise ValueError(f"CopperLagrangian needs budget > 0, lam ≥ 0, lr > 0, i_max > 0; "
                             f"got {budget}, {lam}, {lr}, {i_max}")
        self.budget, self.lam, self.lr, self.i_max = budget, lam, lr, i_max
        self._sum, self._n = 0.0, 0
        self.history: list[tuple[int, float, float]] = []

    def _on_training_start(self) -> None:
        self.training_env.env_method("set_reward_weights", {"i_rms": self.lam})

    def _on_step(self) -> bool:
        for info in self.locals["infos"]:
            self._sum += (info["i_rms"] / self.i_max) ** 2
            self._n += 1
        return True

    def _on_rollout_end(self) -> None:
        if not self._n:
            return
        ratio = self._sum / self._n / self.budget
        self.lam = max(0.0, self.lam + self.lr * (ratio - 1.0))
        self.training_env.env_method("set_reward_weights", {"i_rms": self.lam})
        self.history.append((int(self.num_timesteps), ratio, self.lam))
        self.logger.record("copper/cost_over_budget", ratio)
        self.logger.record("copper/lambda", self.lam)
        self._sum, self._n = 0.0, 0
