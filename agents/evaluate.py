"""One evaluation harness for every policy: the paper's baselines, SB3 models, callables.

:func:`run_episode` steps a policy through one episode of ``EVSRM-v1`` and records the physical
quantities of ``info`` per step (no access to the env's internals). :func:`episode_metrics`
reduces a record to the table's metrics, and :func:`evaluate` does both for several seeds.
:func:`write_table` writes Markdown and CSV.

A policy is anything with SB3's ``predict(obs, state, episode_start, deterministic)`` (the
baselines of :mod:`agents.baselines`, an SB3 model, :class:`SB3Policy` for a saved model with its
normalisation statistics) or a callable ``obs -> action``. :func:`make_policy` builds one from a
name (``"fixed"``, ``"lut"``) or a model file.
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import ev_srm_env  # noqa: F401  (registers EVSRM-v0 and EVSRM-v1)

from .baselines import BASELINES
from .residual import Residual, ResidualController

ENV_ID = "EVSRM-v1"
"""The env the harness, the training and the shipped agent use (``EVSRM-v0`` observes three
fields less; a model whose ``env_kwargs.json`` names no ``obs_version`` was trained on v0)."""
SHIPPED_AGENT = Path(__file__).parent / "trained" / ENV_ID / "model.zip"
"""The trained agent shipped with the project (``"agent"`` in :func:`make_policy`); its
``training.json`` says how it was trained."""
RECORD_FIELDS = ("time", "v", "v_ref", "theta_on_deg", "theta_off_deg", "i_ref", "t_e_mean",
                 "t_e_ripple", "i_rms", "i_peak", "e_dc", "e_cu", "distance", "f_load",
                 "offset_deg", "omega_m")
"""Per-step fields of a record (the ``info`` keys of the same names; SI, angles in degrees)."""
METRICS = {
    "rmse": "speed RMSE (m/s)",
    "max_error": "max speed error (m/s)",
    "t98": "time to 98 % of each step (s)",
    "distance": "distance (m)",
    "e_dc": "DC-link energy (J)",
    "wh_per_km": "Wh/km",
    "e_regen": "regenerated energy (J)",
    "e_cu": "copper loss (J)",
    "i_rms": "RMS current (A)",
    "ripple": "mean torque ripple (N·m)",
    "sign_changes": "motoring/braking switches (% of periods)",
}
"""The metrics of :func:`episode_metrics`, with the headers of the table."""


def make_env(policy: str | type | None = None, scenario: str = "paper_cycle",
             **env_kwargs) -> gym.Env:
    """``gymnasium.make("EVSRM-v1", scenario=...)`` with the env arguments a baseline needs
    (its ``env_kwargs``: angles, braking) under the caller's ``env_kwargs``."""
    cls = BASELINES.get(policy, policy) if isinstance(policy, str) else policy
    if isinstance(policy, str) and policy not in BASELINES:
        raise ValueError(f"unknown baseline {policy!r}; use one of {sorted(BASELINES)}")
    kwargs = dict(getattr(cls, "env_kwargs", {}))
    kwargs.update(env_kwargs)
    return gym.make(ENV_ID, scenario=scenario, **kwargs)


class SB3Policy:
    """A saved SB3 model with the ``VecNormalize`` statistics (``vecnormalize.pkl``) and env
    arguments (``env_kwargs.json``) saved beside it (if any), as a policy on raw observations.
    With ``residual.json`` beside it the model is a residual agent: its actions correct a base
    controller's (:mod:`agents.residual`). ``algo`` is the SB3 class name; by default the model
    file tells PPO, SAC and TD3 apart."""

    def __init__(self, path: str | os.PathLike, algo: str | None = None,
                 vecnormalize: str | os.PathLike | None = None):
        import json
        import pickle
        import zipfile

        import stable_baselines3 as sb3

        path = Path(path)
        if not path.is_file():
            raise ValueError(f"no model file at {path}")
        if algo is None:  # each algorithm saves an attribute of its own
            with zipfile.ZipFile(path) as z:
                data = json.loads(z.read("data"))
            algo = next((name for key, name in (("clip_range", "PPO"), ("target_entropy", "SAC"),
                                                ("policy_delay", "TD3"))
                         if key in data), None)
            if algo is None:
                raise ValueError(f"{path}: cannot tell the SB3 algorithm (PPO, SAC or TD3); "
                                 f"pass algo=")
        self.model = getattr(sb3, algo).load(path, device="cpu")
        kwargs_file = path.with_name("env_kwargs.json")
        self.env_kwargs = (json.loads(kwargs_file.read_text()) if kwargs_file.is_file() else {})
        """The env arguments the model was trained with (``env_kwargs.json`` beside it), less
        the training scenario's: the harness makes its env with them. Without an
        ``obs_version`` (a model saved by plain SB3, or before ``EVSRM-v1``) the version whose
        observation fits the model's is written in."""
        stats = Path(vecnormalize) if vecnormalize else path.with_name("vecnormalize.pkl")
        self.normalizer = None
        if stats.is_file():
            with open(stats, "rb") as f:
                self.normalizer = pickle.load(f)  # SB3's own format (a pickled VecNormalize)
        self.residual = Residual.load(path.parent)
        """The base controller, scale and space of a residual agent (``residual.json`` beside
        the model, :mod:`agents.residual`), or None."""
        self.controller = None
        versions = ([self.env_kwargs["obs_version"]] if "obs_version" in self.env_kwargs
                    else [1, 0])
        for n, version in enumerate(versions):
            self.env_kwargs["obs_version"] = version
            try:
                self._check_spaces(path)
                break
            except ValueError:
                if n == len(versions) - 1:
                    raise

    def _check_spaces(self, path: Path) -> None:
        """Refuses a model whose spaces are not those of its env arguments (and residual)."""
        env = gym.make(ENV_ID, **self.env_kwargs)
        try:
            self.controller = None
            if self.residual is not None:  # the base reads the nominal parameters of the args
                self.controller = ResidualController(self.residual, env.unwrapped)
            spaces = self.controller or env
            for what in ("observation_space", "action_space"):
                want, got = getattr(spaces, what).shape, getattr(self.model, what).shape
                if want != got:
                    kind = ("residual.json" if self.residual
                            else "a plain agent (no residual.json)")
                    raise ValueError(f"{path}: the model's {what} has shape {got}, but {kind} "
                                     f"and env_kwargs.json beside it give {want}")
        finally:
            env.close()

    def reset(self) -> None:
        """Start an episode: clears a residual agent's base controller (its PI integrator)."""
        if self.controller is not None:
            self.controller.reset()

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """SB3's signature, on raw observations. For a residual agent ``state`` is its base
        controller's (the PI integrators), and the action is the composed one."""
        obs = np.asarray(observation, dtype=np.float32)
        if self.controller is not None:
            obs, context, state = self.controller.observe(obs, state, episode_start)
        if self.normalizer is not None:
            obs = self.normalizer.normalize_obs(obs)
        if self.controller is None:
            return self.model.predict(obs, state=state, episode_start=episode_start,
                                      deterministic=deterministic)
        correction, _ = self.model.predict(obs, deterministic=deterministic)
        return self.controller.act(context, correction), state


def make_policy(spec, env: gym.Env):
    """A policy for ``env`` from a baseline name, ``"agent"`` (the shipped trained agent), a
    model file (``.zip``), an object with ``predict`` or a callable."""
    if isinstance(spec, str) and spec in BASELINES:
        return BASELINES[spec](env)
    if isinstance(spec, str) and spec == "agent":
        return SB3Policy(SHIPPED_AGENT)
    if isinstance(spec, (str, os.PathLike)):
        return SB3Policy(spec)
    if hasattr(spec, "predict") or callable(spec):
        return spec
    raise ValueError(f"a policy is a baseline name {sorted(BASELINES)}, a model file, an object "
                     f"with predict() or a callable; got {spec!r}")


def run_episode(env: gym.Env, policy, seed: int | None = None) -> dict[str, np.ndarray]:
    """One episode of ``policy`` in ``env``, reset with ``seed``. Returns the record: one array
    per :data:`RECORD_FIELDS` (one entry per step) plus ``fault`` (the terminating fault or
    ``""``) and ``scenario`` (its name)."""
    obs, _ = env.reset(seed=seed)
    if hasattr(policy, "reset"):
        policy.reset()
    act: Callable = ((lambda o: policy.predict(o, deterministic=True)[0])
                     if hasattr(policy, "predict") else policy)
    rows: list[dict[str, Any]] = []
    terminated = truncated = False
    info: dict[str, Any] = {}
    while not (terminated or truncated):
        obs, _, terminated, truncated, info = env.step(act(obs))
        rows.append(info)
    record = {k: np.array([r[k] for r in rows], dtype=float) for k in RECORD_FIELDS}
    record["fault"] = info.get("fault") or ""
    record["scenario"] = env.unwrapped.scenario.name
    return record


def step_times(time: np.ndarray, v_ref: np.ndarray, v: np.ndarray, jump: float = 0.05,
               fraction: float = 0.98) -> list[tuple[float, float]]:
    """For each upward step of the reference (a rise of more than ``jump`` m/s in one control
    period), its level (m/s) and the time (s) from the step until the speed first reaches
    ``fraction`` of the rise (``inf`` if it never does before the next step)."""
    rises = np.nonzero(np.diff(v_ref) > jump)[0] + 1
    out = []
    for n, k in enumerate(rises):
        start, level = v_ref[k - 1], v_ref[k]
        end = rises[n + 1] if n + 1 < rises.size else v.size
        goal = start + fraction * (level - start)
        hit = np.nonzero(v[k:end] >= goal)[0]
        # time[k − 1] is the step that first saw the new reference
        out.append((float(level), float(time[k + hit[0]] - time[k - 1]) if hit.size else math.inf))
    return out


def episode_metrics(record: dict[str, np.ndarray]) -> dict[str, Any]:
    """The metrics of :data:`METRICS` for one record. Energies in J (DC link: drawn from the bus
    is positive; regenerated: the energy returned in the steps where the bus took energy in),
    Wh/km over the distance driven (``nan`` below 1 cm), the RMS current over time, the mean
    peak-to-peak torque ripple per control period, ``t98`` a list of (level, seconds)."""
    err = record["v_ref"] - record["v"]
    e_dc = float(np.sum(record["e_dc"]))
    distance = float(record["distance"][-1]) if record["distance"].size else 0.0
    return {"rmse": float(np.sqrt(np.mean(err ** 2))), "max_error": float(np.max(np.abs(err))),
            "t98": step_times(record["time"], record["v_ref"], record["v"]),
            "distance": distance, "e_dc": e_dc,
            "wh_per_km": e_dc / 3600 / (distance / 1000) if distance > 0.01 else math.nan,
            "e_regen": float(-np.sum(np.minimum(record["e_dc"], 0.0))),
            "e_cu": float(np.sum(record["e_cu"])),
            "i_rms": float(np.sqrt(np.mean(record["i_rms"] ** 2))),
            "ripple": float(np.mean(record["t_e_ripple"])),
            "sign_changes": sign_changes(record["i_ref"]),
            "fault": record["fault"]}


def sign_changes(i_ref: np.ndarray) -> float:
    """The share (%) of control periods whose current reference (A) has the opposite sign of
    the previous period's (motoring ↔ regenerative braking; 0 A counts as neither)."""
    s = np.sign(np.asarray(i_ref, dtype=float))
    if s.size < 2:
        return 0.0
    return float(100.0 * np.mean(s[1:] * s[:-1] < 0))


def evaluate(policy, scenario: str = "paper_cycle", seeds: Sequence[int] = (0,),
             env_kwargs: dict | None = None) -> tuple[dict[str, Any], list[dict]]:
    """``policy`` (see :func:`make_policy`) on ``scenario`` for each seed. Returns the metrics
    averaged over the seeds (``t98`` per step, averaged over seeds; ``faults`` counted) and the
    records."""
    if not seeds:
        raise ValueError("seeds must name at least one seed")
    if isinstance(policy, str) and policy in BASELINES:
        env = make_env(policy, scenario, **(env_kwargs or {}))
        pol = make_policy(policy, env)
    else:  # a model brings the env arguments it was trained with
        pol = make_policy(policy, None)
        if getattr(pol, "controller", None) is not None:
            pol.controller.check_env_kwargs(pol.env_kwargs, env_kwargs or {})
        env = make_env(None, scenario, **{**getattr(pol, "env_kwargs", {}), **(env_kwargs or {})})
    try:
        records = [run_episode(env, pol, seed=int(s)) for s in seeds]
    finally:
        env.close()
    per_seed = [episode_metrics(r) for r in records]
    mean = {k: float(np.mean([m[k] for m in per_seed])) for k in METRICS if k != "t98"}
    steps = [m["t98"] for m in per_seed]
    mean["t98"] = ([(lv, float(np.mean([s[n][1] for s in steps])))
                    for n, (lv, _) in enumerate(steps[0])]
                   if all(len(s) == len(steps[0]) for s in steps) else [])
    mean["faults"] = sum(bool(m["fault"]) for m in per_seed)
    mean["seeds"] = len(seeds)
    return mean, records


def evaluate_split(policy, split, env_kwargs: dict | None = None) -> dict[str, tuple[dict, list]]:
    """:func:`evaluate` over every job of ``split`` (:class:`ev_srm_env.splits.Split`):
    ``{scenario: (metrics, records)}``; ``env_kwargs`` go under each job's own."""
    return {scenario: evaluate(policy, scenario, seeds=seeds,
                               env_kwargs={**kwargs, **(env_kwargs or {})})
            for scenario, seeds, kwargs in split.jobs()}


def _cell(key: str, value) -> str:
    if key == "t98":
        return " / ".join(f"{lv:.3g}: {'never' if math.isinf(t) else f'{t:.3f}'}"
                          for lv, t in value) or "–"
    if isinstance(value, float):
        return "–" if math.isnan(value) else f"{value:.4g}"
    return str(value)


def write_table(rows: list[tuple[str, str, dict]], md_path: str | os.PathLike,
                csv_path: str | os.PathLike | None = None) -> str:
    """A Markdown table (returned and written) and a CSV of (policy, scenario, metrics) rows."""
    keys = list(METRICS) + ["faults", "seeds"]
    head = ["policy", "scenario"] + [METRICS.get(k, k) for k in keys]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for name, scenario, m in rows:
        lines.append("| " + " | ".join([name, scenario] + [_cell(k, m[k]) for k in keys]) + " |")
    text = "\n".join(lines) + "\n"
    Path(md_path).write_text(text)
    if csv_path is not None:
        with open(csv_path, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["policy", "scenario"] + keys)
            for name, scenario, m in rows:
                w.writerow([name, scenario] + [_cell(k, m[k]) if k == "t98" else m[k]
                                                for k in keys])
    return text
