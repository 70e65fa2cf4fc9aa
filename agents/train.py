"""Train an SB3 agent (PPO, SAC or TD3) on ``EVSRM-v1``.

    ev-srm-train --algo ppo --seed 0            # hyperparameters: agents/hyperparams/ppo.yml
    ev-srm-train --algo ppo --timesteps 4096    # a quick start: any budget saves a model
    ev-srm-train --algo ppo --timesteps 20000 --env-kwargs '{"episode_s": 10}'

(``python scripts/train.py`` is the same command; the console command works from any folder.)
The shipped agent's command is in docs/benchmark.md (and in its ``training.json``). The
hyperparameters come from ``agents/hyperparams/<algo>.yml`` (package data; rl-zoo3's format,
keyed by the env id; ``--conf-file`` for another). Training envs: the training split
(:mod:`ev_srm_env.splits`): the ``random`` scenario with the domain randomisation of
``--randomize`` (all five by default), seeded below the split's limit, under ``VecMonitor``;
``--random-drive`` makes a share of their segments regulation-like drives (a training option,
not one of the model's env arguments). With ``n_envs`` > 1 they step in one compiled call (the
batched env; ``--no-batched`` for DummyVecEnv), spread over numba's threads (``--no-parallel``
for one; ``python scripts/benchmark.py`` measures both). ``VecNormalize`` wraps them when the
file asks for it.

Model selection reads the validation split only: every ``--eval-freq`` steps the model drives
every validation episode through the harness and is scored against the best classical
controller per scenario (:func:`agents.callbacks.benchmark_score`); the best is kept.
``--copper-budget`` makes the copper loss a constraint: a Lagrange multiplier on the ``i_rms``
reward weight holds the training's mean (i_rms/i_max)² at that fraction of
``--budget-reference``'s (:class:`agents.callbacks.CopperLagrangian`).
``--residual lut`` trains a correction of the paper's look-up-table controller instead of an
agent acting alone (``agents/residual.py``), in an env with the controller's arguments
(``braking=True``) under ``--env-kwargs``. Writes, under a new run folder
``runs/EVSRM-v1__<algo>__<seed>/`` (``_2``, ``_3``, … when it exists; ``--run-id`` names it):

* ``best/best_model.zip``, with ``vecnormalize.pkl`` and ``env_kwargs.json`` beside it (and
  ``residual.json`` for a residual agent, ``--residual``): the best on the validation split;
* ``final/model.zip``, with the same files, ``timing.json`` and ``lagrangian.json`` (the
  multiplier's history, with ``--copper-budget``), saved whatever the budget: also when the run
  is shorter than ``--eval-freq`` (then it is validated once at the end, so ``best/`` exists
  too) and when it is stopped by Ctrl-C;
* ``validation_reference.json`` (the best classical controller per validation scenario),
  ``eval/evaluations.npz`` (the negated scores) and ``eval/validation.jsonl`` (their details);
* ``checkpoints/`` (with their normalisation statistics, and the run's ``env_kwargs.json`` and
  ``residual.json``);
* ``tb/``: TensorBoard logs (``tensorboard --logdir runs``; none with ``--no-tensorboard``);
* ``args.json``: the arguments and hyperparameters of the run.

From Python, :func:`train` is the same (``train({"algo": "ppo", "timesteps": 4096},
report=print)`` tells of each validation and returns the run's figures): Ray Tune's trials call
it (``ev-srm-tune``, :mod:`agents.commands.tune`).

``ev-srm-evaluate runs/EVSRM-v1__ppo__0`` drives the run's best model (else its final one) on
a scenario; ``ev-srm-compare --agent runs/EVSRM-v1__ppo__0 --split validation`` compares it
with the classical controllers; the test split is for the shipped agent's report only.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import inspect
import json
import math
import shlex
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

from agents.commands.common import (
    check_env,
    kwargs_arg,
    make_parser,
    one_line,
    parse_kwargs,
    progress,
)

ENV_ID = "EVSRM-v1"
HYPERPARAMS = Path(__file__).parent / "hyperparams"
"""The hyperparameter files (package data): ``<algo>.yml``, rl-zoo3's format."""
ALGOS = ("ppo", "sac", "td3")
NOT_ALGO_KWARGS = ("n_timesteps", "policy", "normalize", "n_envs", "noise_type", "noise_std")


@dataclass
class Args:
    algo: str = field(default="sac", metadata={"help": "ppo, sac or td3"})
    seed: int = field(default=0, metadata={"help": "seed of the agent and of the envs"})
    timesteps: int = field(default=0, metadata={"help": "env steps (0: the file's n_timesteps)"})
    n_envs: int = field(default=0, metadata={"help": "parallel envs (0: the file's, or 1)"})
    conf_file: str = field(default="", metadata={
        "help": "rl-zoo3 hyperparameter file ('': agents/hyperparams/<algo>.yml, package "
                "data)"})
    hyperparams: str = field(default="{}", metadata={
        "help": "hyperparameters over the file's, as JSON or key:value pairs, e.g. "
                "'{\"learning_starts\": 100}' or 'learning_starts:100'"})
    env_kwargs: str = field(default="{}", metadata={
        "help": "EVSRM-v1 arguments, as JSON or key:value pairs, e.g. "
                "'{\"reward_weights\": {\"i_rms\": 0.05}}'"})
    randomize: str = field(default="grade,load,shift,mass,wind", metadata={
        "help": "domain randomisation of the random scenario (comma-separated, '' for none; "
                "the training split's: all five)"})
    random_drive: float = field(default=0.0, metadata={
        "help": "share of the training profiles' segments that are regulation-like drives "
                "(EVSRMEnv's random_drive): the training distribution only, not saved with the "
                "model's env arguments"})
    eval_freq: int = field(default=500_000, metadata={
        "help": "env steps between validations (the validation split, ev_srm_env.splits)"})
    copper_budget: float = field(default=0.0, metadata={
        "help": "copper loss as a constraint: the budget as a fraction of --budget-reference's "
                "cost on training profiles, enforced by a Lagrange multiplier on the i_rms "
                "reward weight (agents/callbacks.py); 0: a fixed weight"})
    budget_reference: str = field(default="lut_2dof", metadata={
        "help": "the classical controller whose copper loss sets the budget"})
    lagrange_lr: float = field(default=0.05, metadata={
        "help": "the multiplier's step per rollout per unit of relative excess"})
    checkpoint_freq: int = field(default=100_000, metadata={"help": "env steps between saves"})
    max_minutes: int = field(default=0, metadata={
        "help": "stop after this many minutes of training (0: no limit)"})
    threads: int = field(default=1, metadata={
        "help": "torch threads (1 is faster than 2 on a 2-core machine)"})
    numba_threads: int = field(default=0, metadata={
        "help": "numba threads of the batched env (0: numba's default, every core; 1 for a "
                "1-CPU trial)"})
    out: str = field(default="runs", metadata={"help": "folder of the runs"})
    run_id: str = field(default="", metadata={
        "help": "the run folder's name under --out, which must not exist yet ('': "
                "EVSRM-v1__<algo>__<seed>, or the first of its _2, _3, … that is free)"})
    tensorboard: bool = field(default=True, metadata={
        "help": "write TensorBoard logs (the run's tb/; needs the tensorboard package)"})
    batched: bool = field(default=True, metadata={
        "help": "with n_envs > 1, step all training envs in one compiled call (EVSRMVecEnv)"})
    parallel: bool = field(default=True, metadata={
        "help": "spread the batched env's vehicles over numba's threads (rollouts and updates "
                "alternate, so the rollouts may use every core)"})
    progress_bar: bool = field(default=True, metadata={
        "help": "SB3's progress bar of the training steps (and a bar of the validation's "
                "reference runs)"})
    quiet: bool = field(default=False, metadata={"help": "no progress bars"})
    residual: str = field(default="", metadata={
        "help": "a baseline ('lut' or 'fixed') whose actions the agent learns to correct "
                "(residual RL, agents/residual.py); '' for an agent acting alone"})
    residual_scale: float = field(default=1.0, metadata={
        "help": "the correction's span per unit of action: normalised action units, or the "
                "tables' largest torque with --residual-space torque"})
    residual_alone: bool = field(default=False, metadata={
        "help": "with --residual, observe the base's proposal but do not add it: the action "
                "is the whole command (with --residual-space torque: a torque command served "
                "by the base's tables)"})
    residual_space: str = field(default="action", metadata={
        "help": "where the correction acts: 'action' (θ_on and i_ref) or 'torque' (the base's "
                "torque command, served by its tables)"})

    @property
    def randomization(self) -> tuple[str, ...]:
        """The switches of ``randomize`` (a comma-separated string) as a tuple."""
        return tuple(r for r in self.randomize.split(",") if r)


def build_parser() -> argparse.ArgumentParser:
    """The parser of :class:`Args`: one flag per field, its help and default in ``--help``."""
    ap = make_parser(__doc__)
    for f in dataclasses.fields(Args):
        flag = "--" + f.name.replace("_", "-")
        if f.type in ("bool", bool):
            ap.add_argument(flag, action=argparse.BooleanOptionalAction, default=f.default,
                            help=f.metadata["help"])
        else:
            name = f.type if isinstance(f.type, str) else f.type.__name__
            kind = {"int": int, "str": str, "float": float}[name]
            ap.add_argument(flag, type=kind, default=f.default, help=f.metadata["help"])
    return ap


def parse_args(argv=None) -> Args:
    """The arguments of ``argv``, checked before any work: a bad one ends in one argparse error
    line naming it (exit status 2)."""
    ap = build_parser()
    return _check(ap, Args(**vars(ap.parse_args(argv))))


def check_args(config: Args | Mapping[str, Any]) -> Args:
    """``config`` (an :class:`Args`, or a mapping of some of its fields over the defaults:
    ``hyperparams`` and ``env_kwargs`` may be dicts) checked as :func:`parse_args` checks the
    command line; ValueError naming the flag of the first bad one."""
    if isinstance(config, Args):
        args = dataclasses.replace(config)
    elif isinstance(config, Mapping):
        names = {f.name for f in dataclasses.fields(Args)}
        unknown = sorted(set(config) - names)
        if unknown:
            raise ValueError(f"train: {unknown} are no fields of agents.train.Args "
                             f"({', '.join(sorted(names))})")
        values: dict[str, Any] = {
            k: json.dumps(v) if k in ("hyperparams", "env_kwargs") and isinstance(v, dict)
            else v for k, v in config.items()}
        args = Args(**values)
    else:
        raise TypeError(f"train: config must be an Args or a mapping, got "
                        f"{type(config).__name__}")
    for f in dataclasses.fields(Args):
        value, kind = getattr(args, f.name), {"int": int, "str": str, "float": float,
                                              "bool": bool}[str(f.type)]
        if kind is float and isinstance(value, int) and not isinstance(value, bool):
            setattr(args, f.name, float(value))
        elif not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
            raise ValueError(f"--{f.name.replace('_', '-')}: {kind.__name__} expected, got "
                             f"{type(value).__name__} {value!r}")
    ap = build_parser()

    def error(message: str):
        raise ValueError(message)

    ap.error = error  # type: ignore[method-assign]
    return _check(ap, args)


def _check(ap: argparse.ArgumentParser, args: Args) -> Args:
    """``args`` checked, with the algorithm's and the budget reference's names made canonical;
    a bad one is ``ap.error``'s (naming its flag)."""
    args.algo = args.algo.lower()
    if args.algo not in ALGOS:
        ap.error(f"--algo: one of {', '.join(ALGOS)}, got {args.algo!r}")
    from ev_srm_env.reference import RANDOMIZE
    from ev_srm_env.splits import TRAIN_SEED_LIMIT

    if not 0 <= args.seed < TRAIN_SEED_LIMIT - 64:
        ap.error(f"--seed: must be in [0, {TRAIN_SEED_LIMIT - 64}): the training split's seeds "
                 f"(ev_srm_env.splits) end at {TRAIN_SEED_LIMIT}")
    for flag, value in (("--timesteps", args.timesteps), ("--n-envs", args.n_envs),
                        ("--eval-freq", args.eval_freq), ("--max-minutes", args.max_minutes)):
        if value < 0:
            ap.error(f"{flag}: must be ≥ 0, got {value}")
    if args.threads < 1 or args.checkpoint_freq < 1:
        ap.error("--threads and --checkpoint-freq: must be ≥ 1")
    import numba

    most = int(getattr(numba.config, "NUMBA_NUM_THREADS"))  # noqa: B009  (set at import)
    if not 0 <= args.numba_threads <= most:
        ap.error(f"--numba-threads: in [0, {most}] (numba's "
                 f"NUMBA_NUM_THREADS), got {args.numba_threads}")
    if args.run_id and (Path(args.run_id).name != args.run_id or args.run_id in (".", "..")):
        ap.error(f"--run-id: a folder name, not a path, got {args.run_id!r}")
    if args.run_id and (Path(args.out) / args.run_id).exists():
        ap.error(f"--run-id: {Path(args.out) / args.run_id} exists; a run never overwrites "
                 f"another (choose another --run-id or --out)")
    if args.tensorboard and importlib.util.find_spec("tensorboard") is None:
        ap.error("--tensorboard: the tensorboard package is not installed (pip install "
                 "tensorboard, or pass --no-tensorboard)")
    if args.copper_budget < 0:
        ap.error(f"--copper-budget: must be ≥ 0, got {args.copper_budget}")
    if args.lagrange_lr <= 0:
        ap.error(f"--lagrange-lr: must be > 0, got {args.lagrange_lr}")
    from agents.evaluate import BASELINES, baseline_name

    reference_name = baseline_name(args.budget_reference)
    if reference_name is None:
        ap.error(f"--budget-reference: one of {', '.join(sorted(BASELINES))}, got "
                 f"{args.budget_reference!r}")
    args.budget_reference = reference_name
    unknown = sorted(set(args.randomization) - set(RANDOMIZE))
    if unknown:
        ap.error(f"--randomize: unknown switches {unknown}; use {', '.join(RANDOMIZE)}")
    if args.residual:
        from agents.residual import Residual

        try:
            residual = Residual(args.residual, args.residual_scale, args.residual_space,
                                not args.residual_alone)
        except ValueError as err:
            ap.error(f"--residual, --residual-scale, --residual-space: {one_line(err)}")
    elif (args.residual_scale, args.residual_space, args.residual_alone) != (1.0, "action",
                                                                             False):
        ap.error("--residual-scale, --residual-space and --residual-alone need --residual")
    conf_file = Path(args.conf_file) if args.conf_file else HYPERPARAMS / f"{args.algo}.yml"
    if not conf_file.is_file():
        ap.error(f"--conf-file: no file at {conf_file}")
    try:
        hp = load_hyperparams(conf_file)
    except ValueError as err:
        ap.error(f"--conf-file: {one_line(err)}")
    hp.update(kwargs_arg(ap, "--hyperparams", args.hyperparams))
    import stable_baselines3 as sb3

    known = set(inspect.signature(getattr(sb3, args.algo.upper())).parameters)
    unknown = sorted(set(hp) - known - set(NOT_ALGO_KWARGS))
    if unknown:
        ap.error(f"--hyperparams or --conf-file: {unknown} are no arguments of "
                 f"{args.algo.upper()}")
    try:
        algo_kwargs(hp, 2)
        normalize_kwargs(hp)
    except (ValueError, SyntaxError, NameError, TypeError) as err:
        ap.error(f"--hyperparams or --conf-file: {one_line(err)}")
    env_kwargs = kwargs_arg(ap, "--env-kwargs", args.env_kwargs)
    if args.residual:  # the env its base needs, as train() makes it
        try:
            env_kwargs = residual.env_kwargs(env_kwargs)
        except ValueError as err:
            ap.error(f"--env-kwargs: {one_line(err)}")
    if not 0.0 <= args.random_drive <= 1.0:
        ap.error(f"--random-drive: a share in [0, 1], got {args.random_drive!r}")
    if "random_drive" in env_kwargs:
        ap.error("--env-kwargs: random_drive is a training option: pass --random-drive")
    check_env(ap, "--env-kwargs", env_kwargs, scenario="random",
              randomize=args.randomization)
    return args


def claim_run_folder(args: Args) -> Path:
    """Creates the run folder and returns it: ``<out>/<run_id>``, or with no ``run_id``
    ``<out>/EVSRM-v1__<algo>__<seed>`` or the first free one of its ``_2``, ``_3``, … The
    folder is made with ``exist_ok=False``, so concurrent runs (Ray Tune trials) never share
    one and no run overwrites another."""
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.run_id:
        try:
            (out / args.run_id).mkdir()
        except FileExistsError:
            raise ValueError(f"--run-id: {out / args.run_id} exists; a run never overwrites "
                             f"another") from None
        return out / args.run_id
    stem = f"{ENV_ID}__{args.algo}__{args.seed}"
    for n in range(1, 10_000):
        run = out / (stem if n == 1 else f"{stem}_{n}")
        try:
            run.mkdir()
            return run
        except FileExistsError:
            continue
    raise ValueError(f"--out: {out} holds 9,999 runs named {stem}; choose --run-id")


def command_line(args: Args) -> str:
    """The ``train.py`` command that gives ``args`` (defaults left out)."""
    parts = ["python scripts/train.py"]
    for f in dataclasses.fields(Args):
        value = getattr(args, f.name)
        if value == f.default:
            continue
        flag = "--" + f.name.replace("_", "-")
        if isinstance(value, bool):
            parts.append(flag if value else "--no-" + flag[2:])
        else:
            parts.append(f"{flag} {shlex.quote(str(value))}")
    return " ".join(parts)


def load_hyperparams(path: Path) -> dict:
    """The ``EVSRM-v1`` entry of an rl-zoo3 hyperparameter file."""
    import yaml

    with open(path) as f:
        conf = yaml.safe_load(f)
    if not isinstance(conf, dict) or not isinstance(conf.get(ENV_ID), dict):
        raise ValueError(f"{path} has no entry for {ENV_ID}")
    return dict(conf[ENV_ID])


ACTIVATIONS = ("ReLU", "Tanh", "ELU", "LeakyReLU", "SiLU", "GELU", "Sigmoid", "Softplus")
"""The ``torch.nn`` activation classes a hyperparameter expression may name (``nn.ReLU``)."""


def parse_expression(text: str, field: str = "policy_kwargs"):
    """A hyperparameter written as a Python expression, as rl-zoo3 writes dict-valued ones
    (``"dict(net_arch=[64, 64], activation_fn=nn.Tanh)"``), read without ``eval``: only
    literals (numbers, strings, booleans, None, lists, tuples, dicts), ``dict(key=value, …)``
    and the activations of :data:`ACTIVATIONS` as ``nn.<name>`` (or ``th.nn.``, ``torch.nn.``)
    are accepted; anything else raises ValueError naming ``field`` and the expression's
    offending part. Empty text is ``{}``."""
    import ast

    if not text:
        return {}
    try:
        tree = ast.parse(text, mode="eval")
    except SyntaxError as err:
        raise ValueError(f"{field}: {text!r} is not an expression ({err.msg})") from None

    def value(node):
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float, str, bool,
                                                                      type(None))):
            return node.value
        if (isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub)
                and isinstance(node.operand, ast.Constant)
                and isinstance(node.operand.value, (int, float))
                and not isinstance(node.operand.value, bool)):
            return -node.operand.value
        if isinstance(node, (ast.List, ast.Tuple)):
            items = [value(e) for e in node.elts]
            return items if isinstance(node, ast.List) else tuple(items)
        if isinstance(node, ast.Dict) and None not in node.keys:
            keys = [value(k) for k in node.keys]
            if not all(isinstance(k, (str, int, float)) for k in keys):
                raise ValueError(f"{field}: dict keys must be strings or numbers in {text!r}")
            return dict(zip(keys, (value(v) for v in node.values), strict=True))
        if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
                and node.func.id == "dict" and not node.args
                and all(k.arg is not None for k in node.keywords)):
            return {k.arg: value(k.value) for k in node.keywords}
        dotted = ast.unparse(node)
        prefix, _, name = dotted.rpartition(".")
        if prefix in ("nn", "th.nn", "torch.nn") and name in ACTIVATIONS:
            import torch

            return getattr(torch.nn, name)
        raise ValueError(f"{field}: {dotted!r} is not allowed in {text!r}: use literals, "
                         f"dict(...) and nn.<{'|'.join(ACTIVATIONS)}>")

    return value(tree.body)


def algo_kwargs(hp: dict, n_actions: int) -> dict:
    """The SB3 constructor arguments of an rl-zoo3 entry ``hp`` (``policy`` and the wrapper
    settings left out; ``noise_type: normal`` becomes a ``NormalActionNoise``, and
    ``learning_rate`` or ``clip_range`` written ``lin_<start>`` a schedule falling linearly
    from start to 0, as in rl-zoo3)."""
    import numpy as np
    from stable_baselines3.common.noise import NormalActionNoise

    kwargs = {k: v for k, v in hp.items() if k not in NOT_ALGO_KWARGS}
    policy_kwargs = kwargs.get("policy_kwargs", "")
    if isinstance(policy_kwargs, str):
        policy_kwargs = parse_expression(policy_kwargs)
    if not isinstance(policy_kwargs, dict):
        raise ValueError(f"policy_kwargs: a dict (or its expression), got {policy_kwargs!r}")
    kwargs["policy_kwargs"] = policy_kwargs
    for key in ("learning_rate", "clip_range"):  # rl-zoo3's linear schedules, "lin_<start>"
        value = kwargs.get(key)
        if isinstance(value, str):
            try:  # "3e-4": how YAML reads a float without a dot
                kwargs[key] = float(value)
                continue
            except ValueError:
                pass
            try:
                start = float(value[4:]) if value.startswith("lin_") else math.nan
            except ValueError:
                start = math.nan
            if not math.isfinite(start) or start <= 0:
                raise ValueError(f"{key}: {value!r} is neither a number nor lin_<start>, "
                                 f"start > 0")
            kwargs[key] = lambda progress_remaining, start=start: progress_remaining * start
    if hp.get("noise_type") == "normal":
        kwargs["action_noise"] = NormalActionNoise(np.zeros(n_actions),
                                                   float(hp["noise_std"]) * np.ones(n_actions))
    return kwargs


def normalize_kwargs(hp: dict) -> dict | None:
    """``VecNormalize`` arguments of an rl-zoo3 entry, or None for no normalisation."""
    normalize = hp.get("normalize", False)
    if normalize is None:  # YAML's null, which rl-zoo3 reads as false
        return None
    if isinstance(normalize, str):
        normalize = parse_expression(normalize, "normalize")
    if isinstance(normalize, bool):
        return {} if normalize else None
    if not isinstance(normalize, dict):
        raise ValueError(f"normalize: true, false or a dict of VecNormalize arguments, got "
                         f"{normalize!r}")
    return dict(normalize)


def run_settings(args: Args) -> tuple[Path, dict[str, Any], int, dict[str, Any]]:
    """What a run of checked ``args`` trains with: the hyperparameter file, its entry with
    ``--hyperparams`` over it, the steps, and the env arguments: the id's own (``EVSRM-v1``:
    ``obs_version=1``) written out, so that the batched env, the harness and
    ``env_kwargs.json`` all make the same env, under ``--env-kwargs``, and for a residual
    agent the arguments its base controller needs (braking, θ_off), as make_env gives them."""
    import gymnasium as gym

    import ev_srm_env  # noqa: F401  (registers EVSRM-v1)

    conf_file = Path(args.conf_file) if args.conf_file else HYPERPARAMS / f"{args.algo}.yml"
    hp = {**load_hyperparams(conf_file), **parse_kwargs(args.hyperparams)}
    env_kwargs = {**gym.spec(ENV_ID).kwargs, **parse_kwargs(args.env_kwargs)}
    if args.residual:
        from agents.residual import Residual

        env_kwargs = Residual(args.residual, args.residual_scale, args.residual_space,
                              not args.residual_alone).env_kwargs(env_kwargs)
    return conf_file, hp, int(args.timesteps or hp["n_timesteps"]), env_kwargs


Report = Callable[[dict[str, Any]], Any]
"""``report(metrics)``: told of each validation (e.g. ``ray.tune.report``)."""


def train(config: Args | Mapping[str, Any], report: Report | None = None,
          reference: dict[str, dict] | None = None) -> dict[str, Any]:
    """Trains as ``config`` says (an :class:`Args`, or a mapping of its fields over the
    defaults, checked by :func:`check_args`) in a new run folder (:func:`claim_run_folder`,
    laid out as the module docstring says). After each validation ``report`` (if given) gets
    ``{"timesteps", "score", "best_score", "faults", "goal", "minutes", "run"}`` (the score:
    :func:`agents.callbacks.benchmark_score`'s, lower is better). ``reference``: the best
    classical controller per validation scenario (:func:`agents.callbacks.best_classical` for
    this config's env arguments), when the caller has it already, e.g. for many trials.

    Returns ``{"run": folder, "run_id": its name, "timesteps", "seconds", "best_score",
    "best_at_step", "validations": [(timesteps, score), …]}``. A run that fails before it
    has written anything leaves no folder behind."""
    args = check_args(config)
    run = claim_run_folder(args)
    try:
        return _train(args, run, report, reference)
    except BaseException:
        if not any(run.iterdir()):
            run.rmdir()
        raise


def _train(args: Args, run: Path, report: Report | None,
           reference: dict[str, dict] | None) -> dict[str, Any]:
    """:func:`train`'s body, in the run folder ``run``."""
    import gymnasium as gym
    import numpy as np
    import stable_baselines3 as sb3
    import torch
    from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback
    from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecMonitor, VecNormalize

    import ev_srm_env  # noqa: F401  (registers EVSRM-v0, EVSRM-v1)
    from agents.baselines import CLASSICAL
    from agents.callbacks import (
        CopperLagrangian,
        ValidationCallback,
        best_classical,
        reference_cost,
    )
    from agents.evaluate import make_benchmark_env, split_episodes
    from agents.residual import Residual, ResidualController
    from agents.vec_env import EVSRMVecEnv, ResidualVecEnv

    torch.set_num_threads(args.threads)
    if args.numba_threads:
        import numba

        numba.set_num_threads(args.numba_threads)
    conf_file, hp, timesteps, env_kwargs = run_settings(args)
    n_envs = int(args.n_envs or hp.get("n_envs", 1))
    normalize = normalize_kwargs(hp)
    residual = (Residual(args.residual, args.residual_scale, args.residual_space,
                         not args.residual_alone) if args.residual else None)
    randomize = args.randomization

    train_kwargs = {"scenario": "random", "randomize": randomize,
                    "random_drive": args.random_drive, **env_kwargs}
    venv: VecEnv
    if args.batched and n_envs > 1:  # one compiled call for all vehicles (same trajectories)
        venv = VecMonitor(EVSRMVecEnv(n_envs, parallel=args.parallel, **train_kwargs))
    else:
        venv = VecMonitor(DummyVecEnv([lambda: make_benchmark_env(**train_kwargs)] * n_envs))
    venv.seed(args.seed)  # sub-env k gets seed + k, as make_vec_env does
    if residual is not None:  # below VecNormalize: the base controller reads raw observations
        base_env = make_benchmark_env(**env_kwargs)
        venv = ResidualVecEnv(venv, residual, base_env)
    if normalize is not None:
        gamma = float(hp.get("gamma", 0.99))
        venv = VecNormalize(venv, gamma=gamma, **normalize)

    cls = getattr(sb3, args.algo.upper())
    model = cls(hp.get("policy", "MlpPolicy"), venv, seed=args.seed, device="cpu", verbose=0,
                tensorboard_log=str(run / "tb") if args.tensorboard else None,
                **algo_kwargs(hp, cast(gym.spaces.Box, venv.action_space).shape[0]))

    def save_beside(folder: Path, statistics: bool = True) -> None:
        """What a model needs beside it: normalisation statistics, env arguments and, for a
        residual agent, its base (``residual.json``)."""
        folder.mkdir(parents=True, exist_ok=True)
        if statistics and isinstance(venv, VecNormalize):
            venv.save(str(folder / "vecnormalize.pkl"))
        (folder / "env_kwargs.json").write_text(json.dumps(env_kwargs, indent=2))
        if residual is not None:
            residual.save(folder)

    class StopAfter(BaseCallback):
        """Stops the training after ``args.max_minutes`` of wall-clock time."""

        def _on_step(self) -> bool:
            return time.perf_counter() - t0 < 60 * args.max_minutes

    callbacks: list[BaseCallback] = [StopAfter()] if args.max_minutes else []
    if args.copper_budget > 0:
        cost = reference_cost(args.budget_reference,
                              {**env_kwargs, "random_drive": args.random_drive})
        lagrangian = CopperLagrangian(args.copper_budget * cost,
                                      float(env_kwargs.get("reward_weights", {}).get("i_rms",
                                                                                     0.0)),
                                      args.lagrange_lr, venv.get_attr("i_max")[0])
        callbacks.append(lagrangian)
        print(f"copper budget: {args.copper_budget} × {args.budget_reference}'s "
              f"{cost:.4g} = {lagrangian.budget:.4g} per step", flush=True)
    import ev_srm_env.splits as splits  # read at run time: the validation split only

    if reference is None:
        bar = progress(len(CLASSICAL) * split_episodes(splits.VALIDATION),
                       "validation reference (classical controllers)",
                       args.quiet or not args.progress_bar)
        reference = best_classical(splits.VALIDATION, env_kwargs, progress=bar)
        bar.close()
    elif sorted(reference) != sorted(s for s, _, _ in splits.VALIDATION.jobs()):
        raise ValueError(f"train: reference names {sorted(reference)}, not the validation "
                         f"split's scenarios")

    def told(result: dict) -> None:
        if report is not None:
            report({"timesteps": result["timesteps"], "score": result["score"],
                    "best_score": validation.best, "faults": result["faults"],
                    "goal": result["goal"], "minutes": (time.perf_counter() - t0) / 60,
                    "run": str(run)})
    (run / "validation_reference.json").write_text(json.dumps(reference, indent=2))
    validation = ValidationCallback(
        env_kwargs, reference, max(args.eval_freq // n_envs, 1), run / "best", run / "eval",
        save_best=save_beside, normalizer=venv if isinstance(venv, VecNormalize) else None,
        split=splits.VALIDATION,
        controller=(ResidualController(residual, make_benchmark_env(**env_kwargs).unwrapped)
                    if residual is not None else None), verbose=1, on_result=told)
    callbacks.append(validation)
    callbacks += [
        CheckpointCallback(save_freq=max(args.checkpoint_freq // n_envs, 1),
                           save_path=str(run / "checkpoints"), name_prefix="model",
                           save_vecnormalize=normalize is not None),
    ]
    save_beside(run / "checkpoints", statistics=False)  # theirs carry the steps in the name
    (run / "args.json").write_text(json.dumps(
        {"args": dataclasses.asdict(args), "hyperparams": hp, "conf_file": str(conf_file),
         "timesteps": timesteps, "n_envs": n_envs, "command": command_line(args)},
        indent=2, default=str))
    t0 = time.perf_counter()
    try:
        model.learn(total_timesteps=timesteps, callback=callbacks,
                    progress_bar=args.progress_bar and not args.quiet, tb_log_name="tb")
    except KeyboardInterrupt:  # stopped by hand: keep what was learnt, and say so
        print(f"interrupted at {model.num_timesteps} steps; saving the final model", flush=True)
    elapsed = time.perf_counter() - t0
    save_beside(run / "final")
    model.save(run / "final" / "model.zip")
    if not validation.timesteps:  # a run shorter than one eval_freq
        validation.validate()
    if args.copper_budget > 0:
        (run / "final" / "lagrangian.json").write_text(json.dumps(
            {"budget": lagrangian.budget, "lambda": lagrangian.lam,
             "history": lagrangian.history}))
    done = model.num_timesteps
    (run / "final" / "timing.json").write_text(json.dumps({"timesteps": done,
                                                           "seconds": round(elapsed, 1)}))
    print(f"{done} steps in {elapsed:.0f} s ({done / elapsed:.0f} steps/s); wrote {run}")
    scores = [-r for r in validation.results]
    best = int(np.argmin(scores))
    return {"run": run, "run_id": run.name, "timesteps": done, "seconds": round(elapsed, 1),
            "best_score": scores[best], "best_at_step": validation.timesteps[best],
            "validations": list(zip(validation.timesteps, scores, strict=True))}


def main(argv=None) -> int:
    """``ev-srm-train``: :func:`train` with the arguments of ``argv`` (the command line's by
    default); 0 when the run is saved."""
    train(parse_args(argv))
    return 0
