"""One evaluation harness for every policy: the paper's baselines, SB3 models, callables.

:func:`run_episode` steps a policy through one episode of ``EVSRM-v1`` and records the physical
quantities of ``info`` per step (no access to the env's internals). :func:`episode_metrics`
reduces a record to the table's metrics, and :func:`evaluate` does both for several seeds.
:func:`write_table` writes Markdown and CSV.

A policy is anything with SB3's ``predict(obs, state, episode_start, deterministic)`` (the
baselines of :mod:`agents.baselines`, an SB3 model, :class:`SB3Policy` for a saved model with its
normalisation statistics) or a callable ``obs -> action``. :func:`make_policy` builds one from a
name (``"fixed"``, ``"lut"``, any case) or a saved model: this project's layout, rl-zoo3's run
folder or a plain SB3 file (:func:`find_model`).
"""

from __future__ import annotations

import csv
import inspect
import json
import math
import os
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple, cast

import gymnasium as gym
import numpy as np

import ev_srm_env  # noqa: F401  (registers EVSRM-v0, v1 and v2)
from ev_srm_env.reference import Scenario

from .baselines import BASELINES
from .residual import Residual, ResidualController

if TYPE_CHECKING:
    from ev_srm_env.env import EVSRMEnv

ENV_ID = "EVSRM-v1"
"""The env the harness, the training and the shipped agent use (``EVSRM-v0`` observes three
fields less; a model whose ``env_kwargs.json`` names no ``obs_version`` was trained on v0): the
benchmark's, on the preset ``paper_1hp_8_6`` its classical gains, ripple map and agent were
made on. ``EVSRM-v2`` is v1 on the default preset; the harness runs it with
``env_kwargs={"params": get_preset()}`` (as the paper experiments do)."""


def make_benchmark_env(**env_kwargs) -> gym.Env:
    """``gymnasium.make(ENV_ID, **env_kwargs)`` without Gymnasium's warning that a newer version
    of the id exists: the harness and the training make ``EVSRM-v1`` on purpose (the
    benchmark's plant), so the warning would only mislead."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=r".*EVSRM-v1 is out of date",
                                category=DeprecationWarning)
        return gym.make(ENV_ID, **env_kwargs)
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


def make_env(policy: str | type | None = None, scenario: str | Scenario = "paper_cycle",
             **env_kwargs) -> gym.Env:
    """``gymnasium.make("EVSRM-v1", scenario=...)`` with the env arguments a baseline needs
    (its ``env_kwargs``: angles, braking) under the caller's ``env_kwargs``; ``policy`` is a
    baseline's name (any case) or class, or None."""
    cls: Any = policy
    if isinstance(policy, str):
        name = baseline_name(policy)
        if name is None:
            raise ValueError(f"unknown baseline {policy!r}; use one of {sorted(BASELINES)}")
        cls = BASELINES[name]
    kwargs = dict(getattr(cls, "env_kwargs", {}))
    kwargs.update(env_kwargs)
    return make_benchmark_env(scenario=scenario, **kwargs)


LAYOUTS = {"ev-srm-env": "this project's (train.py, the shipped agent)",
           "rl-zoo3": "rl-zoo3's run folder", "sb3": "a plain SB3 model file"}
"""The saved layouts :func:`find_model` reads, with their descriptions."""
ZOO_ALGOS = {"a2c": "A2C", "ddpg": "DDPG", "ppo": "PPO", "sac": "SAC", "td3": "TD3"}
"""rl-zoo3's algorithm names that are stable-baselines3's own (sb3-contrib's are not read)."""
TRAINING_ONLY = ("scenario", "randomize", "random_drive", "render_mode")
"""Env arguments of a training run that the harness sets itself (rl-zoo3 saves them all)."""


class ModelFiles(NamedTuple):
    """What :func:`find_model` found for a saved model."""

    layout: str
    """One of :data:`LAYOUTS`."""
    model: Path
    """The SB3 ``.zip``."""
    vecnormalize: Path | None
    """The ``VecNormalize`` statistics, or None (no normalisation)."""
    env_kwargs: dict
    """The env arguments of the training (less :data:`TRAINING_ONLY`)."""
    algo: str | None
    """The SB3 class name if the layout records it (rl-zoo3's ``args.yml``)."""
    env_wrapper: Any
    """rl-zoo3's ``env_wrapper`` hyperparameter (``config.yml``), or None."""
    found: tuple[str, ...]
    """The files read beside the model, relative to its folder."""
    note: str
    """Why this model file of a run folder ("" when a file was named)."""

    def describe(self) -> str:
        """One line: the layout, the model and why it, and the files read beside it."""
        why = f" ({self.note})" if self.note else ""
        beside = ", ".join(self.found) or "nothing beside it"
        return (f"{LAYOUTS[self.layout]}: {self.model}{why}; read {beside}; "
                f"normalisation {'applied' if self.vecnormalize else 'none'}")


def _zoo_yaml(path: Path) -> dict:
    """An rl-zoo3 ``config.yml`` / ``args.yml``: ``yaml.dump`` of an ``OrderedDict`` (read here
    without PyYAML's unsafe loader; other Python tags become their tag's text)."""
    import yaml

    class Loader(yaml.SafeLoader):
        pass

    def ordered(loader, node):
        return dict(loader.construct_sequence(node, deep=True)[0])

    Loader.add_constructor("tag:yaml.org,2002:python/object/apply:collections.OrderedDict",
                           ordered)
    Loader.add_constructor("tag:yaml.org,2002:python/tuple",
                           lambda loader, node: tuple(loader.construct_sequence(node, deep=True)))
    Loader.add_multi_constructor("tag:yaml.org,2002:python/", lambda loader, suffix, node: suffix)
    try:
        data = yaml.load(path.read_text(), Loader=Loader) or {}
    except yaml.YAMLError as err:
        raise ValueError(f"{path}: not rl-zoo3's YAML ({' '.join(str(err).split())})") from None
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a mapping, got {type(data).__name__}")
    return data


def env_arguments(kwargs, source: str) -> dict:
    """``kwargs`` read from a model's files (``source`` names them), less the
    :data:`TRAINING_ONLY` ones, if every key is an argument of the env
    (:class:`ev_srm_env.env.EVSRMEnv`); else ValueError naming the keys. A file that passed
    e.g. ``max_episode_steps`` to ``gym.make`` would silently shorten every episode."""
    import inspect

    from ev_srm_env.env import EVSRMEnv

    if not isinstance(kwargs, dict):
        raise ValueError(f"{source}: env arguments must be a mapping, got {type(kwargs).__name__}")
    known = set(inspect.signature(EVSRMEnv.__init__).parameters) - {"self"}
    unknown = sorted(map(str, set(kwargs) - known))
    if unknown:
        raise ValueError(f"{source}: {unknown} are not arguments of {ENV_ID} (its arguments: "
                         f"{', '.join(sorted(known))})")
    return {k: v for k, v in kwargs.items() if k not in TRAINING_ONLY}


def _zoo_config_dir(run: Path) -> Path | None:
    """The sub-folder of an rl-zoo3 run folder that holds ``config.yml`` or ``args.yml``."""
    if not run.is_dir():
        return None
    dirs = [d for d in sorted(run.iterdir()) if d.is_dir()
            and ((d / "config.yml").is_file() or (d / "args.yml").is_file())]
    if len(dirs) > 1:
        raise ValueError(f"{run}: several rl-zoo3 config folders ({[d.name for d in dirs]})")
    return dirs[0] if dirs else None


def _zoo_files(model: Path, conf: Path, note: str) -> ModelFiles:
    """rl-zoo3's layout (``rl_zoo3.enjoy``): ``config.yml`` (hyperparameters: ``normalize``,
    ``env_wrapper``), ``args.yml`` (``algo``, ``env``, ``env_kwargs``), ``env_kwargs.yml`` (a
    Hub download's) and ``vecnormalize.pkl`` in the run's ``<env id>/`` folder."""
    hp = _zoo_yaml(conf / "config.yml") if (conf / "config.yml").is_file() else {}
    args = _zoo_yaml(conf / "args.yml") if (conf / "args.yml").is_file() else {}
    found = [f"{conf.name}/{n}" for n in ("config.yml", "args.yml") if (conf / n).is_file()]
    env_id = args.get("env") or conf.name
    if env_id not in ("EVSRM-v0", "EVSRM-v1", "EVSRM-v2"):  # v2: v1 with its own preset
        raise ValueError(f"{conf}: an rl-zoo3 run of {env_id!r}, not of EVSRM-v0, v1 or v2")
    kwargs = {"obs_version": 0, **gym.spec(env_id).kwargs, **(args.get("env_kwargs") or {})}
    if (conf / "env_kwargs.yml").is_file():
        kwargs.update(_zoo_yaml(conf / "env_kwargs.yml"))
        found.append(f"{conf.name}/env_kwargs.yml")
    stats = conf / "vecnormalize.pkl"
    if stats.is_file():
        found.append(f"{conf.name}/vecnormalize.pkl")
    elif hp.get("normalize"):
        raise ValueError(f"{conf}/config.yml asks for normalize but {stats} is missing")
    if hp.get("frame_stack"):
        raise ValueError(f"{conf}/config.yml: frame_stack is not supported by the harness")
    algo = args.get("algo")
    if algo is not None and algo not in ZOO_ALGOS:
        raise ValueError(f"{conf}/args.yml: algo {algo!r} is not one of stable-baselines3's "
                         f"{sorted(ZOO_ALGOS)}")
    kwargs = env_arguments(kwargs, f"{conf}/args.yml, env_kwargs.yml")
    return ModelFiles("rl-zoo3", model, stats if stats.is_file() else None, kwargs,
                      ZOO_ALGOS.get(algo) if algo is not None else None, hp.get("env_wrapper"),
                      tuple(found), note)


def find_model(path: str | os.PathLike) -> ModelFiles:
    """The model of ``path`` and what goes with it, in any of the :data:`LAYOUTS`:

    * a run folder of ``train.py``: ``best/best_model.zip`` if there is one, else
      ``final/model.zip``;
    * an rl-zoo3 run folder (``logs/ppo/EVSRM-v1_1/``): ``best_model.zip`` if there is one,
      else ``<env id>.zip``, with ``<env id>/config.yml``, ``args.yml``, ``env_kwargs.yml`` and
      ``vecnormalize.pkl``;
    * a folder with ``model.zip`` (the shipped agent's);
    * a ``.zip``: with ``vecnormalize.pkl``, ``env_kwargs.json`` or ``residual.json`` beside it,
      this project's layout; in an rl-zoo3 run folder, rl-zoo3's; else a plain SB3 file.

    Raises ValueError naming the path when there is no model."""
    path, note = Path(path), ""
    if path.is_dir():
        zoo = _zoo_config_dir(path)
        if (path / "best" / "best_model.zip").is_file():
            path, note = path / "best" / "best_model.zip", "the best on the validation split"
        elif (path / "final" / "model.zip").is_file():
            path, note = path / "final" / "model.zip", "the final model: no best/best_model.zip"
        elif zoo is not None:
            best, final = path / "best_model.zip", path / f"{zoo.name}.zip"
            if best.is_file():
                path, note = best, "the best of rl-zoo3's evaluations"
            elif final.is_file():
                path, note = final, "the final model: no best_model.zip"
            else:
                raise ValueError(f"{path}: an rl-zoo3 run folder with neither {final.name} nor "
                                 f"best_model.zip")
        elif (path / "model.zip").is_file():
            path = path / "model.zip"
        else:
            raise ValueError(f"no model in the folder {path}: expected best/best_model.zip or "
                             f"final/model.zip (a train.py run), <env id>.zip or best_model.zip "
                             f"beside <env id>/config.yml (an rl-zoo3 run), or model.zip")
    if not path.is_file():
        raise ValueError(f"no model file at {path}")
    beside = tuple(n for n in ("env_kwargs.json", "vecnormalize.pkl", "residual.json")
                   if (path.parent / n).is_file())
    if beside:
        kwargs_file = path.with_name("env_kwargs.json")
        stats = path.with_name("vecnormalize.pkl")
        kwargs = {}
        if kwargs_file.is_file():
            try:
                kwargs = env_arguments(json.loads(kwargs_file.read_text()), str(kwargs_file))
            except json.JSONDecodeError as err:
                raise ValueError(f"{kwargs_file}: not JSON ({err})") from None
        return ModelFiles("ev-srm-env", path, stats if stats.is_file() else None, kwargs,
                          None, None, beside, note)
    zoo = _zoo_config_dir(path.parent)
    if zoo is not None:
        return _zoo_files(path, zoo, note)
    return ModelFiles("sb3", path, None, {}, None, None, (), note)


def _wrapper(spec) -> Callable[[gym.Env], gym.Env] | None:
    """rl-zoo3's ``env_wrapper`` (a class path, a ``{path: kwargs}`` or a list of them) as one
    function ``env -> wrapped env``, or None."""
    import importlib

    if not spec:
        return None
    wrappers = []
    for item in spec if isinstance(spec, list) else [spec]:
        name, kwargs = next(iter(item.items())) if isinstance(item, dict) else (item, {})
        module, _, cls = str(name).rpartition(".")
        try:
            wrappers.append((getattr(importlib.import_module(module), cls), kwargs or {}))
        except (ImportError, AttributeError, ValueError) as err:
            raise ValueError(f"the env_wrapper {name!r} of config.yml cannot be imported "
                             f"({err})") from None

    def wrap(env: gym.Env) -> gym.Env:
        for cls, kwargs in wrappers:
            env = cls(env, **kwargs)
        return env

    return wrap


def _algo_of(path: Path) -> str:
    """The SB3 class of a saved model: each algorithm saves an attribute of its own."""
    import zipfile

    with zipfile.ZipFile(path) as z:
        data = json.loads(z.read("data"))
    algo = next((name for key, name in (("clip_range", "PPO"), ("target_entropy", "SAC"),
                                        ("policy_delay", "TD3")) if key in data), None)
    if algo is None:
        raise ValueError(f"{path}: cannot tell the SB3 algorithm (PPO, SAC or TD3); pass algo=")
    return algo


class SB3Policy:
    """A saved SB3 model as a policy on raw observations, with the normalisation and env
    arguments saved with it, from any of the layouts of :func:`find_model` (``path``: a model
    file or a run folder). The ``VecNormalize`` statistics are loaded with SB3's
    ``VecNormalize.load`` (frozen: ``training=False``, ``norm_reward=False``); rl-zoo3's
    ``env_wrapper`` wraps the harness's env (:attr:`env_wrapper`). With ``residual.json`` beside
    it the model is a residual agent: its actions correct a base controller's
    (:mod:`agents.residual`). ``algo`` is the SB3 class name; by default the layout or the model
    file tells. ``vecnormalize`` overrides the statistics file. :attr:`source` says which layout
    and files were read.

    **Model and statistics files are code.** SB3 unpickles parts of ``model.zip``,
    ``VecNormalize.load`` unpickles ``vecnormalize.pkl`` and rl-zoo3's ``env_wrapper`` imports
    the classes it names: loading a file runs whatever its author put in it. Load only files
    you trust. (The env arguments are checked: only the env's own are accepted.)"""

    def __init__(self, path: str | os.PathLike, algo: str | None = None,
                 vecnormalize: str | os.PathLike | None = None):
        import stable_baselines3 as sb3

        files = find_model(path)
        if vecnormalize:
            files = files._replace(vecnormalize=Path(vecnormalize),
                                   found=(*files.found, str(vecnormalize)))
        self.files = files
        """What :func:`find_model` found."""
        self.source = files.describe()
        """One line: the layout, the model and the files read with it."""
        self.model = getattr(sb3, algo or files.algo or _algo_of(files.model)).load(
            files.model, device="cpu")
        self.env_kwargs = dict(files.env_kwargs)
        """The env arguments the model was trained with, less the training scenario's: the
        harness makes its env with them. Without an ``obs_version`` (a model saved by plain
        SB3, or before ``EVSRM-v1``) the version whose observation fits the model's is
        written in."""
        self.env_wrapper = _wrapper(files.env_wrapper)
        """``env -> env``: the wrappers the model was trained in (rl-zoo3's ``env_wrapper``),
        or None."""
        self.residual = Residual.load(files.model.parent) if files.layout == "ev-srm-env" else None
        """The base controller, scale and space of a residual agent (``residual.json`` beside
        the model, :mod:`agents.residual`), or None."""
        self.controller: ResidualController | None = None
        versions = ([self.env_kwargs["obs_version"]] if "obs_version" in self.env_kwargs
                    else [2, 1, 0])
        for n, version in enumerate(versions):
            self.env_kwargs["obs_version"] = version
            try:
                self._check_spaces()
                break
            except ValueError:
                if n == len(versions) - 1:
                    raise
        self.normalizer = self._load_normalizer() if files.vecnormalize else None
        """The frozen ``VecNormalize`` of the training, or None."""

    def _make_env(self) -> gym.Env:
        env = make_benchmark_env(**self.env_kwargs)
        return self.env_wrapper(env) if self.env_wrapper else env

    def _check_spaces(self) -> None:
        """Refuses a model whose spaces are not those of its env arguments (and residual)."""
        try:
            env = self._make_env()
        except (TypeError, ValueError) as err:
            raise ValueError(f"{self.files.model}: its env arguments {self.env_kwargs} make no "
                             f"{ENV_ID} ({' '.join(str(err).split())})") from None
        try:
            self.controller = None
            if self.residual is not None:  # the base reads the nominal parameters of the args
                self.controller = ResidualController(self.residual, env.unwrapped)
            spaces = self.controller or env
            for what in ("observation_space", "action_space"):
                want, got = getattr(spaces, what).shape, getattr(self.model, what).shape
                if want != got:
                    kind = ("residual.json" if self.residual else
                            "a plain agent (no residual.json)" if self.files.layout ==
                            "ev-srm-env" else LAYOUTS[self.files.layout])
                    raise ValueError(f"{self.files.model}: the model's {what} has shape {got}, "
                                     f"but {kind} and the env arguments {self.env_kwargs} give "
                                     f"{want}")
        finally:
            env.close()

    def _load_normalizer(self):
        """SB3's ``VecNormalize.load`` on a one-env VecEnv of the model's env (its residual
        wrapper for a residual agent), frozen for evaluation."""
        from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

        venv = DummyVecEnv([self._make_env])
        if self.residual is not None:  # the statistics are of the agent's (augmented) obs
            from .vec_env import ResidualVecEnv

            venv = ResidualVecEnv(venv, self.residual, make_benchmark_env(**self.env_kwargs))
        try:
            normalizer = VecNormalize.load(str(self.files.vecnormalize), venv)
        except (AssertionError, ValueError) as err:
            raise ValueError(f"{self.files.vecnormalize}: its statistics do not fit the model's "
                             f"env ({' '.join(str(err).split())})") from None
        finally:
            venv.close()  # normalize_obs needs only the statistics
        normalizer.training = False
        normalizer.norm_reward = False
        return normalizer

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


def baseline_name(spec) -> str | None:
    """The name in :data:`~agents.baselines.BASELINES` that ``spec`` spells in any case
    (``"LUT"`` is ``"lut"``), or None."""
    if isinstance(spec, str) and spec.lower() in BASELINES:
        return spec.lower()
    return None


def make_policy(spec, env: gym.Env | None, tables=None):
    """A policy for ``env`` from a baseline name (any case), ``"agent"`` (the shipped trained
    agent), a model file or run folder (:func:`find_model`), an object with ``predict`` or a
    callable. A baseline serves its commands from ``tables``
    (:class:`~ev_srm_env.steady_state.ControlTables` of the env's plant; default the shipped
    ones of the env's preset)."""
    name = baseline_name(spec)
    if name:
        if tables is None:
            return BASELINES[name](env)
        if "tables" not in inspect.signature(BASELINES[name]).parameters:
            raise ValueError(f"the baseline {name!r} takes no tables (the env serves its "
                             f"commands: pass env_kwargs control_tables instead)")
        return cast(Any, BASELINES[name])(env, tables=tables)
    if tables is not None:
        raise ValueError(f"tables are for a baseline, not for {spec!r}")
    if isinstance(spec, str) and spec.lower() == "agent":
        return SB3Policy(SHIPPED_AGENT)
    if isinstance(spec, (str, os.PathLike)):
        return SB3Policy(spec)
    if hasattr(spec, "predict") or callable(spec):
        return spec
    raise ValueError(f"a policy is a baseline name {sorted(BASELINES)}, a model file or run "
                     f"folder, an object with predict() or a callable; got {spec!r}")


def run_episode(env: gym.Env, policy, seed: int | None = None) -> dict[str, Any]:
    """One episode of ``policy`` in ``env``, reset with ``seed``. Returns the record: one array
    per :data:`RECORD_FIELDS` (one entry per step) plus ``fault`` (the terminating fault or
    ``""``) and ``scenario`` (its name). An episode cut short by a wrapper (it ends before the
    scenario does, with no fault) raises ValueError."""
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
    base = cast("EVSRMEnv", env.unwrapped)
    if len(rows) != base._steps:
        raise ValueError(f"a wrapper stepped the env {base._steps} times in {len(rows)} steps "
                         f"(a frame skip?): the record would miss steps")
    if not info.get("fault") and base._steps < base.max_steps:
        raise ValueError(f"the episode of {base.scenario.name!r} ended after {base._steps} of "
                         f"its {base.max_steps} steps with no fault: a wrapper (e.g. a "
                         f"TimeLimit, or an rl-zoo3 env_wrapper) cut it short, so its metrics "
                         f"would not be the scenario's")
    record: dict[str, Any] = {k: np.array([r[k] for r in rows], dtype=float)
                              for k in RECORD_FIELDS}
    record["fault"] = info.get("fault") or ""
    record["scenario"] = base.scenario.name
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


def episode_metrics(record: dict[str, Any]) -> dict[str, Any]:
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


def evaluate(policy, scenario: str | Scenario = "paper_cycle", seeds: Sequence[int] = (0,),
             env_kwargs: dict | None = None, progress=None,
             tables=None) -> tuple[dict[str, Any], list[dict]]:
    """``policy`` (see :func:`make_policy`) on ``scenario`` (a name or a
    :class:`~ev_srm_env.reference.Scenario`) for each seed. Returns the metrics averaged over
    the seeds (``t98`` per step, averaged over seeds; ``faults`` counted) and the records.
    ``progress``: an object with tqdm's ``update(n)``, told of each episode done. ``tables``:
    a baseline's control tables (for a plant of other ``env_kwargs["params"]``)."""
    if not seeds:
        raise ValueError("seeds must name at least one seed")
    if baseline_name(policy):
        env = make_env(policy, scenario, **(env_kwargs or {}))
        pol = make_policy(policy, env, tables)
    else:  # a model brings the env arguments it was trained with (and its wrappers)
        pol = make_policy(policy, None, tables)
        if getattr(pol, "controller", None) is not None:
            pol.controller.check_env_kwargs(pol.env_kwargs, env_kwargs or {})
        env = make_env(None, scenario, **{**getattr(pol, "env_kwargs", {}), **(env_kwargs or {})})
        if getattr(pol, "env_wrapper", None) is not None:
            env = pol.env_wrapper(env)
    try:
        records = []
        for s in seeds:
            records.append(run_episode(env, pol, seed=int(s)))
            if progress is not None:
                progress.update(1)
    finally:
        env.close()
    per_seed = [episode_metrics(r) for r in records]
    mean: dict[str, Any] = {k: float(np.mean([m[k] for m in per_seed]))
                            for k in METRICS if k != "t98"}
    steps = [m["t98"] for m in per_seed]
    mean["t98"] = ([(lv, float(np.mean([s[n][1] for s in steps])))
                    for n, (lv, _) in enumerate(steps[0])]
                   if all(len(s) == len(steps[0]) for s in steps) else [])
    mean["faults"] = sum(bool(m["fault"]) for m in per_seed)
    mean["seeds"] = len(seeds)
    return mean, records


def evaluate_split(policy, split, env_kwargs: dict | None = None,
                   progress=None) -> dict[str, tuple[dict, list]]:
    """:func:`evaluate` over every job of ``split`` (:class:`ev_srm_env.splits.Split`):
    ``{scenario: (metrics, records)}``; ``env_kwargs`` go under each job's own. ``progress``:
    as :func:`evaluate`'s (:func:`split_episodes` of them in all)."""
    return {scenario: evaluate(policy, scenario, seeds=seeds,
                               env_kwargs={**kwargs, **(env_kwargs or {})}, progress=progress)
            for scenario, seeds, kwargs in split.jobs()}


def _evaluate_job(job: tuple) -> tuple[dict[str, Any], list[dict]]:
    """:func:`evaluate` of one job of :func:`evaluate_many` (module-level, so that process pools
    and Ray can ship it)."""
    policy, scenario, seeds, env_kwargs = job
    return evaluate(policy, scenario, seeds=seeds, env_kwargs=env_kwargs)


def evaluate_many(jobs, map: Callable = map) -> list[tuple[dict[str, Any], list[dict]]]:
    """:func:`evaluate` of each job through ``map``: the builtin (serial, the default),
    ``concurrent.futures``' ``Executor.map`` or any map with its signature (e.g. one over Ray
    tasks). A job is ``(policy, scenario)``, ``(policy, scenario, seeds)`` or ``(policy,
    scenario, seeds, env_kwargs)``; for a process pool or Ray the policy must be picklable (a
    baseline name or a model path: each job loads its own). Returns the ``(metrics, records)``
    of each job, in order, equal to the serial path's whatever the map."""
    if not callable(map):
        raise TypeError(f"map must be callable like the builtin map, got {map!r}")
    full = []
    for n, job in enumerate(jobs):
        if not isinstance(job, (tuple, list)) or not 2 <= len(job) <= 4:
            raise ValueError(f"job {n}: (policy, scenario[, seeds[, env_kwargs]]), got {job!r}")
        policy, scenario = job[0], job[1]
        seeds = job[2] if len(job) > 2 else (0,)
        env_kwargs = job[3] if len(job) > 3 else None
        if isinstance(seeds, (str, bytes)) or not hasattr(seeds, "__iter__"):
            raise ValueError(f"job {n}: seeds must be a sequence of ints, got {seeds!r}")
        full.append((str(policy) if isinstance(policy, os.PathLike) else policy, scenario,
                     tuple(int(s) for s in seeds), dict(env_kwargs or {})))
    return list(map(_evaluate_job, full))


def split_episodes(split) -> int:
    """The number of episodes :func:`evaluate_split` runs on ``split``."""
    return sum(len(seeds) for _, seeds, _ in split.jobs())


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
